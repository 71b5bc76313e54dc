"""Simulation engine (N UAVs in lock-step), metrics and results of one run."""

from fwguide.sim.engine import SimulationResult, Trace, simulate

__all__ = ["SimulationResult", "Trace", "simulate"]
