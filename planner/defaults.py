"""The planner's defaults and shared constants, defined once.

Lengths are in the part's units; the thesis's defaults (tens of mils of pose
uncertainty, one mil of reading error) are given in millimetres.

Examples
--------
>>> from planner.defaults import DEFAULT_SIGMA, DEFAULT_EPS, DEFAULT_TOLERANCE
>>> DEFAULT_SIGMA, DEFAULT_EPS, DEFAULT_TOLERANCE
(0.5, 0.025, 0.1)
"""

from __future__ import annotations

__all__ = [
    "DEFAULT_SIGMA",
    "DEFAULT_EPS",
    "DEFAULT_TOLERANCE",
    "DEFAULT_NORM",
    "DEFAULT_METHOD",
    "DEFAULT_TIME_LIMIT",
    "PART_SUFFIXES",
    "ALL_PART_SUFFIXES",
    "DXF_CHORD_TOLERANCE",
]

#: Pose uncertainty: the radius of the weighted-norm ball of displacements (mm).
DEFAULT_SIGMA = 0.5
#: Bound on each reading's error (mm).
DEFAULT_EPS = 0.025
#: Default target: ``Gamma <= (1 + tolerance) Gamma_all``.
DEFAULT_TOLERANCE = 0.1
#: Default pose metric: the weighted 2-norm of ``(x, y, R theta)``.
DEFAULT_NORM = "2"
#: Default cover method.
DEFAULT_METHOD = "auto"
#: Seconds for the exact MILP (and the auto default's exact run).
DEFAULT_TIME_LIMIT = 30.0
#: File suffixes a part can be read from (lower case, with the dot).
PART_SUFFIXES = (".json", ".geojson", ".wkt", ".dxf")

#: Every file suffix a part can be read from: :data:`PART_SUFFIXES` and SVG drawings (the
#: readers are registered by suffix in :mod:`planner.io.registry`; tests/test_loaders.py
#: checks that it reads exactly these).
ALL_PART_SUFFIXES = (*PART_SUFFIXES, ".svg")
#: Largest sagitta (millimetres, converted to the drawing's unit) allowed when arcs and
#: circles of a DXF or SVG drawing are polygonized.
DXF_CHORD_TOLERANCE = 0.01
