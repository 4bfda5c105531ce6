"""Pose estimation from readings: the Chebyshev fit, its screens, and the adversary."""

__all__: list[str] = []
