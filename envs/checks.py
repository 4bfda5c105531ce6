"""Checks of the environments' constructor arguments and actions.

Every argument is checked to be finite and in range when the env is built, so that
no accepted argument can put an observation outside ``observation_space`` or a NaN
into a reward. Actions follow ``Discrete.contains``, except that booleans are
refused: ``True`` is an ``int`` to Python, never a meant candidate index.

Examples
--------
>>> check_real("sigma", 0.3, low=0.0)
0.3
>>> check_real("tolerance", float("nan"), low=0.0, inclusive=True)
Traceback (most recent call last):
...
envs.errors.EnvArgumentError: tolerance must be a finite number >= 0, got nan
>>> check_action(np.int64(2), 5)
2
>>> check_action(True, 5)
Traceback (most recent call last):
...
envs.errors.EnvArgumentError: action must be an integer in [0, 5), got True
"""

from __future__ import annotations

import math
import numbers

import numpy as np

from envs.errors import EnvArgumentError

__all__ = ["check_real", "check_int", "check_action", "check_render_mode"]


def check_real(
    name: str,
    value: object,
    low: float = -math.inf,
    inclusive: bool = False,
    high: float = math.inf,
) -> float:
    """``value`` as a float, finite, above ``low`` (or equal if ``inclusive``), at most ``high``.

    Parameters
    ----------
    name : str
        The argument's name, for the message.
    value : object
        What the caller passed.
    low, high : float
        The range; ``low`` itself is allowed only when ``inclusive``.
    inclusive : bool

    Returns
    -------
    float

    Raises
    ------
    EnvArgumentError
        Not a real number, not finite, or out of range.

    Examples
    --------
    >>> check_real("eps", np.float32(0.5), low=0.0)
    0.5
    >>> check_real("dropout", 1.5, low=0.0, inclusive=True, high=1.0)
    Traceback (most recent call last):
    ...
    envs.errors.EnvArgumentError: dropout must be a finite number >= 0 and <= 1, got 1.5
    >>> check_real("sigma", True, low=0.0)
    Traceback (most recent call last):
    ...
    envs.errors.EnvArgumentError: sigma must be a finite number > 0, got True
    """
    sign = ">=" if inclusive else ">"
    span = "" if low == -math.inf else f" {sign} {low:g}"
    span += "" if high == math.inf else f"{' and' if span else ''} <= {high:g}"
    problem = f"{name} must be a finite number{span}, got {value!r}"
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise EnvArgumentError(problem)
    x = float(value)
    if not math.isfinite(x) or x < low or (x == low and not inclusive) or x > high:
        raise EnvArgumentError(problem)
    return x


def check_int(name: str, value: object, low: int, high: int | None = None) -> int:
    """``value`` as an int, at least ``low`` and at most ``high`` (numpy integers
    accepted, booleans not).

    Parameters
    ----------
    name : str
        The argument's name, for the message.
    value : object
    low : int
    high : int, optional

    Returns
    -------
    int

    Raises
    ------
    EnvArgumentError
        Not an integer, or outside ``[low, high]``.

    Examples
    --------
    >>> check_int("max_steps", np.int64(8), low=1)
    8
    >>> check_int("max_steps", 8.0, low=1)
    Traceback (most recent call last):
    ...
    envs.errors.EnvArgumentError: max_steps must be an integer >= 1, got 8.0
    >>> check_int("max_candidates", 10**9, low=3, high=100_000)
    Traceback (most recent call last):
    ...
    envs.errors.EnvArgumentError: max_candidates must be an integer in [3, 100000], got 1000000000
    """
    want = f">= {low}" if high is None else f"in [{low}, {high}]"
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral):
        raise EnvArgumentError(f"{name} must be an integer {want}, got {value!r}")
    if int(value) < low or (high is not None and int(value) > high):
        raise EnvArgumentError(f"{name} must be an integer {want}, got {value!r}")
    return int(value)


def check_action(action: object, n: int) -> int:
    """``action`` as an int in ``[0, n)``: a Python or numpy integer, or a 0-d integer array.

    Parameters
    ----------
    action : object
    n : int
        The number of actions (``Discrete(n)``).

    Returns
    -------
    int

    Raises
    ------
    EnvArgumentError
        A float, string, boolean, or an integer out of range.

    Examples
    --------
    >>> check_action(np.array(3), 5)
    3
    >>> check_action(5, 5)
    Traceback (most recent call last):
    ...
    envs.errors.EnvArgumentError: action must be an integer in [0, 5), got 5
    >>> check_action(1.0, 5)
    Traceback (most recent call last):
    ...
    envs.errors.EnvArgumentError: action must be an integer in [0, 5), got 1.0
    """
    a = action
    if isinstance(a, np.ndarray) and a.shape == () and np.issubdtype(a.dtype, np.integer):
        a = a.item()
    if isinstance(a, (bool, np.bool_)) or not isinstance(a, numbers.Integral) or not 0 <= a < n:
        raise EnvArgumentError(f"action must be an integer in [0, {n}), got {action!r}")
    return int(a)


def check_render_mode(render_mode: object, modes: list[str]) -> None:
    """Refuse a render mode the env does not offer.

    Parameters
    ----------
    render_mode : object
    modes : list of str
        The env's ``metadata["render_modes"]``.

    Raises
    ------
    EnvArgumentError
        ``render_mode`` is neither None nor one of ``modes``.

    Examples
    --------
    >>> check_render_mode(None, ["rgb_array"]), check_render_mode("rgb_array", ["rgb_array"])
    (None, None)
    >>> check_render_mode("human", ["rgb_array"])
    Traceback (most recent call last):
    ...
    envs.errors.EnvArgumentError: render_mode must be None or one of rgb_array, got 'human'
    """
    if render_mode is not None and render_mode not in modes:
        raise EnvArgumentError(
            f"render_mode must be None or one of {', '.join(modes)}, got {render_mode!r}"
        )
