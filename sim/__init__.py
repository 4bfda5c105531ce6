"""probe-testbed simulation: pybullet scenes, break-beam sensors, trials and campaigns."""

__all__: list[str] = []
