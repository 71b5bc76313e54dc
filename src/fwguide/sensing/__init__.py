"""Sensing and estimation: what the guidance laws see of the true state."""

from fwguide.sensing.navigation import NavigationNoise

__all__ = ["NavigationNoise"]
