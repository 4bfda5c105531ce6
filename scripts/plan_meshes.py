"""The README's table of real meshes (issue 13), regenerated: plan each pybullet_data part
at sigma 0.5 mm, eps 0.025 mm and check every chosen probe by exact ray casting.

For each part: ``plan_mesh(mesh, sigma, eps)`` (method auto, all six coordinates). A part
whose candidates leave a motion unobservable is refused by the planner with the
``--dofs`` to plan instead, and planned over those coordinates, as ``probe plan --dofs``
does (the row says so in ``dofs``). Then every chosen probe is cast at N weighted SE(3)
poses of the sigma-ball (half on its surface) against the displaced mesh with trimesh's
own ray caster (``trimesh.ray.ray_triangle.ray_triangle_id``, the narrow phase of
``RayMeshIntersector``, with a brute-force box index standing in for rtree, which is not
installed), not the planner's ray code. A check fails ("off target") when the ray
misses, when its first hit leaves the probe's facet (or its smooth patch, for a patch
probe), or when its reading differs from the plan's reading model
(:class:`planner.spatial.reading_model.MeshReadingModel`) by more than 1e-9 R.

A part that cannot be loaded or planned is one row with its one-line ``error`` (the run
goes on; exit 1 at the end).

    python scripts/plan_meshes.py                      # every part, runs/bench/meshes.json
    python scripts/plan_meshes.py --only diff_carrier,plate --poses 10
    python scripts/plan_meshes.py --builtin block-pocket --out /tmp/m.json

CPU seconds are this process's CPU time for the plan (all threads), the number to
compare when other work shares the cores; wall seconds are as measured.
"""

from __future__ import annotations

import argparse
import re
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from planner.errors import PlanError  # noqa: E402
from planner.spatial.dofs import dof_spec  # noqa: E402
from planner.spatial.mesh import Mesh  # noqa: E402
from planner.spatial.reading_model import MeshReadingModel  # noqa: E402
from planner.spatial.strategy import plan_mesh  # noqa: E402
from scripts._common import write_json  # noqa: E402

__all__ = ["PARTS", "sample_ball", "check_probes", "plan_part", "main"]

#: name -> (label, path under pybullet_data, Mesh.from_file options). The microtaur
#: meshes are in metres and planned in mm; the carrier and the ring gear have zero-area
#: slivers closing their surfaces, kept.
PARTS = {
    "diff_ring": (
        "differential ring gear (`--slivers keep`)",
        "differential/diff_ring.stl",
        {"slivers": "keep"},
    ),
    "diff_spider": ("differential spider gear", "differential/diff_spider.stl", {}),
    "diff_side": ("differential side gear", "differential/diff_side.stl", {}),
    "diff_carrier": (
        "differential carrier (`--slivers keep`)",
        "differential/diff_carrier.stl",
        {"slivers": "keep"},
    ),
    "diff_pinion": ("differential pinion", "differential/diff_pinion.stl", {}),
    "diff_leftshaft": ("differential left shaft", "differential/diff_leftshaft.stl", {}),
    "diff_rightshaft": ("differential right shaft", "differential/diff_rightshaft.stl", {}),
    "plate": (
        "microtaur plate (metres, planned in mm)",
        "quadruped/microtaur/plate.stl",
        {"units": "m"},
    ),
    "fr12_h101": ("microtaur fr12_h101", "quadruped/microtaur/fr12_h101.stl", {"units": "m"}),
    "fr12_h103_lowres": (
        "microtaur fr12_h103_lowres",
        "quadruped/microtaur/fr12_h103_lowres.stl",
        {"units": "m"},
    ),
    "channel_4inch": (
        "microtaur channel 4 inch",
        "quadruped/microtaur/channel_4inch.stl",
        {"units": "m"},
    ),
}

#: A reading may differ from the plan's reading model by this many part radii.
READING_RTOL = 1e-9


def sample_ball(rng, count: int, sigma: float, dim: int = 6) -> np.ndarray:
    """Weighted displacements ``(x, y, z, R rx, R ry, R rz)`` in the 2-norm sigma-ball:
    even rows on its boundary, odd rows uniform inside (copied from the tests' oracle)."""
    x = rng.normal(size=(count, dim))
    x /= np.linalg.norm(x, axis=1)[:, None]
    radius = np.where(np.arange(count) % 2 == 0, 1.0, rng.uniform(0, 1, count) ** (1 / dim))
    return sigma * x * radius[:, None]


