"""The exact surfaces of a B-rep's faces: ray intersections and normals, vectorized.

A face record (``part.surfaces`` of a plan) is a dict: ``{"kind": "plane", "point",
"normal"}`` (the outward normal), ``{"kind": "cylinder", "point", "axis", "radius",
"outward"}`` (a point on the axis; ``outward`` True when the material is inside the
cylinder, False for a hole), or ``{"kind": NAME}`` for a surface that is part of the
solid but not probed. :class:`Surfaces` holds them as arrays so a batch of rays, each
with the face it meets, is intersected in one pass.

Examples
--------
>>> s = Surfaces([{"kind": "plane", "point": [0, 0, 5.0], "normal": [0, 0, 1.0]},
...               {"kind": "cylinder", "point": [0, 0, 0], "axis": [0, 0, 1.0],
...                "radius": 2.0, "outward": True}])
>>> starts = np.array([[0, 0, 10.0], [10.0, 0, 1]]); dirs = np.array([[0, 0, -1.0], [-1.0, 0, 0]])
>>> s.ray_parameters(starts, dirs, np.array([0, 1]), np.array([0.0, 0.0])).tolist()
[5.0, 8.0]
>>> s.normals_at(np.array([[0, 0, 5.0], [2.0, 0, 1]]), np.array([0, 1])).tolist()
[[0.0, 0.0, 1.0], [1.0, 0.0, 0.0]]
"""

from __future__ import annotations

import numpy as np

from planner.errors import PlanError

__all__ = ["Surfaces", "PROBED_KINDS", "checked_record"]

#: The surfaces probes are placed on and read exactly.
PROBED_KINDS = ("plane", "cylinder")


def _unit(v, what: str) -> np.ndarray:
    a = np.asarray(v, float).reshape(3)
    n = float(np.linalg.norm(a))
    if not (np.isfinite(a).all() and n > 0):
        raise PlanError(f"{what} must be a nonzero vector of 3 finite numbers")
    return a / n


def checked_record(i: int, rec) -> dict:
    """A face record as plain numbers, checked (for records read from a plan file).

    Examples
    --------
    >>> checked_record(0, {"kind": "plane", "point": [0, 0, 1], "normal": [0, 0, 2]})["normal"]
    [0.0, 0.0, 1.0]
    >>> checked_record(3, {"kind": "cylinder", "point": [0, 0, 0], "axis": [0, 0, 1],
    ...                    "radius": -1, "outward": True})
    Traceback (most recent call last):
    ...
    planner.errors.PlanError: surface 3: a cylinder's radius must be a positive number
    """
    if not isinstance(rec, dict) or not isinstance(rec.get("kind"), str):
        raise PlanError(f"surface {i} must be an object with a kind")
    kind = rec["kind"]
    try:
        if kind == "plane":
            point = np.asarray(rec["point"], float).reshape(3)
            return {"kind": kind, "point": point.tolist(),
                    "normal": _unit(rec["normal"], f"surface {i}'s normal").tolist()}  # fmt: skip
        if kind == "cylinder":
            r, outward = rec["radius"], rec["outward"]
    except (KeyError, TypeError, ValueError):
        raise PlanError(f"surface {i}: a {kind} needs its point and direction fields") from None
    if kind == "cylinder":
        if isinstance(r, bool) or not isinstance(r, int | float) or not 0 < r < np.inf:
            raise PlanError(f"surface {i}: a cylinder's radius must be a positive number")
        if not isinstance(outward, bool):
            raise PlanError(f"surface {i}: a cylinder's outward must be true or false")
        try:
            return {
                "kind": kind,
                "point": np.asarray(rec["point"], float).reshape(3).tolist(),
                "axis": _unit(rec["axis"], f"surface {i}'s axis").tolist(),
                "radius": float(r),
                "outward": outward,
            }
        except (KeyError, TypeError, ValueError):
            raise PlanError(f"surface {i}: a cylinder needs its point and axis") from None
    return {"kind": kind}


