"""STEP solids (B-rep): exact planes and cylinders on the 6-DOF spatial pipeline.

:mod:`planner.brep.part` reads a solid (:class:`~planner.brep.part.BrepPart`),
:mod:`planner.brep.strategy` plans it (:func:`~planner.brep.strategy.plan_brep`); the
derivations are in docs/theory/brep.md.
"""

__all__: list[str] = []
