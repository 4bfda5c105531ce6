"""The simulation's shared constants, defined once, in the part's units.

Examples
--------
>>> from sim.defaults import gravity, thickness
>>> gravity("mm"), gravity("m"), round(gravity("ft"), 4)
(9806.65, 9.80665, 32.174)
>>> thickness(10.0)
2.0
"""

from __future__ import annotations

from planner.core.units import mm_per_unit

__all__ = [
    "THICKNESS_FACTOR",
    "TRAVEL_MARGIN_FACTOR",
    "STANDARD_GRAVITY",
    "POSE_MODES",
    "EXECUTORS",
    "gravity",
    "thickness",
    "beam_travel",
]

#: A planar part is extruded to this fraction of its radius R (the beams cross mid-height).
THICKNESS_FACTOR = 0.2
#: Beams travel this many part radii past the nominal reading before reporting a miss.
TRAVEL_MARGIN_FACTOR = 2.0
#: Standard gravity, m/s^2.
STANDARD_GRAVITY = 9.80665
#: How true poses are drawn: uniform in the sigma-ball, or settled by a feeder drop.
POSE_MODES = ("uniform", "settle")
#: Where campaign trials run.
EXECUTORS = ("local", "dask")


def gravity(units: str) -> float:
    """Standard gravity in ``units`` per second squared.

    Parameters
    ----------
    units : str
        The part's length unit (any name :func:`planner.core.units.mm_per_unit` knows).

    Raises
    ------
    PartError
        An unknown unit (never a silent fall-back to millimetres).

    Examples
    --------
    >>> gravity("mm"), round(gravity("in"), 3)
    (9806.65, 386.089)
    >>> gravity("furlong")
    Traceback (most recent call last):
    ...
    planner.errors.PartError: ...
    """
    return STANDARD_GRAVITY * 1000.0 / mm_per_unit(units)


def thickness(radius: float) -> float:
    """Extrusion thickness of a planar part of radius ``radius``.

    Parameters
    ----------
    radius : float
        The part radius R (largest vertex distance from the centroid), part units.

    Returns
    -------
    float
        :data:`THICKNESS_FACTOR` times R, in the part's units (the beams cross the
        prism at half this height).

    Examples
    --------
    >>> from planner import Part
    >>> part = Part.builtin("triangle")
    >>> thickness(part.radius) == THICKNESS_FACTOR * part.radius
    True
    >>> thickness(5)
    1.0
    """
    return THICKNESS_FACTOR * float(radius)


def beam_travel(nominal: float, radius: float) -> float:
    """How far a beam travels before it reports a miss.

    Parameters
    ----------
    nominal : float
        The probe's reading at the nominal pose (part units).
    radius : float
        The part radius R.

    Returns
    -------
    float
        ``nominal`` plus :data:`TRAVEL_MARGIN_FACTOR` radii: past that, a beam that
        has not broken reports a miss (NaN), never a number.

    Examples
    --------
    >>> beam_travel(3.0, 10.0)
    23.0
    """
    return float(nominal) + TRAVEL_MARGIN_FACTOR * float(radius)


#: Arcs are meshed with chords sagging at most this fraction of the part radius R: at
#: 1e-6 R the mesh is within eps/20 of the exact arcs for any eps above 2e-5 R.
ARC_MESH_SAGITTA = 1e-6
__all__ += ["ARC_MESH_SAGITTA"]
