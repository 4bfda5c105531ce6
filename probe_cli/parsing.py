"""The command line in two passes: the kind of part chooses the parser.

``probe plan``, ``compare`` and ``validate`` have a parser per kind of part
(:data:`planner.kinds.KINDS`): a planar part, a mesh, a conveyor layout of a planar
part. Each is built from the option groups of :mod:`probe_cli.options` that apply to it,
so argparse itself refuses an option of another kind ("unrecognized arguments: --speed
200 (--speed is for conveyor layouts, with --conveyor DEG)"), in one line with exit 2.

The first pass parses with a parser holding every kind's options, untyped (also what
``probe plan --help`` prints, grouped by the kinds each applies to): it finds the
subcommand, PART, ``--plan`` and ``--conveyor``. The kind follows from them
(:func:`kind_for`): ``--conveyor`` for a layout, else a plan file's own kind, else the
part's (:func:`part_kind`: a mesh file by its suffix in :mod:`planner.io.registry`, or
``mesh:NAME``). The second pass parses the whole command line with that kind's parser,
and notes which options were given (:func:`parse_args`).

Examples
--------
>>> from probe_cli.commands import COMMANDS
>>> args = parse_args(["plan", "mesh:tetrahedron", "--slivers", "keep"], COMMANDS)
>>> args.kind.name, args.slivers, args.given
('spatial', 'keep', ('slivers',))
>>> parse_args(["plan", "l-bracket", "--speed", "100"], COMMANDS)
Traceback (most recent call last):
...
probe_cli.errors.CliError: unrecognized arguments: --speed 100 (--speed is for conveyor \
layouts, with --conveyor DEG)
"""

from __future__ import annotations

import argparse
import difflib
from collections.abc import Sequence
from pathlib import Path
from types import ModuleType

from planner.io.registry import FORMATS
from planner.kinds import CONVEYOR, PLANAR, SPATIAL, Kind, kind_of
from probe_cli.errors import CliError
from probe_cli.inputs import inputs_epilog
from probe_cli.plans import read_probe_plan

__all__ = [
    "OneLineParser",
    "MESH_PREFIX",
    "LABELS",
    "part_kind",
    "kind_for",
    "new_parser",
    "build_parser",
    "parse_args",
    "refuse_beside_plan",
]

#: A built-in mesh is named ``mesh:NAME``.
MESH_PREFIX = "mesh:"

#: What a kind of part is called in help and messages.
LABELS = {PLANAR.name: "planar parts", SPATIAL.name: "meshes", CONVEYOR.name: "conveyor layouts"}


class OneLineParser(argparse.ArgumentParser):
    """An argparse parser whose errors are one line (no usage dump) and exit code 2.

    Examples
    --------
    >>> p = OneLineParser(prog="probe")
    >>> _ = p.add_argument("--trials", type=int)
    >>> p.parse_args(["--trials", "x"])
    Traceback (most recent call last):
    ...
    probe_cli.errors.CliError: argument --trials: invalid int value: 'x'
    """

    def error(self, message: str):
        raise CliError(message)


def part_kind(spec: str) -> Kind:
    """The kind of part PART names: a mesh file (by suffix) or ``mesh:NAME``, else planar.

    Examples
    --------
    >>> [part_kind(s).name for s in ("bracket.STL", "mesh:tetrahedron", "star", "a.dxf")]
    ['spatial', 'spatial', 'planar', 'planar']
    """
    if spec.startswith(MESH_PREFIX):
        return SPATIAL
    fmt = FORMATS.get(Path(spec).suffix.lower())
    # A STEP solid is a spatial part too (planner.brep).
    return SPATIAL if fmt is not None and fmt.kind in ("mesh", "solid") else PLANAR


def kind_for(first: argparse.Namespace, kinds: Sequence[Kind | None]):
    """The kind of part a command line is about, and the plan file read to know it.

    Parameters
    ----------
    first : argparse.Namespace
        The first pass's options: ``part``, ``plan``, ``conveyor`` and ``help`` where
        the command has them.
    kinds : sequence of Kind or None
        The command's kinds (``(None,)`` for a command with one parser).

    Returns
    -------
    (Kind or None, plan or None)
        The kind (None only for ``--help`` with nothing to tell it by: every kind's
        options are then shown), and the plan ``--plan`` names when it was read to
        find its kind (a planar or spatial plan; a conveyor layout is refused naming
        ``--conveyor``).

    Examples
    --------
    >>> from planner.kinds import KINDS
    >>> ns = argparse.Namespace(part="mesh:l-bracket", plan=None, conveyor="20", help=False)
    >>> kind_for(ns, KINDS)[0].name  # a belt carries planar parts: refused later, by name
    'conveyor'
    >>> kind_for(argparse.Namespace(part=None, plan=None, conveyor=None, help=True), KINDS)
    (None, None)
    """
    if len(kinds) == 1:
        return kinds[0], None
    if getattr(first, "conveyor", None) is not None and CONVEYOR in kinds:
        return CONVEYOR, None
    if getattr(first, "plan", None):
        stored = read_probe_plan(first.plan)
        return kind_of(stored), stored
    if getattr(first, "part", None) is not None:
        return part_kind(first.part), None
    return (None if getattr(first, "help", False) else PLANAR), None


