"""The ``probe`` command line: one layer above ``planner``, ``sim`` and ``envs``.

Each subcommand lives in its own module of :mod:`probe_cli.commands` and takes only
the options it uses. ``probe ...`` and ``python -m probe_cli ...`` behave the same.
Bad input of any kind ends with one line on stderr and exit code 2, never a
traceback. Nothing in the library imports this package.

Examples
--------
>>> from probe_cli import main
>>> main(["parts"]) == 0  # doctest: +ELLIPSIS
triangle ...
True
"""

from __future__ import annotations

from probe_cli.main import build_parser, main

__all__ = ["build_parser", "main"]
