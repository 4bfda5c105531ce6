"""The base of every plan: probes, their Gamma, the certificate's accessors, JSON files.

A plan is a set of probes with weighted gradients of dimension ``d`` (3 for planar
poses ``(x, y, R theta)``, 6 for spatial ``(x, y, z, R rx, R ry, R rz)``), planned for
the coordinates ``dofs`` (all of them unless ``--dofs`` said otherwise). Everything
here depends only on that: the certificate's accessors, the witness, the JSON text,
reading and writing files.

Examples
--------
>>> from planner import Part, plan
>>> s = plan(Part.builtin("rectangle"), sigma=0.5, eps=0.025)
>>> isinstance(s, PlanBase), s.count, s.to_dict()["schema"]
(True, 4, 'probe-plan/2')
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import ClassVar

import numpy as np

from planner.core.displacement import Witness, per_probe_rows, witness
from planner.core.pose import PLANAR_POSE, PoseSpace
from planner.errors import PlanError
from planner.plans.schema import json_float, read_plan_file

__all__ = ["Plan", "PlanBase"]


class Plan:
    """The root of every plan, whatever its kind: probes with weighted gradients over
    the kind's pose space, and the plan's file.

    A subclass sets ``POSE`` (its :class:`planner.core.pose.PoseSpace`; the class
    constants ``GRADIENT_DIM``, ``ROTATIONS`` and ``DOF_NAMES`` follow from it), holds
    ``probes`` (each with ``gradient`` and ``nominal_reading``), and defines
    ``to_dict`` and ``from_json``. Probe plans (planar, spatial) are :class:`PlanBase`;
    conveyor layouts (:class:`planner.conveyor.plan.ConveyorPlan`) are plans too.

    Examples
    --------
    >>> from planner import Part
    >>> from planner.conveyor.plan import plan_conveyor
    >>> layout = plan_conveyor(Part.builtin("rectangle"), 30.0, sigma=0.3, eps=0.05)
    >>> isinstance(layout, Plan), layout.DOF_NAMES, layout.gradients.shape[1]
    (True, ('x', 'y', 'theta'), 3)
    """

    POSE: ClassVar[PoseSpace] = PLANAR_POSE
    GRADIENT_DIM: ClassVar[int] = PLANAR_POSE.dim
    ROTATIONS: ClassVar[tuple[int, ...]] = (2,)
    DOF_NAMES: ClassVar[tuple[str, ...]] = PLANAR_POSE.coordinates
    probes: list

    def __init_subclass__(cls, **kwargs) -> None:
        super().__init_subclass__(**kwargs)
        # One source for the pose: the constants older code reads follow POSE.
        cls.GRADIENT_DIM = cls.POSE.dim
        cls.ROTATIONS = tuple(range(cls.POSE.dim))[cls.POSE.rotations]
        cls.DOF_NAMES = cls.POSE.coordinates

    @property
    def gradients(self) -> np.ndarray:
        """The probes' weighted gradients, shape (number of readings, pose dim)."""
        return np.array([p.gradient for p in self.probes]).reshape(-1, self.GRADIENT_DIM)

    def nominal_readings(self) -> np.ndarray:
        """Each probe's reading at the nominal pose."""
        return np.array([p.nominal_reading for p in self.probes])

    def to_dict(self) -> dict:
        raise NotImplementedError

    def plot(self, path: str | Path | None = None):
        """Draw the plan (each kind its own picture); a PNG at ``path``."""
        raise NotImplementedError

    def to_json(self, indent: int | None = 1) -> str:
        """Serialize as JSON text (strict: no NaN or infinity)."""
        return json.dumps(self.to_dict(), indent=indent, allow_nan=False)

    def save(self, path: str | Path) -> None:
        """Write ``to_json()`` to a file."""
        Path(path).write_text(self.to_json() + "\n", encoding="utf-8")

    @classmethod
    def load(cls, path: str | Path):
        """Read a plan file of this class (errors name the file)."""
        text = read_plan_file(path)
        try:
            return cls.from_json(text)
        except PlanError as exc:
            raise PlanError(f"{path}: {exc}") from None


