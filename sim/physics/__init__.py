"""The physics worlds: pybullet scenes of each kind of part, the beams read in them, settling."""

__all__: list[str] = []
