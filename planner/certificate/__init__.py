"""The finite-sigma certificate: a proven bound on the pose error of a plan."""

__all__: list[str] = []
