"""Experiments: one module per job a command runs (a single run, comparisons, sweeps, ...)."""
