"""The pybullet scene: a table and the part extruded to a prism at a chosen pose.

:class:`Scene` wraps one ``BulletClient`` (DIRECT mode: headless) the way panda-gym's
``PyBullet`` class does: everything that touches pybullet goes through it. The part is
a static concave triangle mesh built from a constrained Delaunay triangulation of the
outline *with indices*: a mesh given without indices silently becomes its convex hull,
and convex compounds carry collision margins that break beams millimetres early.

Poses are displacements (x, y, theta) from nominal with the planner's conventions:
the body's origin is the part's centroid, so rotation is about the centroid, then
translation.

Examples
--------
>>> from planner import Part
>>> with Scene(Part.builtin("rectangle")) as scene:
...     scene.set_pose([0.1, 0.0, 0.0])
...     scene.pose().round(12).tolist()
[0.1, 0.0, 0.0]
"""

from __future__ import annotations

import contextlib
import ctypes
import math
import os
import sys

import numpy as np
import shapely

from planner.planar.fit_error import feature_deviations
from planner.planar.part import Part
from sim.defaults import ARC_MESH_SAGITTA
from sim.defaults import thickness as default_thickness

__all__ = [
    "BulletWorld",
    "Scene",
    "prism_mesh",
    "prism_note",
    "import_pybullet",
    "MAX_RAYS_PER_BATCH",
]

# pybullet's MAX_RAY_INTERSECTION_BATCH_SIZE is 16384, and a batch of exactly that
# many rays silently returns an empty list: stay one below.
MAX_RAYS_PER_BATCH = 16383


