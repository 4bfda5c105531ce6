"""Errors the planner raises for inputs it cannot plan for, defined once here.

Both are ``ValueError`` subclasses whose one-line message names the problem, so a
caller (the command line, a notebook) can report bad input without a traceback.

Examples
--------
>>> from planner.errors import PartError, PlanError
>>> issubclass(PartError, ValueError), issubclass(PlanError, ValueError)
(True, True)
"""

from __future__ import annotations

__all__ = [
    "PartError",
    "PlanError",
    "PlanKindError",
    "ParameterAdvice",
    "MissingUnitsError",
    "UnobservableError",
    "AssumedUnitsError",
]


class PartError(ValueError):
    """A part outline that cannot be used, with a message naming the problem and where.

    Raised by :class:`planner.planar.part.Part`, the loaders and the built-in shapes; being a
    ``ValueError``, the command line prints it as one line and exits with code 2.

    Examples
    --------
    >>> from planner.planar.part import Part
    >>> try:
    ...     Part([[0, 0], [1, 0]])
    ... except PartError as exc:
    ...     print(type(exc).__name__, isinstance(exc, ValueError))
    PartError True
    """


class PlanError(ValueError):
    """Planning inputs that admit no strategy (message names the problem).

    Examples
    --------
    >>> from planner.planar.part import Part
    >>> from planner.planar.strategy import plan
    >>> try:
    ...     plan(Part.resolve("triangle"), sigma=-1.0)
    ... except PlanError as exc:
    ...     print(type(exc).__name__, isinstance(exc, ValueError))
    PlanError True
    """


class PlanKindError(PlanError):
    """A plan file of a kind the caller does not take (a conveyor layout where a static
    plan is read, say). Its fields say what the file is, so the caller can say how to
    read it in its own words.

    Attributes
    ----------
    kind : str
        The file's kind of plan (``"planar"``, ``"spatial"``, ``"conveyor"``).
    schema : str
        The file's schema.
    expected : tuple of str
        The kinds the caller takes.
    details : dict
        What else the caller may need to phrase the advice (a conveyor's belt angle).

    Examples
    --------
    >>> e = PlanKindError("conveyor", "probe-plan-conveyor/1", ("planar",), {"direction_deg": 20})
    >>> str(e), e.details["direction_deg"]
    ('plan: a conveyor plan (schema probe-plan-conveyor/1), not planar', 20)
    """

    def __init__(self, kind: str, schema: str, expected: tuple, details: dict | None = None):
        self.kind, self.schema, self.expected = kind, schema, tuple(expected)
        self.details = dict(details or {})
        super().__init__(f"plan: a {kind} plan (schema {schema}), not {' or '.join(self.expected)}")


class ParameterAdvice(Exception):
    """Mixin of errors whose way out is another value of a named parameter.

    The message names the library's parameter (``units='mm'``); a caller with other
    words for it (the command line's ``--units mm``) spells it with :meth:`phrased`.

    Examples
    --------
    >>> e = MissingUnitsError("the drawing declares no units")
    >>> str(e)
    'the drawing declares no units: give units=UNIT (the unit its numbers are in)'
    >>> e.phrased(lambda name, value: f"--{name} {value}")
    'the drawing declares no units: give --units UNIT (the unit its numbers are in)'
    >>> str(e.located("p.dxf")).split(":")[:2]
    ['p.dxf', ' the drawing declares no units']
    """

    reason: str
    parameter: str | None
    value: str
    advice: str

    def _advise(self, reason: str, parameter: str | None, value: str, advice: str) -> str:
        self.reason, self.parameter, self.value, self.advice = reason, parameter, value, advice
        return self.phrased(lambda name, v: f"{name}={v}" if v.isupper() else f"{name}={v!r}")

    def located(self, where: str):
        """The same error, its message led by ``where`` (a file name), fields kept."""
        self.reason = f"{where}: {self.reason}"
        self.args = (f"{where}: {self}",)
        return self

    def phrased(self, spell) -> str:
        """The message, with ``spell(parameter, value)`` naming the way out."""
        if self.parameter is None:
            return self.reason
        return f"{self.reason}{self.advice.format(spell(self.parameter, self.value))}"


class MissingUnitsError(ParameterAdvice, PartError):
    """A part file whose numbers carry no unit: the caller must say which.

    Examples
    --------
    >>> isinstance(MissingUnitsError("no units"), PartError), MissingUnitsError("x").parameter
    (True, 'units')
    """

    def __init__(self, reason: str):
        super().__init__(
            self._advise(reason, "units", "UNIT", ": give {} (the unit its numbers are in)")
        )


class UnobservableError(ParameterAdvice, PlanError):
    """Motions of the part that no probe can observe, and the coordinates left to plan.

    Attributes
    ----------
    motions : tuple of str
        Each unobserved motion, described in the part's frame.
    observable : tuple of str
        Names of the pose coordinates a plan could still bound (the planners'
        ``dofs``), empty when none is left.

    Examples
    --------
    >>> e = UnobservableError(("rotation about the centroid",), ("x", "y"))
    >>> str(e)
    "rotation about the centroid is not observable by any probe; plan the other coordinates \
with dofs='x,y'"
    >>> e.phrased(lambda name, value: f"--{name} {value}").split("; ")[1]
    'plan the other coordinates with --dofs x,y'
    """

    def __init__(self, motions: tuple, observable: tuple):
        self.motions, self.observable = tuple(motions), tuple(observable)
        names = list(self.motions)
        what = names[0] if len(names) == 1 else ", ".join(names[:-1]) + " and " + names[-1]
        reason = f"{what} {'is' if len(names) == 1 else 'are'} not observable by any probe"
        parameter = "dofs" if self.observable else None
        advice = "; plan the other coordinates with {}"
        super().__init__(self._advise(reason, parameter, ",".join(self.observable), advice))


class AssumedUnitsError(ParameterAdvice, PlanError):
    """A plan refused for a part whose file gave no units, where the unit assumed makes
    the part implausibly small or large: the refusal says how big it is and which unit
    would fit (:func:`planner.core.units.likely_unit`).

    Examples
    --------
    >>> e = AssumedUnitsError("sigma=0.5 allows rotations of 901 degrees", 0.041, "mm", "m", 41.0)
    >>> e.phrased(lambda name, value: f"--{name} {value}")  # doctest: +NORMALIZE_WHITESPACE
    'sigma=0.5 allows rotations of 901 degrees; the part is 0.041 mm across if its numbers
    are mm (the file gives no units): if they are m (41 mm across), give --units m'
    >>> isinstance(e, PlanError), e.parameter, e.value
    (True, 'units', 'm')
    """

    def __init__(
        self,
        reason: str,
        size: float,
        assumed: str,
        likely: str | None = None,
        likely_mm: float | None = None,
    ):
        what = (
            f"{reason}; the part is {size:.3g} {assumed} across if its numbers are "
            f"{assumed} (the file gives no units)"
        )
        if likely is None:
            super().__init__(self._advise(what, None, "", ""))
        else:
            advice = f": if they are {likely} ({likely_mm:.3g} mm across), give {{}}"
            super().__init__(self._advise(what, "units", likely, advice))