def new_parser(command: str, kind: Kind | None, description: str) -> OneLineParser:
    """The parser of one kind of part for ``probe COMMAND``.

    Examples
    --------
    >>> print(new_parser("plan", SPATIAL, "Plan.").description)
    Plan. These are the options for meshes; probe plan --help lists every kind's.
    """
    if kind is not None:
        description += (
            f" These are the options for {LABELS[kind.name]}; "
            f"probe {command} --help lists every kind's."
        )
    return OneLineParser(prog=f"probe {command}", description=description)


def _options(parser: argparse.ArgumentParser) -> dict[str, argparse.Action]:
    """Option string -> action, for every option of ``parser`` (help included)."""
    return {s: a for a in parser._actions for s in a.option_strings}


def _kinds_text(names: Sequence[str]) -> str:
    """``planar parts and meshes``; a conveyor's says how to ask for one."""
    text = " and ".join(LABELS[n] for n in names)
    return text + (", with --conveyor DEG" if CONVEYOR.name in names else "")


def _fill_first_pass(p: argparse.ArgumentParser, parsers: dict) -> None:
    """Give ``p`` every option of ``parsers`` (kind -> parser), untyped and unchecked,
    grouped by the kinds that take it: the first pass, and ``--help``."""
    taken: dict[str, dict] = {}  # flag -> {kind name: action}, in the parsers' order
    positionals: dict[str, argparse.Action] = {}
    for kind, parser in parsers.items():
        for action in parser._actions:
            if isinstance(action, argparse._HelpAction):
                continue
            if not action.option_strings:
                positionals.setdefault(action.dest, action)
                continue
            name = kind.name if kind is not None else ""
            taken.setdefault(action.option_strings[0], {})[name] = action
    for action in positionals.values():
        # Optional here whatever the kind says: the second pass asks for it.
        p.add_argument(action.dest, nargs="?", metavar=action.metavar, help=action.help)
    several = len(parsers) > 1
    if several:
        p.add_argument(
            "-h",
            "--help",
            action="store_true",
            help="show this help and exit; with PART (or --plan, --conveyor): the options "
            "of that kind of part only",
        )
    else:
        p.add_argument("-h", "--help", action="help", help="show this help and exit")
    groups: dict[tuple[str, ...], argparse._ArgumentGroup] = {}
    every = tuple(k.name for k in parsers if k is not None)
    for actions in taken.values():
        key = tuple(actions)
        if key not in groups:
            if not several:
                groups[key] = p  # one parser: no kinds to tell apart
            else:
                who = "every kind of part" if key == every else _kinds_text(key)
                groups[key] = p.add_argument_group(f"options for {who}")
        action, *_ = actions.values()
        text, metavar = action.help, action.metavar
        if metavar is None and action.choices:
            metavar = "{" + ",".join(map(str, action.choices)) + "}"
        # A kind that takes fewer values (a conveyor's --noise) says so.
        for name, other in actions.items():
            if other.choices != action.choices:
                some = ", ".join(map(str, other.choices))
                text = f"{text or ''}; {LABELS[name]}: {some}".lstrip("; ")
        if action.nargs == 0:  # a flag (--quiet): no value to take
            groups[key].add_argument(
                *action.option_strings, dest=action.dest, action="store_true", help=text
            )
            continue
        groups[key].add_argument(
            *action.option_strings, dest=action.dest, nargs=action.nargs, metavar=metavar, help=text
        )


