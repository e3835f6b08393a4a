"""One-line, user-facing errors: every class of them and the rendering of pydantic
validation errors as ``path: what was expected, got value``.

Every error a user can cause is a ``UserError``: its ``str()`` is one line, and the
command-line tools print it as ``error: <line>`` and exit with status 2. The kinds:

* ``ConfigError``: a bad config, ``--set`` or command-line value (``jaxcr.config``);
* ``OutDirError``: an output folder that cannot hold the run (``jaxcr.storage``);
* ``ResultsError``: a result folder or file that cannot be read as its contract says
  (``jaxcr.results``);
* ``MergeError``: a sharded folder that cannot be merged (``jaxcr.shards``);
* ``BackendError``: Ray missing or its cluster unreachable (``jaxcr.distributed``).

No jax import: the command-line tools report a bad input before loading anything heavy.
"""

from __future__ import annotations

import difflib
import re
import types
import typing
from typing import Annotated, Any, Iterable

from pydantic import BaseModel


class UserError(ValueError):
    """An error the user caused and can fix; ``str()`` is one line (exit status 2)."""


class ConfigError(UserError):
    """A bad config, override or command-line value; ``str()`` is one line for the user.

    Attributes:
      path: the dotted field path (``scenario.r_tar``), or ``""``.
      message: what was expected and what was given.
    """

    def __init__(self, path: str, message: str):
        self.path, self.message = path, message
        super().__init__(f"{path}: {message}" if path else message)


class OutDirError(UserError):
    """The output directory cannot be used for this run (one line for the user)."""


class ResultsError(UserError):
    """A result folder or file that cannot be read as its contract says (one line)."""


class MergeError(UserError):
    """A sharded folder that cannot be merged (one line for the user)."""


class BackendError(UserError):
    """Ray is missing or the cluster cannot be reached (one line for the user)."""


def show(value: Any) -> str:
    """A short one-line rendering of a user value for error messages."""
    text = repr(value)
    text = " ".join(text.split())
    return text if len(text) <= 120 else text[:117] + "..."


def dotted(loc: Iterable) -> str:
    """``("variants", 0, "name")`` -> ``"variants.0.name"``."""
    return ".".join(str(p) for p in loc)


def suggest(name: str, known: list[str]) -> str:
    """``"; did you mean 'x'?"`` for the closest known name, else the list of them."""
    close = difflib.get_close_matches(name, known, n=1)
    return f"; did you mean {close[0]!r}?" if close else f"; expected one of {known}"


# ------------------------------------------------------------------------------ pydantic


def _strip(tp: Any) -> Any:
    """``tp`` without ``Annotated[...]`` and ``Optional[...]`` wrappers."""
    while True:
        origin = typing.get_origin(tp)
        if origin is Annotated:
            tp = typing.get_args(tp)[0]
        elif origin in (typing.Union, types.UnionType):
            args = [a for a in typing.get_args(tp) if a is not type(None)]
            if len(args) != 1:
                return tp
            tp = args[0]
        else:
            return tp


def _descend(tp: Any, key: Any) -> Any:
    """The type reached from ``tp`` by one step ``key`` of an error location."""
    tp = _strip(tp)
    origin = typing.get_origin(tp)
    if isinstance(tp, type) and issubclass(tp, BaseModel) and isinstance(key, str):
        field = tp.model_fields.get(key)
        return field.annotation if field else None
    if origin is list and isinstance(key, int):
        return typing.get_args(tp)[0]
    if origin is dict and isinstance(key, str):
        return typing.get_args(tp)[1]
    return None


def model_at(root: type[BaseModel], loc: tuple) -> type[BaseModel] | None:
    """The pydantic model class at location ``loc`` inside ``root``."""
    tp: Any = root
    for key in loc:
        tp = _descend(tp, key)
        if tp is None:
            return None
    tp = _strip(tp)
    return tp if isinstance(tp, type) and issubclass(tp, BaseModel) else None


def _nested_keys(model: type[BaseModel], prefix: str = "") -> dict[str, str]:
    """Every dotted key path below ``model`` (``leaf name -> full path``, first wins)."""
    out: dict[str, str] = {}
    for name, field in model.model_fields.items():
        path = f"{prefix}{name}"
        out.setdefault(name, path)
        sub = _strip(field.annotation)
        if isinstance(sub, type) and issubclass(sub, BaseModel):
            for leaf, full in _nested_keys(sub, path + ".").items():
                out.setdefault(leaf, full)
    return out


def unknown_key(root: type[BaseModel], loc: tuple,
                special: dict[tuple[str, ...], str] | None = None) -> str:
    """Message for a key that the model at ``loc[:-1]`` does not have: the closest known
    key at that level, or a key of that name deeper down (``r_tar`` ->
    ``scenario.r_tar``), or the list of known keys. ``special`` maps a location suffix
    (e.g. ``("options", "n_grasp")``) to its own message."""
    key = str(loc[-1])
    for suffix, message in (special or {}).items():
        if tuple(map(str, loc[-len(suffix):])) == suffix:
            return message
    model = model_at(root, loc[:-1])
    known = list(model.model_fields) if model else []
    close = difflib.get_close_matches(key, known, n=1)
    if close:
        return f"unknown key; did you mean {close[0]!r}?"
    if model is not None:
        deeper = _nested_keys(model)
        if key in deeper and deeper[key] != key:
            here = dotted(loc[:-1])
            return f"unknown key; did you mean {(here + '.' if here else '') + deeper[key]!r}?"
    return f"unknown key; expected one of {', '.join(known)}" if known else "unknown key"


def _line(path: str, message: str) -> str:
    return f"{path}: {message}" if path else message


_BOUNDS = {"greater_than": ">", "greater_than_equal": ">=", "less_than": "<",
           "less_than_equal": "<="}


def pydantic_message(root: type[BaseModel], err: dict,
                     special: dict[tuple[str, ...], str] | None = None) -> str:
    """One line for one pydantic error ``err`` raised while validating ``root``."""
    loc, kind, value = tuple(err["loc"]), err["type"], err.get("input")
    path = dotted(loc)
    if kind == "extra_forbidden":
        return _line(path, unknown_key(root, loc, special))
    if kind == "missing":
        return _line(path, "missing required key")
    ctx = err.get("ctx") or {}
    if kind in ("too_short", "too_long"):
        if kind == "too_short":
            expected = f"a list of at least {ctx.get('min_length')}"
        else:
            expected = f"a list of at most {ctx.get('max_length')}"
        return _line(path, f"expected {expected} items, got {show(value)}")
    if kind in _BOUNDS:
        limit = next(iter(ctx.values()))
        return _line(path, f"expected a value {_BOUNDS[kind]} {limit}, got {show(value)}")
    msg = err["msg"]
    msg = re.sub(r"^Input should be ", "expected ", msg)
    msg = re.sub(r"^Value error, ", "", msg)
    msg = msg[0].lower() + msg[1:] if msg else msg
    return _line(path, f"{msg}, got {show(value)}")
