"""Length units: names, conversion factors, DXF ``$INSUNITS`` codes and unit-suffixed lengths.

A part carries the unit of its coordinates (``Part.units``); sigma, eps and Gamma share
it. The planner's defaults are physical lengths in millimetres (the thesis's tens of
mils and one mil) and are converted into the part's unit, so an inch drawing gets
sigma = 0.5 mm = 0.019685 in, not 0.5 in. Lengths typed by a user may carry a unit
(``0.5mm``, ``0.02in``, ``20mil``); a bare number is in the part's unit.

Examples
--------
>>> from planner.core.units import Length, convert, parse_length
>>> round(convert(0.5, "mm", "in"), 6)
0.019685
>>> d = parse_length("20mil")
>>> float(d), d.unit, round(d.in_units("mm"), 6)
(20.0, 'mil', 0.508)
>>> parse_length("0.3").in_units("in")
0.3
"""

from __future__ import annotations

import math
import re

from planner.errors import PartError

__all__ = [
    "MM_PER_UNIT",
    "INSUNITS",
    "GUESSED_UNITS",
    "likely_unit",
    "canonical_unit",
    "mm_per_unit",
    "convert",
    "Length",
    "parse_length",
    "dxf_units",
]

#: Millimetres per unit, by canonical name (exact definitions: 1 in = 25.4 mm, ...).
MM_PER_UNIT: dict[str, float] = {
    "nm": 1e-6,
    "angstrom": 1e-7,
    "um": 1e-3,
    "uin": 25.4e-6,
    "mil": 25.4e-3,
    "mm": 1.0,
    "cm": 10.0,
    "in": 25.4,
    "dm": 100.0,
    "ft": 304.8,
    "yd": 914.4,
    "m": 1000.0,
    "dam": 1e4,
    "hm": 1e5,
    "km": 1e6,
    "mi": 1609344.0,
    "Gm": 1e12,
    "au": 1.495978707e14,
    "ly": 9.4607304725808e18,
    "pc": 3.0856775814913673e19,
    "us_in": 1000.0 / 39.37,
    "us_ft": 12000.0 / 39.37,
    "us_yd": 36000.0 / 39.37,
    "us_mi": 63360000.0 / 39.37,
}

#: Every DXF ``$INSUNITS`` code (AutoCAD's table); 0 is "unitless" (None).
INSUNITS: dict[int, str | None] = {
    0: None,
    1: "in",
    2: "ft",
    3: "mi",
    4: "mm",
    5: "cm",
    6: "m",
    7: "km",
    8: "uin",
    9: "mil",
    10: "yd",
    11: "angstrom",
    12: "nm",
    13: "um",
    14: "dm",
    15: "dam",
    16: "hm",
    17: "Gm",
    18: "au",
    19: "ly",
    20: "pc",
    21: "us_ft",
    22: "us_in",
    23: "us_yd",
    24: "us_mi",
}

# Spellings users and files use, mapped to the canonical names above.
_ALIASES = {
    "millimeter": "mm",
    "millimetre": "mm",
    "millimeters": "mm",
    "millimetres": "mm",
    "inch": "in",
    "inches": "in",
    '"': "in",
    "mils": "mil",
    "thou": "mil",
    "µm": "um",
    "μm": "um",
    "micron": "um",
    "microns": "um",
    "micrometer": "um",
    "micrometre": "um",
    "centimeter": "cm",
    "centimetre": "cm",
    "meter": "m",
    "metre": "m",
    "meters": "m",
    "metres": "m",
    "foot": "ft",
    "feet": "ft",
    "'": "ft",
    "yard": "yd",
    "yards": "yd",
    "mile": "mi",
    "miles": "mi",
    "kilometer": "km",
    "kilometre": "km",
    "nanometer": "nm",
    "decimeter": "dm",
    "decimetre": "dm",
    "microinch": "uin",
    "microinches": "uin",
}

_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
_LENGTH = re.compile(rf"^\s*({_NUMBER})\s*([^\d\s.+-][^\s]*)?\s*$")


def canonical_unit(name: object) -> str | None:
    """The canonical name of a unit, or None when it is not a known length unit.

    Examples
    --------
    >>> canonical_unit("Inches"), canonical_unit("mm"), canonical_unit("furlong")
    ('in', 'mm', None)
    """
    if not isinstance(name, str):
        return None
    text = name.strip()
    if text in MM_PER_UNIT:
        return text
    low = text.lower()
    if low in MM_PER_UNIT:
        return low
    return _ALIASES.get(low)


def mm_per_unit(name: str) -> float:
    """Millimetres in one ``name``.

    Parameters
    ----------
    name : str
        A length unit or one of its aliases (``"in"``, ``"inch"``, ``"mil"``, ``"m"``...),
        case-insensitive.

    Returns
    -------
    float
        The unit's length in millimetres.

    Raises
    ------
    PartError
        ``name`` is not a known length unit.

    Examples
    --------
    >>> mm_per_unit("in"), mm_per_unit("mil"), mm_per_unit("m")
    (25.4, 0.0254, 1000.0)
    >>> try:
    ...     mm_per_unit("furlong-ish")
    ... except PartError as exc:
    ...     print(str(exc)[:38])
    unknown length unit 'furlong-ish' (kno
    """
    unit = canonical_unit(name)
    if unit is None:
        known = ", ".join(list(MM_PER_UNIT)[:12])
        raise PartError(f"unknown length unit {name!r:.40} (known: {known}, ...)")
    return MM_PER_UNIT[unit]


