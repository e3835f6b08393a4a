"""The ``jaxcr`` console command (``[project.scripts]``): one entry point, one subcommand per
command-line tool, each the tool's own parser and ``main``::

    jaxcr run CONFIG ...        python -m jaxcr.experiment (the same flags)
    jaxcr figures RESULTS ...   python -m jaxcr.figures
    jaxcr report RESULTS ...    python -m jaxcr.report
    jaxcr tune CONFIG ...       python -m jaxcr.tune
    jaxcr merge DIR             python -m jaxcr.experiment --merge DIR
    jaxcr export RESULTS ...    one plan's steps as CSV or JSON (jaxcr.export)
    jaxcr configs [--reference] the shipped configs; the config reference page

A subcommand's module is imported only when it runs (``jaxcr configs`` and ``--help`` do
not load JAX). Its entry point is ``main(argv: list[str] | None) -> int`` (the exit status),
called with the arguments after the subcommand and, where it takes one, ``prog="jaxcr
<subcommand>"`` for its ``--help``; a module's ``sys.exit`` belongs under ``if __name__ ==
"__main__":`` so that importing it runs nothing. An unknown subcommand prints one line and
exits with 2. ``python -m jaxcr.main`` is the same command.
"""

from __future__ import annotations

import difflib
import importlib
import inspect
import os
import sys
from typing import NamedTuple

from jaxcr import cli


class Command(NamedTuple):
    """A subcommand: the module whose ``entry`` function runs it, and one line of help."""

    module: str
    entry: str
    summary: str


COMMANDS: dict[str, Command] = {
    "run": Command("jaxcr.experiment", "main",
                   "run an experiment config (python -m jaxcr.experiment)"),
    "figures": Command("jaxcr.figures.__main__", "main",
                       "render a result folder's figures (python -m jaxcr.figures)"),
    "report": Command("jaxcr.report.__main__", "main",
                      "a result folder's report page (python -m jaxcr.report)"),
    "tune": Command("jaxcr.tune.cli", "main",
                    "tune planner parameters with PGPE (python -m jaxcr.tune)"),
    "merge": Command("jaxcr.experiment", "merge_main",
                     "merge the finished shards of a run (--merge DIR)"),
    "export": Command("jaxcr.export", "main",
                      "one recorded plan's steps (backbone, end pose, cables) as CSV or JSON"),
    "configs": Command("jaxcr.main", "configs_main",
                       "list the shipped configs; --reference: every config key"),
}


def _usage() -> str:
    return "usage: jaxcr [-h] [--version] COMMAND [ARGS ...]"


def _help() -> str:
    return cli.epilog(
        _usage(),
        cli.wrap("jaxcr: JAX-vectorised batch experiments for IAPF pre-grasp motion planning "
                 "of a Hooke-joint continuum robot. 'jaxcr COMMAND --help' describes each "
                 "command."),
        cli.section("commands", {k: c.summary for k, c in COMMANDS.items()}),
        cli.presets_section(_descriptions()),
        cli.examples(("jaxcr configs", "the shipped configs, by name"),
                     ("jaxcr run smoke --out /tmp/smoke", "a short check (20-50 s, compiling)"),
                     ("jaxcr run table3", "Table 3 -> results/table3/"),
                     ("jaxcr run --resume --out results/table3", "continue it after Ctrl-C"),
                     ("jaxcr figures results/table3", "its figures"),
                     ("jaxcr export results/smoke --round 0 --out plan.csv",
                      "one plan, step by step")),
        cli.wrap(cli.CONFIG_REFERENCE))


def _descriptions() -> dict[str, str]:
    from jaxcr import presets  # no jax: presets holds plain dicts

    return presets.DESCRIPTIONS


def _version() -> str:
    from importlib import metadata

    try:
        return metadata.version("jaxcr")
    except metadata.PackageNotFoundError:
        import jaxcr

        return jaxcr.__version__


def _entry(name: str):
    """The entry function of subcommand ``name`` (its module imported now); ``None`` if
    the module is not part of this installation."""
    command = COMMANDS[name]
    try:
        module = importlib.import_module(command.module)
    except ModuleNotFoundError as exc:
        if exc.name is not None and command.module.startswith(exc.name):
            return None  # the command's own module is missing, not one of its imports
        raise
    return getattr(module, command.entry, None)


def run_command(name: str, argv: list[str]) -> int:
    """Run subcommand ``name`` with ``argv``; returns its exit status."""
    entry = _entry(name)
    if entry is None:
        command = COMMANDS[name]
        print(f"error: jaxcr {name}: not available in this installation ({command.module} "
              f"has no {command.entry}(argv))", file=sys.stderr)
        return 2
    prog = f"jaxcr {name}"
    try:
        takes_prog = "prog" in inspect.signature(entry).parameters
    except (TypeError, ValueError):
        takes_prog = False
    try:
        code = entry(argv, prog=prog) if takes_prog else entry(argv)
    except SystemExit as exc:  # argparse's --help and usage errors
        code = exc.code
    if code is None:
        return 0
    return code if isinstance(code, int) else 1


# ------------------------------------------------------------------------------ configs


def configs_parser(prog: str = "jaxcr configs"):
    p = cli.Parser(prog=prog, description="List the shipped configs (the top-level configs/ "
                   "folder, installed with the package) with the first line of each; "
                   "'jaxcr run NAME' and 'jaxcr tune NAME' take them by name from any "
                   "folder.", epilog=cli.epilog(
                       cli.examples((prog, "name and first comment line of each"),
                                    (f"{prog} --path", "also where each file is"),
                                    (f"{prog} --reference > CONFIG.md",
                                     "the config reference page (docs/CONFIG.md)")),
                       cli.wrap(cli.CONFIG_REFERENCE)))
    p.add_argument("--path", action="store_true", help="also print each config's file path")
    p.add_argument("--reference", action="store_true",
                   help="print the config reference (every key: type, default, meaning) "
                        "as Markdown instead")
    return p


def configs_main(argv: list[str] | None = None, prog: str = "jaxcr configs") -> int:
    """``jaxcr configs``: the shipped configs, one line each (name, first comment line)."""
    args = configs_parser(prog).parse_args(argv)
    if args.reference:
        from jaxcr.config.reference import reference

        sys.stdout.write(reference())
        return 0
    shipped = cli.shipped_configs()
    if not shipped:
        print(f"error: no shipped configs found in {cli.configs_dir()}", file=sys.stderr)
        return 2
    print(cli.section("shipped configs (jaxcr run NAME, jaxcr tune NAME)",
                      {name: cli.first_comment(path) + (f" [{path}]" if args.path else "")
                       for name, path in shipped.items()}, width=100))
    return 0


# ------------------------------------------------------------------------------ main


def main(argv: list[str] | None = None) -> int:
    """The ``jaxcr`` command; returns the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv:
        print(_help(), file=sys.stderr)
        return 2
    head, rest = argv[0], argv[1:]
    if head in ("-h", "--help"):
        print(_help())
        return 0
    if head == "--version":
        print(f"jaxcr {_version()}")
        return 0
    if head not in COMMANDS:
        close = difflib.get_close_matches(head, list(COMMANDS), n=1)
        hint = f"did you mean {close[0]!r}?" if close else f"expected one of {', '.join(COMMANDS)}"
        print(f"error: unknown command {head!r}; {hint} (see jaxcr --help)", file=sys.stderr)
        return 2
    try:
        return run_command(head, rest)
    except BrokenPipeError:  # jaxcr configs | head
        sys.stdout = open(os.devnull, "w")  # noqa: SIM115 (nothing more is written)
        return 0


if __name__ == "__main__":
    sys.exit(main())
