"""Hybrid integrators and the mission runner."""
