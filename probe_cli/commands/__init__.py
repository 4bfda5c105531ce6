"""The subcommands, one module each, listed statically in this order.

Each module has ``NAME``, ``HELP``, ``DESCRIPTION``, ``KINDS`` (the kinds of part it has
a parser for: :data:`planner.kinds.KINDS`, or ``(None,)`` for one parser), ``build(kind)``
(that kind's parser) and ``run(args)``; :mod:`probe_cli.parsing` puts them together.
"""

from __future__ import annotations

from probe_cli.commands import compare, demo, locate, parts, plan, validate

__all__ = ["COMMANDS"]

#: Subcommand modules in the order ``probe --help`` lists them.
COMMANDS = (plan, parts, compare, validate, locate, demo)
