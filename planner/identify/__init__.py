"""Global identification: a prior over poses, the part's symmetry, world-fixed beams,
the proof that a layout identifies the pose, and planning that layout.

A local plan assumes the pose is known within sigma; a *global* plan takes a prior (any
rotation or +-DEG, the centroid anywhere in a disc, :mod:`.prior`), finds the order of
the outline's rotational symmetry (:mod:`.symmetry`), chooses beams fixed in the world
(:mod:`.beams`, :mod:`.layout`) and proves by branch and bound that any two poses of the
prior whose readings agree within 2 eps on every beam lie within ``sigma_local`` of each
other, modulo the symmetry (:mod:`.proof`). The plan and its ``probe-plan/3`` JSON are
:mod:`.plan`.

Derivation: docs/theory/identification.md#theory-identification
"""

__all__: list[str] = []  # the names live in the submodules