@dataclass
class PlanBase(Plan):
    """The fields, accessors, witness and file I/O of planar and spatial strategies.

    A subclass adds its own fields (with defaults) and ``dofs``, sets ``POSE``, defines
    ``from_json``, and may add keys to the JSON with ``_dict_head`` (after the schema)
    and ``_dict_tail`` (before ``elapsed_s``). See :class:`planner.Strategy` for the
    meaning of each field.

    Examples
    --------
    A planar plan is a PlanBase with 3-D gradients:

    >>> import tempfile
    >>> from planner import Part, plan
    >>> s = plan(Part.resolve("triangle"))
    >>> isinstance(s, PlanBase), s.GRADIENT_DIM, s.count, s.gradients.shape
    (True, 3, 5, (5, 3))
    >>> np.round(s.nominal_readings(), 4).tolist()
    [1.4142, 1.4142, 1.4142, 1.4142, 1.4142]
    >>> w = s.witness()  # the vertex of S where Gamma is attained
    >>> bool(abs(w.gamma - s.gamma) <= 1e-9 * s.gamma)
    True
    >>> f = Path(tempfile.mkdtemp()) / "triangle.json"
    >>> s.save(f)
    >>> type(s).load(f).count, s.to_dict()["schema"]
    (5, 'probe-plan/2')
    """

    part: object
    sigma: float
    eps: float
    norm: str
    target: dict
    method: str
    seed: int | None
    n_candidates: int
    probes: list
    gamma: float
    gamma_all: float
    lower_bound: int | None
    elapsed_s: float
    candidates: object | None = field(default=None, repr=False)
    notes: list[str] = field(default_factory=list)
    certificate: object | None = field(default=None, repr=False)

    SCHEMA: ClassVar[str] = "probe-plan/2"

    @property
    def gamma_certified(self) -> float:
        """The finite-sigma bound on the pose error (``inf`` when it does not close)."""
        return self.certificate.gamma_certified

    @property
    def certified(self) -> bool:
        """True when the finite-sigma certificate closed."""
        return self.certificate.certified

    @property
    def count(self) -> int:
        """Number of probes."""
        return len(self.probes)

    @property
    def dof_gradients(self) -> np.ndarray:
        """The gradients' columns of the planned DOFs, shape (count, len(dofs))."""
        return self.gradients[:, list(self.dofs)]

    @property
    def probe_eps(self) -> np.ndarray:
        """Each probe's reading bound: the plan's eps, plus a fitted curve's deviation
        along its ray where the part was fitted to a drawing
        (:mod:`planner.planar.fit_error`), shape (count,)."""
        return np.array([self.eps if p.eps is None else p.eps for p in self.probes], float)

    @property
    def bound_gradients(self) -> np.ndarray:
        """:attr:`dof_gradients` scaled so the plan's eps bounds every probe's reading
        (:func:`planner.core.displacement.per_probe_rows`): what Gamma, the certificate
        and the witness use."""
        return per_probe_rows(self.dof_gradients, self.eps, self.probe_eps)

    def _fill_probe_eps(self) -> None:
        """Give every probe without its own bound the plan's eps (stored in the JSON)."""
        if any(getattr(p, "eps", 0.0) is None for p in self.probes):
            self.probes = [
                p if p.eps is not None else replace(p, eps=self.eps) for p in self.probes
            ]

    def witness(self) -> Witness:
        """The adversarial vertex of S (planned coordinates) and readings explained by it
        and by the nominal pose."""
        # Rotation columns are counted within the planned coordinates, so a plan that
        # drops a coordinate still unweights the right ones.
        rot = [i for i, d in enumerate(self.dofs) if d in self.ROTATIONS]
        w = witness(self.bound_gradients, self.eps, self.part.radius, self.norm, rot)
        if self.bound_gradients is self.dof_gradients:
            return w
        # S with each probe's own bound: the vertex is S's; its reading offsets are the
        # probes' own (unscaled) G w / 2, each within that probe's eps.
        return replace(w, reading_offsets=self.dof_gradients @ w.weighted / 2.0)

    @property
    def held(self) -> tuple[int, ...]:
        """The pose coordinates this plan does not plan (empty unless ``--dofs``)."""
        return tuple(j for j in range(self.POSE.dim) if j not in self.dofs)

    @property
    def held_as(self) -> str | None:
        """How the held coordinates are held: ``"unobservable"`` (no reading moves with
        them; the bound covers them anywhere in the ball) or ``"known"`` (the bound
        assumes their nominal value); None when every coordinate is planned
        (:mod:`planner.certificate.held`)."""
        return self.certificate.held_as

    def _held_dict(self) -> dict:
        # Only plans of fewer coordinates have the key: plans of all keep their bytes.
        if not self.held:
            return {}
        return {"held": {"coordinates": [self.DOF_NAMES[j] for j in self.held], "as": self.held_as}}

    def check_held_claim(self, data: dict):
        """This plan, unless the file's ``"held"`` says otherwise than its probes do.

        How held coordinates are held is re-derived from the probes, never read from a
        file; a file without the key (written before it existed) is read as is.

        Raises
        ------
        PlanError
            The file's ``held`` names other coordinates, or another way of holding them.
        """
        claim = data.get("held")
        if claim is None:
            return self
        mine = self._held_dict().get("held")
        if claim != mine:
            said = "nothing" if mine is None else f"{', '.join(mine['coordinates'])} {mine['as']}"
            raise PlanError(f"plan: held {claim!r} is not what its probes give ({said})")
        return self

    def _dict_head(self) -> dict:
        return {}

    def _dict_tail(self) -> dict:
        return {}

    def to_dict(self) -> dict:
        """The ``probe-plan/2`` object (see the module of each subclass for its keys)."""
        return {
            "schema": self.SCHEMA,
            **self._dict_head(),
            "sigma": self.sigma,
            "eps": self.eps,
            "norm": self.norm,
            "dofs": [self.DOF_NAMES[d] for d in self.dofs],
            **self._held_dict(),
            "target": dict(self.target),
            "method": self.method,
            "seed": self.seed,
            "candidates": self.n_candidates,
            "probes": [p.to_dict() for p in self.probes],
            "gamma": json_float(self.gamma),
            "gamma_all": json_float(self.gamma_all),
            "gamma_certified": json_float(self.gamma_certified),
            "certified": self.certified,
            "certificate_note": self.certificate.note,
            "lower_bound": self.lower_bound,
            **self._dict_tail(),
            "elapsed_s": self.elapsed_s,
            "notes": list(self.notes),
        }