def prism_mesh(
    part: Part, thickness: float, sagitta: float | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (centroid frame, z from 0 to thickness) and triangle indices of the prism.

    Arcs are meshed with chords sagging at most ``sagitta`` (default
    :data:`sim.defaults.ARC_MESH_SAGITTA` of the radius), so beams read the arcs, not
    the part's coarser polygon.

    Parameters
    ----------
    part : Part
    thickness : float
        Prism height, part units.
    sagitta : float, optional
        Largest chord sagitta for arcs, part units.

    Returns
    -------
    vertices : numpy.ndarray, shape (2n, 3)
        The n outline vertices at z = 0, then the same at z = ``thickness``, relative
        to the part's centroid.
    faces : numpy.ndarray of int, shape (4n - 4, 3)
        Triangles wound outward (top, bottom, then two per side): a closed mesh, which
        pybullet needs with ``GEOM_FORCE_CONCAVE_TRIMESH``.

    Examples
    --------
    >>> import trimesh
    >>> from planner import Part
    >>> part = Part.builtin("rectangle")
    >>> verts, faces = prism_mesh(part, 2.0)
    >>> verts.shape, faces.shape
    ((8, 3), (12, 3))
    >>> mesh = trimesh.Trimesh(verts, faces)
    >>> mesh.is_watertight, round(float(mesh.volume), 6) == round(2.0 * part.area, 6)
    (True, True)
    """
    if sagitta is None:
        sagitta = ARC_MESH_SAGITTA * part.radius
    v2 = part.fine_vertices(sagitta) - part.centroid
    n = len(v2)
    tris = shapely.constrained_delaunay_triangles(shapely.Polygon(v2))
    index = {tuple(p): i for i, p in enumerate(v2.tolist())}
    top = []
    for tri in tris.geoms:
        coords = np.asarray(tri.exterior.coords)[:3]
        ids = [index.get(tuple(c)) for c in coords.tolist()]
        if None in ids:  # pragma: no cover - CDT uses the input vertices only
            raise RuntimeError("triangulation introduced a vertex")
        a, b, c = coords
        if (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]) < 0:
            ids = [ids[0], ids[2], ids[1]]
        top.append(ids)
    top = np.array(top, int)
    verts = np.vstack(
        [np.column_stack([v2, np.zeros(n)]), np.column_stack([v2, np.full(n, thickness)])]
    )
    bottom = top[:, ::-1]
    i = np.arange(n)
    j = (i + 1) % n
    sides = np.vstack([np.column_stack([i, j, j + n]), np.column_stack([i, j + n, i + n])])
    faces = np.vstack([top + n, bottom, sides])
    return verts, faces


def prism_note(part: Part, outline_vertices: int | None = None) -> str:
    """What the prism of :func:`prism_mesh` holds, in words (for summaries).

    Parameters
    ----------
    part : Part
    outline_vertices : int, optional
        The outline's vertex count in the mesh, when the caller has it (else it is
        recomputed at the default sagitta).

    Examples
    --------
    >>> import numpy as np
    >>> from planner import Part
    >>> prism_note(Part.builtin("rectangle"))
    "the polygon's 4 edges meshed as they are"
    >>> t = np.linspace(0.0, np.pi, 33)
    >>> half_disc = Part(np.column_stack([10 * np.cos(t), 10 * np.sin(t)]), curves=0.01)
    >>> prism_note(half_disc)
    'arcs meshed with chords sagging <= 1.09e-05 mm (1089 outline vertices)'
    """
    if part.original is not None and feature_deviations(part).any():
        n = len(part.fine_vertices(ARC_MESH_SAGITTA * part.radius))
        return (
            f"the drawing's own outline meshed, not the fitted arcs (its curves as flattened "
            f"to {part.original.tolerance:.3g} {part.units}; {n} outline vertices)"
        )
    if not part.has_arcs:
        return f"the polygon's {part.n_edges} edges meshed as they are"
    if outline_vertices is None:
        outline_vertices = len(part.fine_vertices(ARC_MESH_SAGITTA * part.radius))
    return (
        f"arcs meshed with chords sagging <= {ARC_MESH_SAGITTA * part.radius:.3g} "
        f"{part.units} ({outline_vertices} outline vertices)"
    )


@contextlib.contextmanager
def _quiet_stdout():
    """Silence C-level output on descriptors 1 and 2 (pybullet's build banner).

    Python exceptions raised inside still propagate; only text written by C goes.
    """
    try:
        sys.stdout.flush()
        sys.stderr.flush()
        saved = [os.dup(1), os.dup(2)]
    except (OSError, ValueError):  # no real descriptors (captured output): nothing to hide
        yield
        return
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        os.dup2(devnull, 2)
        yield
    finally:
        # C printf output waits in libc's buffer (full buffering into pipes): flush it
        # into /dev/null before the real descriptors come back.
        try:
            ctypes.CDLL(None).fflush(None)
        except (OSError, AttributeError):  # pragma: no cover - no libc symbol table
            pass
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in (*saved, devnull):
            os.close(fd)


def import_pybullet():
    """pybullet and its BulletClient, imported without the banner it prints from C.

    Returns
    -------
    pybullet : module
    bullet_client : module
        ``pybullet_utils.bullet_client``.

    Examples
    --------
    >>> pybullet, bullet_client = import_pybullet()
    >>> pybullet.__name__, bullet_client.BulletClient.__name__
    ('pybullet', 'BulletClient')
    """
    with _quiet_stdout():
        import pybullet
        from pybullet_utils import bullet_client
    return pybullet, bullet_client


class BulletWorld:
    """One headless pybullet client, its ray tests and its lifetime (shared by the scenes).

    Parameters
    ----------
    gui : bool
        Open a window (needs a display); DIRECT mode otherwise.

    Examples
    --------
    An empty world: a ray that meets nothing reports NaN and body -1.

    >>> import numpy as np
    >>> with BulletWorld() as world:
    ...     frac, ids = world.ray_test(np.zeros((1, 3)), np.ones((1, 3)))
    >>> frac.tolist(), ids.tolist(), world.part_id
    ([nan], [-1], -1)
    >>> world.close()  # closing twice is harmless
    """

    #: The body the beams are read against (set by the scene that builds it).
    part_id = -1

    def __init__(self, gui: bool = False) -> None:
        pybullet, bullet_client = import_pybullet()
        self._pb = pybullet
        with _quiet_stdout():  # pybullet prints its build banner from C on every connect
            self.client = bullet_client.BulletClient(
                connection_mode=pybullet.GUI if gui else pybullet.DIRECT
            )
        self._closed = False

    # -- rays ------------------------------------------------------------------------
    def ray_test(self, froms: np.ndarray, tos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Cast rays; return (hit fraction, hit body id) per ray, fraction NaN on a miss.

        Rays go to pybullet as numpy arrays (lists cost about 4x per ray) in batches
        below the size at which pybullet silently returns nothing.
        """
        froms = np.ascontiguousarray(froms, float).reshape(-1, 3)
        tos = np.ascontiguousarray(tos, float).reshape(-1, 3)
        frac = np.full(len(froms), np.nan)
        ids = np.full(len(froms), -1, int)
        for lo in range(0, len(froms), MAX_RAYS_PER_BATCH):
            hi = min(lo + MAX_RAYS_PER_BATCH, len(froms))
            out = self.client.rayTestBatch(froms[lo:hi], tos[lo:hi])
            if len(out) != hi - lo:  # pragma: no cover - guards the silent-empty trap
                raise RuntimeError(f"pybullet returned {len(out)} results for {hi - lo} rays")
            # One pass over pybullet's tuples, then numpy: a Python branch per ray costs more.
            hits = np.array([(h[0], h[2]) for h in out], float).reshape(-1, 2)
            ids[lo:hi] = hits[:, 0]
            frac[lo:hi] = np.where(hits[:, 0] >= 0, hits[:, 1], np.nan)
        return frac, ids

    # -- lifetime --------------------------------------------------------------------
    def close(self) -> None:
        """Disconnect; calling it again is harmless."""
        if not self._closed:
            self._closed = True
            try:
                self.client.disconnect()
            except Exception:  # pragma: no cover - already gone with the server
                pass

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self):  # pragma: no cover - best effort
        try:
            self.close()
        except Exception:
            pass