class Surfaces:
    """The face records of a solid, as arrays for vectorized intersection.

    Parameters
    ----------
    records : list of dict
        One per face (module docstring).

    Examples
    --------
    >>> s = Surfaces([{"kind": "cylinder", "point": [0, 0, 0], "axis": [0, 0, 1.0],
    ...                "radius": 3.0, "outward": False}, {"kind": "bspline"}])
    >>> len(s), s.is_cylinder.tolist(), s.sign.tolist()   # a hole: material outside
    (2, [True, False], [-1.0, 1.0])
    >>> s.ray_parameters([[0, 0, 1.0]], [[1.0, 0, 0]], [0], [3.0]).tolist()  # from the axis
    [3.0]
    """

    def __init__(self, records) -> None:
        self.records = list(records)
        k = len(self.records)
        self.kind = np.array([r["kind"] for r in self.records], dtype=object)
        self.is_plane = self.kind == "plane"
        self.is_cylinder = self.kind == "cylinder"
        self.point = np.zeros((k, 3))
        self.vector = np.zeros((k, 3))  # plane: outward normal; cylinder: axis
        self.radius = np.zeros(k)
        self.sign = np.ones(k)  # cylinder: +1 material inside (outward normal away from axis)
        for i, r in enumerate(self.records):
            if r["kind"] == "plane":
                self.point[i], self.vector[i] = r["point"], r["normal"]
            elif r["kind"] == "cylinder":
                self.point[i], self.vector[i] = r["point"], r["axis"]
                self.radius[i] = r["radius"]
                self.sign[i] = 1.0 if r["outward"] else -1.0

    def __len__(self) -> int:
        return len(self.records)

    def ray_parameters(self, s, d, face, near) -> np.ndarray:
        """Exact ray parameters where rays ``s + t d`` meet their faces' surfaces.

        Parameters
        ----------
        s, d : numpy.ndarray, shape (P, 3)
            Starts and unit directions.
        face : numpy.ndarray of int, shape (P,)
            The face each ray meets (a plane or cylinder).
        near : numpy.ndarray, shape (P,)
            An estimate of t (the tessellation's): of a cylinder's two crossings, the
            one nearest it is returned. NaN where a ray misses its surface.
        """
        s, d = np.asarray(s, float), np.asarray(d, float)
        face = np.asarray(face, np.int64)
        out = np.full(len(s), np.nan)
        P, V = self.point[face], self.vector[face]
        pl = self.is_plane[face]
        if pl.any():
            den = np.einsum("ij,ij->i", V[pl], d[pl])
            num = np.einsum("ij,ij->i", V[pl], P[pl] - s[pl])
            with np.errstate(divide="ignore", invalid="ignore"):
                out[pl] = np.where(den != 0, num / den, np.nan)
        cy = self.is_cylinder[face]
        if cy.any():
            a, w = V[cy], s[cy] - P[cy]
            dp = d[cy] - np.einsum("ij,ij->i", d[cy], a)[:, None] * a
            wp = w - np.einsum("ij,ij->i", w, a)[:, None] * a
            A = np.einsum("ij,ij->i", dp, dp)
            B = np.einsum("ij,ij->i", dp, wp)
            C = np.einsum("ij,ij->i", wp, wp) - self.radius[face[cy]] ** 2
            disc = B * B - A * C
            ok = (disc >= 0) & (A > 0)
            root = np.sqrt(np.where(ok, disc, 0.0))
            Asafe = np.where(A > 0, A, 1.0)
            # The stable pair of roots (no cancellation in -B -+ root).
            q = -(B + np.copysign(root, B))
            with np.errstate(divide="ignore", invalid="ignore"):
                t1 = q / Asafe
                t2 = np.where(q != 0, C / q, -B / Asafe)
            est = np.asarray(near, float)[cy]
            t = np.where(np.abs(t1 - est) <= np.abs(t2 - est), t1, t2)
            out[cy] = np.where(ok, t, np.nan)
        return out

    def normals_at(self, points, face) -> np.ndarray:
        """Outward unit normals of the faces' surfaces at points on them, (P, 3)."""
        x = np.asarray(points, float)
        face = np.asarray(face, np.int64)
        n = self.vector[face].copy()
        cy = self.is_cylinder[face]
        if cy.any():
            a = self.vector[face[cy]]
            w = x[cy] - self.point[face[cy]]
            radial = w - np.einsum("ij,ij->i", w, a)[:, None] * a
            length = np.linalg.norm(radial, axis=1)
            n[cy] = (
                radial / np.where(length > 0, length, 1.0)[:, None] * self.sign[face[cy]][:, None]
            )
        return n
