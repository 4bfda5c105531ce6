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
    """The path for a message: control characters escaped, very long names shortened."""
    text = str(path)
    if not text.isprintable():
        text = repr(text)[1:-1]
    return text if len(text) <= 160 else f"{text[:80]}...{text[-60:]}"


def one_line(exc: object, limit: int = 160) -> str:
    """An exception's text on one line, at most ``limit`` characters.

    An OSError's text repeats the (possibly huge) file name; its strerror does not.
    """
    text = getattr(exc, "strerror", None) or str(exc)
    return " ".join(text.split())[:limit]
