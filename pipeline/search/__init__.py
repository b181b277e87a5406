"""Searches over a declared problem (pipeline/search/problem.py): the nondominated archive, NSGA-II,
local refinement of a front, and the decisions taken on a front."""