def build_parser(commands: Sequence[ModuleType]) -> argparse.ArgumentParser:
    """The ``probe`` parser of the first pass: every subcommand, with every kind's options.

    Each command module has ``NAME``, ``HELP``, ``DESCRIPTION``, ``KINDS`` (its kinds of
    part, ``(None,)`` for one parser), ``build(kind)`` (that kind's parser) and
    ``run(args)``.

    Examples
    --------
    >>> from probe_cli.commands import COMMANDS
    >>> parser = build_parser(COMMANDS)
    >>> sorted(parser._subparsers._group_actions[0].choices)
    ['compare', 'demo', 'locate', 'parts', 'plan', 'validate']
    """
    parser = OneLineParser(
        prog="probe",
        description="Near-optimal line-probing strategies.",
        epilog=inputs_epilog(),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sub = parser.add_subparsers(dest="command", required=True, parser_class=OneLineParser)
    for module in commands:
        several = len(module.KINDS) > 1
        p = sub.add_parser(
            module.NAME,
            help=module.HELP,
            description=module.DESCRIPTION
            + (
                " The options depend on the kind of part: a planar part, a mesh (a mesh "
                "file or mesh:NAME) or, with --conveyor DEG, a conveyor layout of a planar "
                "part. Each option's group says which kinds take it; "
                f"probe {module.NAME} PART --help lists one kind's."
                if several
                else ""
            ),
            add_help=False,
        )
        _fill_first_pass(p, {kind: module.build(kind) for kind in module.KINDS})
        p.set_defaults(first_pass=p)  # what --help prints when no part tells the kind
    return parser


def _unrecognized(extras: list[str], own: argparse.ArgumentParser, others: dict) -> str:
    """argparse's message for ``extras``, with a note on the first option it can place:
    the other kinds of part that take it, else the nearest option of ``own``."""
    mine = [s for s in _options(own) if s.startswith("--")]
    note = None
    for token in extras:
        if not token.startswith("-") or token == "-" or _is_number(token):
            continue
        flag = token.split("=", 1)[0]
        takers = [k.name for k, parser in others.items() if flag in _options(parser)]
        if takers:
            note = f"{flag} is for {_kinds_text(takers)}"
            break
        close = difflib.get_close_matches(flag, mine, n=1)
        if close:
            note = f"did you mean {close[0]}?"
            break
    text = "unrecognized arguments: " + " ".join(extras)
    return f"{text} ({note})" if note else text


def _is_number(token: str) -> bool:
    try:
        float(token)
    except ValueError:
        return False
    return True


def _given(parser: argparse.ArgumentParser, argv: list[str]) -> tuple[str, ...]:
    """The dests of the options ``argv`` gives, in their order (a twin of the parser
    whose options default to nothing: only what is given lands in the namespace)."""
    dests = set()
    for action in parser._actions:
        if action.option_strings and action.dest is not argparse.SUPPRESS:
            action.default = argparse.SUPPRESS
            dests.add(action.dest)
    given, _ = parser.parse_known_args(argv)
    return tuple(d for d in vars(given) if d in dests)


def parse_args(argv: Sequence[str], commands: Sequence[ModuleType]) -> argparse.Namespace:
    """Parse ``argv`` (without the program name) in the two passes.

    Parameters
    ----------
    argv : sequence of str
    commands : sequence of module
        The subcommands (:data:`probe_cli.commands.COMMANDS`).

    Returns
    -------
    argparse.Namespace
        The chosen kind's options, and ``func`` (the command's ``run``), ``kind`` (a
        :class:`planner.kinds.Kind`, None for a command of one parser), ``given`` (the
        dests of the options on the command line, in their order) and ``stored`` (the
        plan ``--plan`` names, when reading it told the kind; else None).

    Raises
    ------
    CliError
        Any usage error, in one line; an option of another kind of part names the
        kinds that take it, a misspelt one the nearest option.
    SystemExit
        After ``--help`` (code 0).

    Examples
    --------
    >>> from probe_cli.commands import COMMANDS
    >>> args = parse_args(["compare", "l-bracket", "--conveyor", "20", "--seed", "3"], COMMANDS)
    >>> args.kind.name, args.conveyor, args.seed, args.given
    ('conveyor', 20.0, 3, ('conveyor', 'seed'))
    >>> parse_args(["plan", "triangle", "--sigam", "0.3"], COMMANDS)
    Traceback (most recent call last):
    ...
    probe_cli.errors.CliError: unrecognized arguments: --sigam 0.3 (did you mean --sigma?)
    """
    argv = list(argv)
    top = build_parser(commands)
    first, _ = top.parse_known_args(argv)
    module = next(m for m in commands if m.NAME == first.command)
    rest = argv[argv.index(first.command) + 1 :]
    kind, stored = kind_for(first, module.KINDS)
    if kind is None and len(module.KINDS) > 1:  # --help, and no part to tell the kind
        first.first_pass.print_help()
        top.exit()
    parser = module.build(kind)
    args, extras = parser.parse_known_args(rest)
    if extras:
        others = {k: module.build(k) for k in module.KINDS if k is not kind}
        parser.error(_unrecognized(extras, parser, others))
    args.func = module.run
    args.kind = kind
    args.given = _given(module.build(kind), rest)
    args.stored = stored
    return args


def refuse_beside_plan(args: argparse.Namespace, sets: Sequence[str], allowed=()) -> None:
    """Refuse the first option given beside ``--plan`` that the plan file sets.

    Parameters
    ----------
    args : argparse.Namespace
        From :func:`parse_args` (``given`` says what the command line gave).
    sets : sequence of str
        The dests of the options a plan file sets (:data:`probe_cli.options.PLAN_DESTS`,
        :data:`probe_cli.options.CONVEYOR_DESTS`).
    allowed : sequence of str
        Those the command still takes beside a plan file.

    Examples
    --------
    >>> args = argparse.Namespace(given=("trials", "sigma"))
    >>> refuse_beside_plan(args, ("sigma", "eps"), allowed=("eps",))
    Traceback (most recent call last):
    ...
    probe_cli.errors.CliError: --sigma cannot be combined with --plan: the plan file sets it
    >>> refuse_beside_plan(args, ("eps",))
    """
    for dest in getattr(args, "given", ()):
        if dest in sets and dest not in allowed:
            flag = "--" + dest.replace("_", "-")
            raise CliError(f"{flag} cannot be combined with --plan: the plan file sets it")
