"""Figures and the interactive front page: they draw what the studies computed, nothing more."""
