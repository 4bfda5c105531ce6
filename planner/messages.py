"""Text for one-line error messages: file names and exceptions made safe to print.

Examples
--------
>>> from pathlib import Path
>>> show_path(Path("a\\nb.dxf"))
'a\\\\nb.dxf'
>>> one_line(OSError(2, "No such file or directory", "x" * 500))
'No such file or directory'
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["show_path", "one_line"]


def show_path(path: Path) -> str:
    """The path for a message: control characters escaped, very long names shortened.

    Parameters
    ----------
    path : pathlib.Path
        The file named in a message.

    Returns
    -------
    str
        The path's text; a name with control characters is escaped as ``repr`` would, and
        one over 160 characters keeps its first 80 and last 60 around ``...``, so a
        message stays one readable line.

    Examples
    --------
    >>> show_path(Path("parts/wrench.dxf"))
    'parts/wrench.dxf'
    >>> len(show_path(Path("d/" + "x" * 300)))
    143
    """
    text = str(path)
    if not text.isprintable():
        text = repr(text)[1:-1]
    return text if len(text) <= 160 else f"{text[:80]}...{text[-60:]}"


def one_line(exc: object, limit: int = 160) -> str:
    """An exception's text on one line, at most ``limit`` characters.

    An OSError's text repeats the (possibly huge) file name; its strerror does not.

    Parameters
    ----------
    exc : object
        An exception (or anything with a ``str``).
    limit : int
        Most characters returned.

    Returns
    -------
    str
        ``exc.strerror`` if it has one, else ``str(exc)``, with runs of whitespace
        (newlines included) collapsed to one space, cut at ``limit``.

    Examples
    --------
    >>> one_line(ValueError("bad\\n   vertex   list"))
    'bad vertex list'
    >>> one_line(ValueError("y" * 300), limit=10)
    'yyyyyyyyyy'
    """
    text = getattr(exc, "strerror", None) or str(exc)
    return " ".join(text.split())[:limit]
