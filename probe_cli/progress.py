"""The command line's progress bar: tqdm on stderr, for the planner's stages.

The planner reports its stages through :mod:`planner.progress` (a plain protocol, no
terminal handling); this listener draws them as a tqdm bar on stderr when stderr is a
terminal, only once the work has run for :data:`DELAY_S` (short runs print nothing
extra) and never with ``--quiet``. The bar is cleared when the work ends, so the report
that follows on stdout reads as before.

Examples
--------
>>> import argparse
>>> with bar(argparse.Namespace(quiet=True), "plan", 3):  # --quiet: no listener at all
...     pass
"""

from __future__ import annotations

import argparse
import contextlib
import sys
import threading
from collections.abc import Iterator
from typing import TextIO

from tqdm import tqdm

from planner.progress import reporting

__all__ = ["DELAY_S", "TqdmProgress", "listener_for", "bar", "add_quiet"]

#: Seconds of work before a bar appears.
DELAY_S = 2.0


class TqdmProgress:
    """A :class:`planner.progress.Progress` drawn as a tqdm bar on ``stream``.

    The bar is made only once the work has run ``delay`` seconds (a timer, so one long
    stage shows it too), and cleared when the work ends.

    Examples
    --------
    >>> import io
    >>> p = TqdmProgress(io.StringIO(), delay=60.0)
    >>> p.start("plan", 3); p.step("candidates"); p.step("cover"); p.finish()
    >>> p.done, p.stream.getvalue()  # done within the delay: nothing drawn
    (2, '')
    """

    def __init__(self, stream: TextIO, delay: float | None = None):
        self.stream = stream
        self.delay = DELAY_S if delay is None else delay
        self.done = 0
        self._bar = None
        self._task, self._total, self._label = "", None, ""
        self._lock = threading.Lock()
        self._timer: threading.Timer | None = None

    def start(self, task: str, total: int | None) -> None:
        self._task, self._total, self.done = task, total, 0
        self._timer = threading.Timer(self.delay, self._show)
        self._timer.daemon = True
        self._timer.start()

    def _show(self) -> None:
        with self._lock:
            if self._timer is None:
                return  # finished meanwhile
            self._bar = tqdm(
                total=self._total, initial=max(self.done - 1, 0), desc=f"probe {self._task}",
                file=self.stream, leave=False, dynamic_ncols=True, unit="stage",
            )  # fmt: skip
            self._bar.set_postfix_str(self._label)

    def step(self, label: str) -> None:
        with self._lock:
            if self._bar is not None and self.done:  # the previous stage is done
                self._bar.update(1)
            self.done += 1
            self._label = label
            if self._bar is not None:
                self._bar.set_postfix_str(label)

    def expect(self, total: int) -> None:
        with self._lock:
            self._total = total
            if self._bar is not None:
                self._bar.total = total
                self._bar.refresh()

    def finish(self) -> None:
        with self._lock:
            if self._timer is not None:
                self._timer.cancel()
                self._timer = None
            if self._bar is not None:
                self._bar.close()
                self._bar = None


def listener_for(args: argparse.Namespace, stream: TextIO | None = None):
    """The progress listener of a command line: None with ``--quiet`` or off a terminal.

    Parameters
    ----------
    args : argparse.Namespace
        Its ``quiet``, when the command has the option.
    stream : text stream, optional
        Where the bar goes (default ``sys.stderr``).

    Examples
    --------
    >>> import io
    >>> listener_for(argparse.Namespace(quiet=False), io.StringIO()) is None  # no terminal
    True
    """
    if getattr(args, "quiet", False):
        return None
    stream = sys.stderr if stream is None else stream
    try:
        terminal = stream.isatty()
    except (AttributeError, ValueError):  # a closed or odd stream: no bar
        terminal = False
    return TqdmProgress(stream) if terminal else None


@contextlib.contextmanager
def bar(args: argparse.Namespace, task: str, total: int | None) -> Iterator[None]:
    """A bar of ``task``'s stages on stderr for the block (see :func:`listener_for`).

    Examples
    --------
    >>> from planner.progress import stage
    >>> with bar(argparse.Namespace(quiet=False), "plan", 3):  # stderr no terminal: no bar
    ...     stage("plan", "cover")
    """
    with reporting(listener_for(args), task, total):
        yield


def add_quiet(p: argparse.ArgumentParser) -> None:
    """``--quiet``: no progress bar.

    Examples
    --------
    >>> p = argparse.ArgumentParser()
    >>> add_quiet(p)
    >>> p.parse_args(["--quiet"]).quiet, p.parse_args([]).quiet
    (True, False)
    """
    p.add_argument(
        "--quiet",
        action="store_true",
        help=f"no progress bar (one is drawn on stderr, when it is a terminal, for work "
        f"past {DELAY_S:g} s)",
    )