class Scene(BulletWorld):
    """A headless pybullet world holding one part.

    Parameters
    ----------
    part : Part
    thickness : float, optional
        Prism height (part units); default :func:`sim.defaults.thickness` of the radius.
    gui : bool
        Open a window (needs a display); DIRECT mode otherwise.
    table : bool
        Add a table plane at z = 0 under the part.

    Examples
    --------
    A horizontal ray at mid-height from 10 mm left of the rectangle's left edge, with
    the part turned 90 degrees about its centroid (20, 12.5): the edge is then at
    x = 20 - 12.5 = 7.5.

    >>> import math
    >>> import numpy as np
    >>> from planner import Part
    >>> with Scene(Part.builtin("rectangle")) as scene:
    ...     z = scene.thickness / 2
    ...     before, _ = scene.ray_test([[-10.0, 12.5, z]], [[30.0, 12.5, z]])
    ...     scene.set_pose([0.0, 0.0, math.pi / 2])
    ...     after, ids = scene.ray_test([[-10.0, 12.5, z]], [[30.0, 12.5, z]])
    ...     hit_part = bool(ids[0] == scene.part_id)
    >>> round(float(before[0] * 40), 9), round(float(after[0] * 40), 9), hit_part
    (10.0, 17.5, True)
    """

    def __init__(
        self, part: Part, thickness: float | None = None, gui: bool = False, table: bool = True
    ):
        super().__init__(gui)
        pybullet = self._pb
        self.part = part
        self.thickness = float(thickness) if thickness else default_thickness(part.radius)
        self.table_id = -1
        if table:
            plane = self.client.createCollisionShape(pybullet.GEOM_PLANE)
            self.table_id = self.client.createMultiBody(
                0, plane, basePosition=[0, 0, -1e-3 * part.radius]
            )
        verts, faces = prism_mesh(part, self.thickness)
        #: What the mesh used, for reports: arcs are meshed finer than the part's polygon.
        self.mesh_note = prism_note(part, len(verts) // 2)
        shape = self.client.createCollisionShape(
            pybullet.GEOM_MESH,
            vertices=verts.tolist(),
            indices=faces.ravel().tolist(),
            flags=pybullet.GEOM_FORCE_CONCAVE_TRIMESH,
        )
        self.part_id = self.client.createMultiBody(0, shape, basePosition=[*part.centroid, 0.0])
        self._pose = np.zeros(3)

    # -- pose ------------------------------------------------------------------------
    def set_pose(self, displacement) -> None:
        """Place the part at displacement (x, y, theta) from its nominal pose."""
        x, y, th = (float(v) for v in displacement)
        c = self.part.centroid
        quat = [0.0, 0.0, math.sin(th / 2), math.cos(th / 2)]
        self.client.resetBasePositionAndOrientation(self.part_id, [c[0] + x, c[1] + y, 0.0], quat)
        self._pose = np.array([x, y, th])

    def pose(self) -> np.ndarray:
        """The part's displacement from nominal, read back from pybullet."""
        pos, quat = self.client.getBasePositionAndOrientation(self.part_id)
        th = 2.0 * math.atan2(quat[2], quat[3])
        th = (th + math.pi) % (2 * math.pi) - math.pi
        return np.array([pos[0] - self.part.centroid[0], pos[1] - self.part.centroid[1], th])
