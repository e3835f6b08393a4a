"""Shared command-line plumbing: one-line errors with exit status 2, interruption by signal,
the ``CONFIG`` argument (a path, or the name of a shipped config) and the pieces of every
``--help`` (no jax import).

Shipped configs: the repository's top-level ``configs/*.yaml``. The package reaches them
as ``jaxcr/configs``, a symlink to ``../configs`` in a checkout (an editable install reads
them there) and a real folder in a wheel (setuptools copies the files the symlink points
to: ``[tool.setuptools.package-data]`` in pyproject.toml), so ``jaxcr run table3`` works
from any folder however jaxcr was installed.
"""

from __future__ import annotations

import argparse
import difflib
import re
import signal
import sys
import textwrap
from pathlib import Path

from jaxcr.errors import ConfigError

#: Where every config key is documented (generated: ``jaxcr.config.reference``).
CONFIG_REFERENCE = ("every config key, its type, default and meaning: docs/CONFIG.md "
                    "(also printed by: jaxcr configs --reference)")


#: The width of the hand-made parts of ``--help``.
WIDTH = 88


class Parser(argparse.ArgumentParser):
    """argparse with one-line errors and exit status 2; the description and epilog are
    printed as written (``RawDescriptionHelpFormatter``)."""

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("formatter_class", argparse.RawDescriptionHelpFormatter)
        if kwargs.get("description"):
            kwargs["description"] = wrap(kwargs["description"])
        super().__init__(*args, **kwargs)

    def error(self, message: str):  # type: ignore[override]
        print(f"error: {message} (see --help)", file=sys.stderr)
        raise SystemExit(2)


def add_backend_arguments(parser: argparse.ArgumentParser, backend_help: str) -> None:
    """``--backend {local,ray}`` and ``--address`` (``jaxcr.distributed``), as the
    experiment and the tuner take them."""
    parser.add_argument("--backend", choices=("local", "ray"), default="local",
                        help=backend_help)
    parser.add_argument("--address", help="--backend ray: the cluster address (default: a "
                        "local Ray instance; 'auto' for the cluster of this node)")


class Interrupted(Exception):
    """SIGTERM arrived (``raise_interrupted`` is the handler): a run stops, keeping what it
    finished."""

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


def raise_interrupted(signum, _frame):
    """A signal handler that raises ``Interrupted``."""
    raise Interrupted(signum)


# ------------------------------------------------------------------------------ --help


def plain(text: str) -> str:
    """Docstring text for a terminal: ````x```` -> ``x``."""
    return re.sub(r"``([^`]*)``", r"\1", text)


def section(title: str, entries: dict[str, str], width: int = WIDTH) -> str:
    """``title:`` then one wrapped, indented line per ``name  text`` entry (a ``--help``
    epilog block)."""
    pad = max((len(k) for k in entries), default=0) + 2
    lines = [f"{title}:"]
    for name, text in entries.items():
        lines += textwrap.wrap(plain(text), width, initial_indent=f"  {name:<{pad}}",
                               subsequent_indent=" " * (pad + 2))
    return "\n".join(lines)


def presets_section(descriptions: dict[str, str]) -> str:
    """The presets a config's ``preset:`` may name, one line each
    (``jaxcr.presets.DESCRIPTIONS``)."""
    return section("presets (preset: in a config, or --set preset=NAME)", descriptions)


def wrap(text: str, width: int = WIDTH) -> str:
    """Prose for ``--help``: each paragraph (blank-line separated) filled to ``width``."""
    return "\n\n".join(textwrap.fill(" ".join(plain(par).split()), width)
                       for par in text.strip().split("\n\n"))


def examples(*lines: str | tuple[str, str]) -> str:
    """An ``examples:`` block: each entry a command or ``(command, what it does)``; the
    comments are aligned (a command too long for that gets its comment on the next line)."""
    pairs = [(x, "") if isinstance(x, str) else x for x in lines]
    col = min(max(len(c) for c, _ in pairs), 56) + 2
    out = ["examples:"]
    for command, what in pairs:
        if not what:
            out.append(f"  {command}")
        elif len(command) < col:
            out.append(f"  {command:<{col}}# {what}")
        else:
            out += [f"  {command}", f"  {'':<{col}}# {what}"]
    return "\n".join(out)


def epilog(*blocks: str) -> str:
    """Blocks of an epilog, separated by blank lines."""
    return "\n\n".join(b.strip("\n") for b in blocks if b)


# ------------------------------------------------------------------------------ CONFIG


def configs_dir() -> Path:
    """The folder of the shipped configs: ``jaxcr/configs`` (the package data of an
    installed wheel; a symlink to ``configs/`` in a checkout), else the checkout's
    ``configs/`` beside the package (a checkout without symlinks)."""
    here = Path(__file__).parent
    inside = here / "configs"
    return inside if inside.is_dir() else here.parent / "configs"


def shipped_configs() -> dict[str, Path]:
    """Every shipped config by name (the file's stem), sorted."""
    folder = configs_dir()
    files = sorted(folder.glob("*.yaml")) if folder.is_dir() else []
    return {p.stem: p for p in files}


def first_comment(path: Path) -> str:
    """A config file's first comment: the first sentence of its leading comment lines,
    without the ``#`` (``""`` if it has none)."""
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError):
        return ""
    block = []
    for line in lines:
        if line.lstrip().startswith("#"):
            block.append(line.lstrip().lstrip("#").strip())
        elif block or line.strip():
            break
    text = " ".join(x for x in block if x)
    m = re.search(r"(?<=[.?!])\s+(?=[A-Z])", text)
    text = text[:m.start()] if m else text
    return text if len(text) <= 200 else text[:text.rfind(" ", 0, 197)] + " ..."


def config_path(arg: str | Path) -> Path:
    """The file a ``CONFIG`` argument names: an existing file first, else a shipped config
    by name (``table3`` or ``table3.yaml``; also when the current folder holds a folder of
    that name, such as a run's output ``smoke/``). A bare name that is neither raises
    ``ConfigError`` (``config: ...``, one line with the closest shipped names); a path
    (one with a folder in it) that does not exist is returned as it is, so reading it
    says why (``config: cannot read ...``)."""
    text = str(arg)
    path = Path(text)
    if path.is_file() or text == "":
        return path
    shipped = shipped_configs()
    name = path.name[:-len(".yaml")] if path.name.endswith(".yaml") else path.name
    bare = len(path.parts) == 1 and not path.is_absolute()
    if bare and name in shipped:
        return shipped[name]
    if path.exists():  # a folder, not a config: reading it says so
        return path
    if not bare:
        return path
    close = difflib.get_close_matches(name, list(shipped), n=3)
    hint = (f"did you mean {' or '.join(repr(c) for c in close)}?" if close else
            "jaxcr configs lists them")
    raise ConfigError("config", f"no file {text!r} here and no shipped config {name!r}; "
                                f"{hint}")
