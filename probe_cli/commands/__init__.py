"""The subcommands, one module each, registered statically in this order.

Each module has ``register(subparsers)``, which adds its parser and sets ``func``.
"""

from __future__ import annotations

from probe_cli.commands import compare, demo, parts, plan, validate

__all__ = ["COMMANDS"]

#: Subcommand modules in the order ``probe --help`` lists them.
COMMANDS = (plan, parts, compare, validate, demo)