#: Units a file without any may have been drawn in, for :func:`likely_unit`.
GUESSED_UNITS = ("mm", "cm", "m", "in", "um")


def likely_unit(size: float, assumed: str) -> str | None:
    """The unit, other than ``assumed``, that makes a part ``size`` across (in ``assumed``
    units) a size parts usually have: nearest 50 mm on a log scale, between 2 mm and 2 m.

    For a file that gives no units, whose numbers were read in ``assumed``: which unit
    to suggest when the part is implausibly small or large in it. None when no other
    unit gives a plausible size.

    Examples
    --------
    >>> likely_unit(0.041, "mm"), likely_unit(1.6, "mm"), likely_unit(5000.0, "mm")
    ('m', 'in', 'um')
    >>> likely_unit(1e-9, "mm") is None
    True
    """
    size_mm = float(size) * mm_per_unit(assumed)
    best, score = None, math.inf
    for unit in GUESSED_UNITS:
        if unit == canonical_unit(assumed):
            continue
        mm = size_mm / mm_per_unit(assumed) * mm_per_unit(unit)
        if 2.0 <= mm <= 2000.0 and abs(math.log(mm / 50.0)) < score:
            best, score = unit, abs(math.log(mm / 50.0))
    return best


def convert(value: float, from_unit: str, to_unit: str) -> float:
    """``value`` in ``from_unit`` expressed in ``to_unit``.

    Examples
    --------
    >>> convert(1.0, "in", "mil")
    1000.0
    """
    if canonical_unit(from_unit) == canonical_unit(to_unit) is not None:
        return float(value)
    return float(value) * mm_per_unit(from_unit) / mm_per_unit(to_unit)


class Length(float):
    """A length as typed: its number, and its unit (None: the part's unit).

    It is a ``float`` (the number as typed) so code that ignores units keeps working;
    :meth:`in_units` gives the value in a part's unit.

    Examples
    --------
    >>> Length(0.5, "mm").in_units("in") == 0.5 / 25.4
    True
    >>> str(Length(0.02, "in")), str(Length(3.0))
    ('0.02 in', '3')
    """

    unit: str | None

    def __new__(cls, value: float, unit: str | None = None) -> Length:
        obj = super().__new__(cls, value)
        obj.unit = None if unit is None else (canonical_unit(unit) or unit)
        return obj

    def in_units(self, units: str) -> float:
        """The value in ``units`` (the number itself when no unit was given).

        Raises
        ------
        PartError
            A unit was given but it or ``units`` is not a known length unit.
        """
        if self.unit is None:
            return float(self)
        if canonical_unit(units) is None:
            raise PartError(
                f"the part's units {units!r:.40} are not a known length unit: "
                f"give {float(self):g} without a unit, or load the part in a known unit"
            )
        return convert(float(self), self.unit, units)

    def __str__(self) -> str:
        return f"{float(self):g}" + ("" if self.unit is None else f" {self.unit}")

    def __repr__(self) -> str:
        return f"Length({float(self)!r}, {self.unit!r})"

    def __reduce__(self):
        return (Length, (float(self), self.unit))


def parse_length(text: str) -> Length:
    """A number with an optional unit suffix (``0.5mm``, ``0.02 in``, ``20mil``, ``3``).

    Raises
    ------
    ValueError
        Not a number, or an unknown unit (message names it).

    Examples
    --------
    >>> parse_length("1e-3 m").in_units("mm")
    1.0
    >>> parse_length("2 furlongs")
    Traceback (most recent call last):
    ...
    ValueError: unknown length unit 'furlongs' in '2 furlongs'
    """
    match = _LENGTH.match(text) if isinstance(text, str) else None
    if match is None:
        raise ValueError(f"expected a number with an optional unit like 0.5mm, got {text!r:.40}")
    number, unit = match.groups()
    value = float(number)
    if not math.isfinite(value):
        raise ValueError(f"expected a finite number, got {text!r:.40}")
    if unit is None:
        return Length(value)
    canon = canonical_unit(unit)
    if canon is None:
        raise ValueError(f"unknown length unit {unit!r:.40} in {text!r:.40}")
    return Length(value, canon)


def dxf_units(insunits: object, measurement: object) -> str | None:
    """The unit a DXF drawing declares: ``$INSUNITS``, else ``$MEASUREMENT``, else None.

    ``$INSUNITS`` 0 (or absent) means unitless; then ``$MEASUREMENT`` 0 is imperial
    (inches) and 1 metric (millimetres). None means the drawing does not say.

    Examples
    --------
    >>> dxf_units(9, None), dxf_units(0, 0), dxf_units(None, 1), dxf_units(0, None)
    ('mil', 'in', 'mm', None)
    """
    if isinstance(insunits, int) and INSUNITS.get(insunits) is not None:
        return INSUNITS[insunits]
    if measurement in (0, 1):
        return "in" if measurement == 0 else "mm"
    return None
