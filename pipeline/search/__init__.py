"""Searches over a declared problem: the problem itself (`problem`: the config's [problem]
checked against the FMU), the feasibility rule (`rule`), data-only checkpoints (`checkpoint`),
the single-objective GA, PSO and polish (`single_objective`), and the Pareto study's parts:
the nondominated archive, NSGA-II, local refinement of a front, densification, verification,
criticality, indicators and the decisions taken on a front."""
