"""Wheel/rail vertical interaction on a discretely supported track, for co-simulation."""

__version__ = "0.1.0"