class _BoxIndex:
    """The two calls trimesh's broad phase makes of an rtree index (``bounds`` and
    ``intersection``), by brute force over the triangles' boxes: rtree is not installed,
    and trimesh's narrow phase (plane hits, barycentric test) is what the check relies on."""

    def __init__(self, triangles: np.ndarray) -> None:
        self.lo, self.hi = triangles.min(axis=1), triangles.max(axis=1)
        self.bounds = np.concatenate([self.lo.min(axis=0), self.hi.max(axis=0)])

    def intersection(self, box) -> np.ndarray:
        box = np.asarray(box, float)
        overlap = (self.lo <= box[3:]).all(axis=1) & (self.hi >= box[:3]).all(axis=1)
        return np.flatnonzero(overlap)


def _first_hits(vertices, faces, starts, dirs):
    """(distance, face) of each ray's first hit by trimesh's ray caster; inf, -1 on a miss."""
    from trimesh.ray.ray_triangle import ray_triangle_id

    tri = vertices[faces]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    length = np.linalg.norm(n, axis=1)
    # Zero-area slivers (kept on the carrier) get a zero normal: trimesh finds no plane hit
    # for them instead of refusing the whole mesh.
    n = np.where(length[:, None] > 0, n / np.where(length > 0, length, 1.0)[:, None], 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        face_hit, ray, loc = ray_triangle_id(
            tri, starts, dirs, triangles_normal=n, tree=_BoxIndex(tri), multiple_hits=True
        )
    dist = np.full(len(starts), np.inf)
    face = np.full(len(starts), -1)
    t = np.einsum("ij,ij->i", loc - starts[ray], dirs[ray])  # distance along the unit ray
    for i, j, tj in zip(ray, face_hit, t, strict=True):
        if 0 < tj < dist[i]:
            dist[i], face[i] = tj, j
    return dist, face


def check_probes(s, poses: int, seed: int = 0) -> dict:
    """Cast every probe of plan ``s`` at ``poses`` sampled poses of its sigma-ball.

    Returns
    -------
    dict
        ``checks`` (probes x poses), ``off_target`` (failed checks), ``off_target_probes``
        (probes failing at least once), ``misses``, ``left_target`` (hit outside the
        facet/patch), ``reading_mismatch`` and ``max_reading_gap`` (in mesh units).
    """
    mesh = s.part
    R = mesh.radius
    W = sample_ball(np.random.default_rng(seed), poses, s.sigma)
    D = np.concatenate([W[:, :3], W[:, 3:] / R], axis=1)  # rotations in radians
    starts = np.array([p.start for p in s.probes], float)
    dirs = np.array([p.direction for p in s.probes], float)
    dirs /= np.linalg.norm(dirs, axis=1)[:, None]
    facet_of, patch_of = mesh.facets.face_facet, mesh.patches.face_patch
    want_facet = np.array([p.facet for p in s.probes])
    want_patch = np.array([p.patch for p in s.probes])
    model = MeshReadingModel.of(s).readings(D)  # (poses, k)
    bad = np.zeros((poses, len(starts)), bool)
    misses = left = mismatch = 0
    gap_max = 0.0
    faces = np.asarray(mesh.faces)
    for b in range(poses):
        dist, face = _first_hits(mesh.transformed(D[b]), faces, starts, dirs)
        miss = face < 0
        f = np.maximum(face, 0)
        off = np.where(want_patch >= 0, patch_of[f] != want_patch, facet_of[f] != want_facet)
        off &= ~miss
        gap = np.abs(dist - model[b])
        wrong = ~miss & ~(gap <= READING_RTOL * R)  # NaN model reading counts as wrong
        gap_max = max(gap_max, float(np.nanmax(np.where(miss, 0.0, gap))))
        misses, left, mismatch = misses + miss.sum(), left + off.sum(), mismatch + wrong.sum()
        bad[b] = miss | off | wrong
    return {
        "checks": int(bad.size),
        "off_target": int(bad.sum()),
        "off_target_probes": int(bad.any(axis=0).sum()),
        "misses": int(misses),
        "left_target": int(left),
        "reading_mismatch": int(mismatch),
        "max_reading_gap": gap_max,
    }


def _suggested_dofs(message: str) -> str | None:
    m = re.search(r"--dofs (\S+)", message)
    return m.group(1) if m else None


def plan_part(name: str, mesh: Mesh, label: str, args) -> dict:
    """Plan one mesh, check its probes, and return its row."""
    dofs = None
    c0, w0 = time.process_time(), time.perf_counter()
    try:
        s = plan_mesh(mesh, sigma=args.sigma, eps=args.eps)
    except PlanError as exc:
        # What `probe plan` says for an unobservable motion; the user then passes --dofs.
        dofs = _suggested_dofs(str(exc))
        if dofs is None:
            raise
        print(f"{name}: {exc}; planning --dofs {dofs}", file=sys.stderr)
        s = plan_mesh(mesh, sigma=args.sigma, eps=args.eps, dofs=dofs)
    cpu, wall = time.process_time() - c0, time.perf_counter() - w0
    t0 = time.perf_counter()
    check = check_probes(s, args.poses, args.seed)
    return {
        "name": name,
        "part": label,
        "units": mesh.units,
        "faces": int(mesh.n_faces),
        "facets": len(mesh.facets),
        "candidates": int(s.n_candidates),
        "probes": int(s.count),
        "dofs": dof_spec(s.dofs) if dofs else "all",
        "gamma": float(s.gamma),
        "gamma_all": float(s.gamma_all),
        "gamma_certified": float(s.gamma_certified) if s.certified else None,
        "lower_bound": s.lower_bound,
        "method": s.method,
        "cpu_s": cpu,
        "wall_s": wall,
        "timings": {k: float(v) for k, v in s.timings.items()},
        "poses": args.poses,
        "check_wall_s": time.perf_counter() - t0,
        **check,
    }


def _load(name: str) -> tuple[Mesh, str]:
    import pybullet_data

    label, rel, opts = PARTS[name]
    mesh = Mesh.from_file(Path(pybullet_data.getDataPath()) / rel, **opts)
    return (mesh.converted("mm") if mesh.units != "mm" else mesh), label


def _cell(v) -> str:
    if v is None:
        return "does not close"
    if isinstance(v, float):
        return f"{v:.3g}"
    return f"{v:,}" if isinstance(v, int) else str(v)


def markdown(rows: list[dict]) -> str:
    """The rows as the README's Markdown table."""
    head = ["part", "faces", "facets", "candidates", "probes", "Gamma (mm)", "Gamma_all (mm)"]
    head += ["certified (mm)", "lower bound", "CPU s", "wall s", "off target / checks"]
    keys = ["part", "faces", "facets", "candidates", "probes", "gamma", "gamma_all"]
    keys += ["gamma_certified", "lower_bound", "cpu_s", "wall_s"]
    out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        if "error" in r:
            out.append(f"| {r['part']} | error: {r['error']} |" + " |" * (len(head) - 2))
            continue
        part = r["part"] + ("" if r["dofs"] == "all" else f" (`--dofs {r['dofs']}`)")
        cells = [part] + [_cell(r[k]) for k in keys[1:]]
        cells.append(f"{r['off_target']} / {r['checks']}")
        out.append("| " + " | ".join(cells) + " |")
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--only", help="comma-separated part names (default all: " + ",".join(PARTS) + ")"
    )
    ap.add_argument("--builtin", help="plan this built-in mesh (mesh:NAME) instead of the parts")
    ap.add_argument("--poses", type=int, default=40, help="sampled poses per probe (40)")
    ap.add_argument("--sigma", type=float, default=0.5, help="pose uncertainty, mm (0.5)")
    ap.add_argument("--eps", type=float, default=0.025, help="reading error, mm (0.025)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default="runs/bench/meshes.json")
    args = ap.parse_args(argv)
    if args.poses < 1:
        ap.error("--poses must be at least 1")
    try:
        if args.builtin:
            jobs = [(args.builtin, lambda: (Mesh.builtin(args.builtin), f"mesh:{args.builtin}"))]
        else:
            names = args.only.split(",") if args.only else list(PARTS)
            unknown = [n for n in names if n not in PARTS]
            if unknown:
                raise ValueError(f"unknown part {unknown[0]!r}; one of {', '.join(PARTS)}")
            jobs = [(n, lambda n=n: _load(n)) for n in names]
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    rows, failed = [], 0
    for name, load in jobs:
        try:
            mesh, label = load()
            r = plan_part(name, mesh, label, args)
            print(
                f"{name}: {r['probes']} probes, Gamma {r['gamma']:.4g}, "
                f"{r['off_target']}/{r['checks']} off target, {r['wall_s']:.1f} s",
                file=sys.stderr,
            )
        except ValueError as exc:
            # One part's refusal (its one-line message) is a result too; the others still run.
            failed += 1
            r = {"name": name, "part": PARTS.get(name, (f"mesh:{name}",))[0], "error": str(exc)}
            print(f"{name}: error: {exc}", file=sys.stderr)
        rows.append(r)
        # Written after every part: a long run interrupted keeps what it measured.
        write_json(args.out, {"args": vars(args), "rows": rows})
    print(markdown(rows))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
