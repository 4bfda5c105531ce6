"""Progress of long planning work, reported to whoever listens: a plain protocol.

Planning a real part can take minutes (``probe compare idler_riser.STL`` printed nothing
for 318 s; issue 24). The planner says where it is, stage by stage, to a
:class:`Progress` listener set for the duration of a ``with reporting(...)`` block;
without one, a stage costs a context-variable lookup. The planner knows nothing of
terminals: the command line's listener draws a tqdm bar on stderr
(:mod:`probe_cli.progress`), a notebook could draw another, a test can record.

The listener is held in a :class:`contextvars.ContextVar` with the name of the task it
follows (``"plan"``, ``"compare"``), so no planning function grows a parameter for it,
and the stages of another task (the plans a comparison makes) do not move its bar.

Examples
--------
>>> class Recorder:
...     def __init__(self):
...         self.events = []
...     def start(self, task, total):
...         self.events.append(("start", task, total))
...     def step(self, label):
...         self.events.append(("step", label))
...     def finish(self):
...         self.events.append(("finish",))
...     def expect(self, total):
...         self.events.append(("expect", total))
>>> r = Recorder()
>>> with reporting(r, "plan", 3):
...     stage("plan", "candidates")
...     stage("compare", "bg, k=3")  # another task's stage: not this listener's
...     stage("plan", "cover")
>>> r.events
[('start', 'plan', 3), ('step', 'candidates'), ('step', 'cover'), ('finish',)]
>>> stage("plan", "candidates")  # nobody listens: nothing happens
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from contextvars import ContextVar
from typing import Protocol

__all__ = ["Progress", "reporting", "stage", "expect", "PLAN_STAGES"]

#: The stages of one plan, in order (``stage("plan", ...)`` in each planner).
PLAN_STAGES = ("candidates", "cover", "certificate")


class Progress(Protocol):
    """What a progress listener does: a task of ``total`` stages starts, steps, finishes.

    ``step(label)`` is called as each stage *begins* its work, so a display can say what
    is running now (``"cover"``); a task may run fewer stages than ``total`` (one
    skipped), and ``finish`` is always called, also when the work raises. ``total`` is
    None when the caller cannot tell; the planner then says it with :func:`expect`.

    Examples
    --------
    Any object with these four methods is a listener (a structural protocol):

    >>> class Count:
    ...     def start(self, task, total): self.n = 0
    ...     def step(self, label): self.n += 1
    ...     def expect(self, total): pass
    ...     def finish(self): pass
    >>> c = Count()
    >>> with reporting(c, "plan", 3):
    ...     stage("plan", "candidates")
    >>> c.n
    1
    """

    def start(self, task: str, total: int) -> None: ...

    def step(self, label: str) -> None: ...

    def finish(self) -> None: ...

    def expect(self, total: int) -> None:
        """The task now knows it has ``total`` stages (a comparison, once its k are)."""


_LISTENER: ContextVar[tuple[str, Progress] | None] = ContextVar("planner_progress", default=None)


@contextlib.contextmanager
def reporting(progress: Progress | None, task: str, total: int | None) -> Iterator[None]:
    """Report the stages of ``task`` to ``progress`` inside the block (None: to nobody).

    Examples
    --------
    >>> with reporting(None, "plan", 3):
    ...     stage("plan", "cover")
    """
    if progress is None:
        yield
        return
    token = _LISTENER.set((task, progress))
    progress.start(task, total)
    try:
        yield
    finally:
        try:
            progress.finish()
        finally:
            _LISTENER.reset(token)


def stage(task: str, label: str) -> None:
    """Say that ``task`` begins its stage ``label`` (to the listener of that task, if any).

    Examples
    --------
    >>> stage("plan", "certificate")
    """
    current = _LISTENER.get()
    if current is not None and current[0] == task:
        current[1].step(label)


def expect(task: str, total: int) -> None:
    """Say that ``task`` has ``total`` stages in all (to its listener, if any).

    Examples
    --------
    >>> expect("compare", 24)
    """
    current = _LISTENER.get()
    if current is not None and current[0] == task:
        current[1].expect(int(total))
