"""The config reference page (docs/CONFIG.md), generated from the config models.

``reference()`` walks the pydantic models of a config file (``models.Config`` and every
model below it, the ``tune:`` section of ``jaxcr.tune.space.TuneConfig`` too) and writes
one Markdown table per section: every key, its type (with its bounds and choices), its
default and its meaning. Nothing is listed by hand: a key added to a model appears on the
page with its type and default; its meaning is taken, in this order, from

1. the field's ``description`` (``Field(description=...)``) or its attribute docstring
   (a string right below the field in the class body);
2. the docstring of the class the model overrides (``OptionsOverrides`` -> ``Options``,
   ``ParamsOverrides`` -> ``Params``, ``RobotOverrides`` -> ``Robot``,
   ``WorldOverrides`` -> ``World``: ``SOURCES``), then the model's own docstring: an
   entry ``name: text`` (Google style ``Attributes:``) or ````name````: text inline, else
   the first sentence that names ````name````;
3. the commented sample configs of the ``jaxcr.config`` and ``jaxcr.tune`` docstrings;
4. ``NOTES``, for the few keys that nothing above documents.

``jaxcr configs --reference > docs/CONFIG.md`` (``python -m jaxcr.main configs
--reference`` in a checkout without the console command) regenerates the page;
``tests/test_commands.py`` fails when it is out of date. ``jaxcr.config.reference`` is
the function (the package exports it, as it does ``resolve``).

Length: one module for one job, the page; about a third of it is ``NOTES`` and the
docstring readers of step 2, which only this page uses.
"""

from __future__ import annotations

import ast
import dataclasses
import inspect
import math
import re
import textwrap
import types
import typing
from typing import Annotated, Any, Literal, NamedTuple, Union

from pydantic import BaseModel
from pydantic.fields import FieldInfo
from pydantic_core import PydanticUndefined

from jaxcr.config import models
from jaxcr.params import Options, Params
from jaxcr.robot import Robot

#: Overrides model -> (the class whose fields it overrides, what its ``null`` means).
SOURCES: dict[str, tuple[type, str]] = {
    "OptionsOverrides": (Options, "the preset's value; Options default"),
    "ParamsOverrides": (Params, "the preset's value; Params default"),
    "RobotOverrides": (Robot, "the paper's robot"),
    "WorldOverrides": (models.World, "the top-level world's value; its default"),
}

#: Meanings of keys that neither the models nor the classes they override document.
NOTES: dict[str, str] = {
    "scenario.kind": "which targets: `box` (Table 3's random targets in `box`), `table2` "
                     "(the fixed spatial targets P1-P3), `planar` (three targets in the x-z "
                     "plane, Section 4.2.1), `grid` (a regular grid over `box`)",
    "scenario.r_tar": "the target's radius r_tar (m); n_grasp follows from it by eq. (23)",
    "scenario.target_length": "the target cylinder's length (m; the paper gives none)",
    "scenario.box": "the sampling box of the target centre (m), `box` and `grid` kinds",
    "scenario.axis_angle": "`[min, max]` of the target axis angle (rad): the axis is "
                           "Rz(axis_angle) e_y, drawn uniformly per round (`box`)",
    "scenario.delivery_bends": "the delivery bends the `planar` kind plans with (rad), one "
                               "target each",
    "scenario.grid": "points per axis of the `grid` kind",
    "scenario.box.x": "`[min, max]` of the target centre's x (m)",
    "scenario.box.y": "`[min, max]` of the target centre's y (m)",
    "scenario.box.z": "`[min, max]` of the target centre's z (m)",
    "scenario.grid.x": "grid points along x over `scenario.box.x` (ends included; 1: the "
                       "middle)",
    "scenario.grid.y": "grid points along y over `scenario.box.y`",
    "scenario.grid.z": "grid points along z over `scenario.box.z`",
    "scenario.grid.axis_angle": "axis angles per grid point, over `scenario.axis_angle`",
    "seed": "the experiment's seed: round r's target (and its motion) is drawn from "
            "fold_in(seed, r) alone, so any round can be re-planned by itself",
    "trajectories.rounds": "the rounds whose plans are recorded step by step "
                           "(trajectories.parquet; [] = none)",
    "trajectories.variants": "the variants recorded ([] = all)",
    "paper.<name>.success_rate": "the paper's success rate of this variant (0 .. 1)",
    "paper.<name>.axis_error": "the paper's mean axis error (eq. 36) over successes",
    "paper.<name>.steps": "the paper's mean planning steps over successes",
    "obstacles[].kind": "`sphere` (`centre`, `radius`), `capsule` (`start`, `end`, "
                        "`radius`) or `box` (`centre`, `half_extents`, `rotation`)",
    "obstacles[].centre": "a sphere's or box's centre `[x, y, z]` (m, base frame)",
    "obstacles[].radius": "a sphere's radius, or a capsule's around its core segment (m)",
    "obstacles[].start": "one end `[x, y, z]` of a capsule's core segment (m)",
    "obstacles[].end": "the other end of a capsule's core segment (m)",
    "obstacles[].half_extents": "a box's half sizes `[hx, hy, hz]` along its own axes (m)",
    "tune.iterations": "PGPE iterations (each plans the whole population once)",
    "tune.sigma_learning_rate": "learning rate of the search width sigma",
    "tune.search[].name": "the searched `Params` leaf",
    "tune.search[].low": "the smallest value searched",
    "tune.search[].high": "the largest value searched",
    "tune.search[].log": "search in log space (true) or linearly",
    "tune.search[].variants": "the variants whose value it is ([] = every variant, one "
                              "shared value)",
    "tune.weights.encircled": "weight of 1 - the encircled rate in the planner loss",
    "tune.weights.collision_free": "weight of 1 - the collision-free rate",
    "tune.weights.axis_error": "weight of the mean axis error (eq. 36; 2 without successes)",
    "tune.weights.steps": "weight of the mean steps / `steps_scale`",
    "tune.weights.steps_scale": "the steps that count as 1 in the loss",
    "tune.evaluation.seed": "the held-out seed of the final evaluation (start versus tuned)",
    "tune.evaluation.rounds": "rounds per variant of the final evaluation",
    "variants": "the planner variants, each planned on the same rounds (the `variant` "
                "column); the with/without-posture comparison is two of them",
    "variants[].name": "the variant's name (the `variant` column; unique)",
    "variants[].preset": "the variant's own preset (replaces the top-level one)",
    "variants[].options": "overrides of `Options` for this variant, over the top-level ones",
    "variants[].params": "overrides of `Params` for this variant, over the top-level ones",
    "variants[].c0": "the variant's own start configuration (rad; default: the top-level "
                     "`c0`)",
    "variants[].world": "the variant's own `world` values, over the top-level `world`",
}

_NONE = type(None)


class Row(NamedTuple):
    """One key of the page."""

    key: str
    type: str
    default: str
    meaning: str


# ------------------------------------------------------------------------------ types


def _flat_meta(items) -> list:
    out = []
    for m in items:
        out += list(m.metadata) if isinstance(m, FieldInfo) else [m]
    return out


def _num(x) -> str:
    if isinstance(x, float) and math.isinf(x):
        return ".inf" if x > 0 else "-.inf"
    return f"{x:g}" if isinstance(x, float) else str(x)


def _bounds(meta: list) -> str:
    lo = hi = None
    for m in meta:
        for attr, op in (("gt", "("), ("ge", "[")):
            if getattr(m, attr, None) is not None:
                lo = (op, getattr(m, attr))
        for attr, op in (("lt", ")"), ("le", "]")):
            if getattr(m, attr, None) is not None:
                hi = (op, getattr(m, attr))
    if lo and hi:
        return f" in {lo[0]}{_num(lo[1])}, {_num(hi[1])}{hi[0]}"
    if lo:
        return f" {'>' if lo[0] == '(' else '>='} {_num(lo[1])}"
    if hi:
        return f" {'<' if hi[0] == ')' else '<='} {_num(hi[1])}"
    return ""


def type_text(tp: Any, meta: list = ()) -> str:
    """A field's type in words: ``number > 0``, ``one of `a`, `b` ``, ``list of 2 numbers``."""
    meta = list(meta)
    origin = typing.get_origin(tp)
    if origin is Annotated:
        base, *extra = typing.get_args(tp)
        return type_text(base, meta + _flat_meta(extra))
    if origin in (Union, types.UnionType):
        args = typing.get_args(tp)
        text = " or ".join(type_text(a) for a in args if a is not _NONE)
        return text + (" or null" if _NONE in args else "")
    if origin is Literal:
        values = typing.get_args(tp)
        return "one of " + ", ".join(f"`{v}`" for v in values) if len(values) > 1 \
            else f"`{values[0]}`"
    if origin is list:
        (item,) = typing.get_args(tp) or (Any,)
        lo = next((m.min_length for m in meta if getattr(m, "min_length", None)), None)
        hi = next((m.max_length for m in meta if getattr(m, "max_length", None)), None)
        what = _model_name(item) or type_text(item)
        if lo is not None and lo == hi:
            return f"list of {lo} ({what})"
        size = (f", {lo} to {hi}" if lo and hi else f", at least {lo}" if lo else
                f", at most {hi}" if hi else "")
        return f"list ({what}{size})"
    if origin is dict:
        key, value = typing.get_args(tp)
        return f"mapping: {type_text(key)} -> {_model_name(value) or type_text(value)}"
    if isinstance(tp, type) and issubclass(tp, BaseModel):
        return "section (below)"
    names = {float: "number", int: "integer", bool: "true or false", str: "string"}
    text = names.get(tp, getattr(tp, "__name__", str(tp)))
    text += _bounds(meta)
    if any(getattr(m, "allow_inf_nan", None) is True for m in meta):
        text += " (`.inf` allowed)"
    pattern = next((getattr(m, "pattern", None) for m in meta if getattr(m, "pattern", None)),
                   None)
    if pattern:
        text += f" matching `{pattern}`"
    return text


def _model_name(tp: Any) -> str | None:
    """``"a section"`` for a model type (its keys are listed below), else ``None``."""
    if isinstance(tp, type) and issubclass(tp, BaseModel):
        return "mappings, keys below"
    return None


def _inner_model(tp: Any) -> tuple[str, type[BaseModel]] | None:
    """``(how, model)`` for a field holding models: ``"."`` (a section), ``"[]."`` (a list
    of them) or ``".<name>."`` (a mapping of names to them)."""
    origin = typing.get_origin(tp)
    if origin is Annotated:
        return _inner_model(typing.get_args(tp)[0])
    if origin in (Union, types.UnionType):
        found = [x for x in (_inner_model(a) for a in typing.get_args(tp)) if x]
        return found[0] if found else None
    if isinstance(tp, type) and issubclass(tp, BaseModel):
        return ".", tp
    if origin is list:
        inner = _inner_model(typing.get_args(tp)[0])
        return ("[].", inner[1]) if inner and inner[0] == "." else None
    if origin is dict:
        inner = _inner_model(typing.get_args(tp)[1])
        return (".<name>.", inner[1]) if inner and inner[0] == "." else None
    return None


# ------------------------------------------------------------------------------ defaults


def _value(v: Any) -> str:
    """A value as YAML flow text (``null``, ``true``, ``.inf``, ``[0.2, 0.4]``)."""
    if isinstance(v, BaseModel):
        v = v.model_dump(mode="python", exclude_defaults=True)
    if v is None:
        return "null"
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return _num(v) if math.isinf(v) else repr(round(v, 6)) if v != round(v, 6) else repr(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k}: {_value(x)}" for k, x in v.items()) + "}"
    return str(v)


def _default(model: type[BaseModel], name: str, field: FieldInfo) -> str:
    if field.is_required():
        return "required"
    value = field.get_default(call_default_factory=True)
    if value is PydanticUndefined:
        return "required"
    if isinstance(value, BaseModel) and _inner_model(field.annotation):
        return "see below"
    text = f"`{_value(value)}`"
    src = SOURCES.get(model.__name__)
    if value is None and src is not None:
        inherited = _source_default(src[0], name)
        if inherited is not None:
            return f"`null`: {src[1]} `{_value(inherited)}`"
        return f"`null`: {src[1].split(';')[0]}"
    return text


def _source_default(cls: type, name: str) -> Any:
    if dataclasses.is_dataclass(cls):
        for f in dataclasses.fields(cls):
            if f.name == name and f.default is not dataclasses.MISSING:
                return f.default
        return None
    if isinstance(cls, type) and issubclass(cls, BaseModel) and name in cls.model_fields:
        f = cls.model_fields[name]
        return None if f.is_required() else f.get_default(call_default_factory=True)
    return None


# ------------------------------------------------------------------------------ meanings


def _attribute_docstrings(cls: type) -> dict[str, str]:
    """``name -> text`` of the string literals right below fields in the class body."""
    try:
        tree = ast.parse(textwrap.dedent(inspect.getsource(cls)))
    except (OSError, TypeError, SyntaxError):
        return {}
    out = {}
    body = tree.body[0].body if tree.body and isinstance(tree.body[0], ast.ClassDef) else []
    for a, b in zip(body, body[1:]):
        if (isinstance(a, ast.AnnAssign) and isinstance(a.target, ast.Name)
                and isinstance(b, ast.Expr) and isinstance(b.value, ast.Constant)
                and isinstance(b.value.value, str)):
            out[a.target.id] = " ".join(b.value.value.split())
    return out


_NAME = r"[a-z_][a-z0-9_]*"


class _Entry(NamedTuple):
    keys: tuple[str, ...]
    text: str


def _listed_entries(doc: str, names: set[str]) -> list[_Entry]:
    """Google-style entries ``name: text`` / ``a, b: text`` (continued on deeper-indented
    lines, which never start an entry of their own) whose names are all fields."""
    out: list[_Entry] = []
    lines = doc.splitlines()
    i = 0
    while i < len(lines):
        m = re.match(rf"^(\s*)({_NAME}(?:,\s*{_NAME})*):\s+(.*)$", lines[i])
        keys = [k.strip() for k in m[2].split(",")] if m else []
        i += 1
        if not m or not all(k in names for k in keys):
            continue
        indent, text = len(m[1]), [m[3]]
        while i < len(lines) and lines[i].strip() and \
                len(lines[i]) - len(lines[i].lstrip()) > indent:
            text.append(lines[i].strip())
            i += 1
        out.append(_Entry(tuple(keys), " ".join(text)))
    return out


def _paragraphs(doc: str) -> list[str]:
    return [" ".join(p.split()) for p in re.split(r"\n\s*\n", doc) if p.strip()]


def _inline_entries(doc: str, names: set[str]) -> dict[str, str]:
    """Prose entries ````name````: text, up to the next such entry, or the next sentence
    that starts with a field's name, or the paragraph's end."""
    out: dict[str, str] = {}
    head = re.compile(rf"((?:``{_NAME}``(?:,\s*|\s+and\s+)?)+):\s")
    starts = re.compile(rf"(?<=[.;])\s+(?=``({_NAME})``)")
    for par in _paragraphs(doc):
        found = [(m, re.findall(rf"``({_NAME})``", m[1])) for m in head.finditer(par)]
        found = [(m, ks) for m, ks in found if all(k in names for k in ks)]
        cuts = sorted({m.start() for m, _ in found} |
                      {m.start() for m in starts.finditer(par) if m[1] in names} | {len(par)})
        for m, keys in found:
            end = next(c for c in cuts if c > m.start())
            text = par[m.end():end].strip().rstrip(";,").strip()
            for k in keys:
                out.setdefault(k, text)
    return out


def _mentions(doc: str, name: str) -> str | None:
    """The first sentence of ``doc`` that describes ````name````: it starts with it, or
    has it followed by a parenthesis (````slots```` (lanes computed ...))."""
    for par in _paragraphs(doc):
        for sentence in re.split(r"(?<=[.])\s+(?=[A-Z`])", par):
            s = sentence.strip()
            if re.match(rf"``{name}(``|:)", s) or f"``{name}`` (" in s:
                return s
    return None


#: Modules whose docstrings hold a commented sample config (``key: value  # meaning``).
SAMPLES = ("jaxcr.config", "jaxcr.tune")


def _sample_comments() -> dict[str, str]:
    """Dotted key -> the comment on its line in the sample configs of ``SAMPLES``'
    docstrings (nesting read from the indentation; list items are not followed)."""
    import importlib

    out: dict[str, str] = {}
    for name in SAMPLES:
        try:
            doc = importlib.import_module(name).__doc__ or ""
        except ImportError:
            continue
        stack: list[tuple[int, str]] = []
        last = None  # the key of the last key line (a flow value may go on below it)
        for line in doc.splitlines():
            m = re.match(rf"^(\s*)({_NAME}):(.*)$", line)
            indent = len(line) - len(line.lstrip())
            if not m or indent < 4:  # samples are indented literal blocks
                comment = re.search(r"#\s*(.+)$", line)
                if last and stack and indent > stack[-1][0] and comment:
                    out[last] = f"{out.get(last, '')} {comment[1].strip()}".strip()
                elif line.strip() and not line.lstrip().startswith(("-", "#")):
                    stack, last = [], None
                continue
            while stack and stack[-1][0] >= indent:
                stack.pop()
            stack.append((indent, m[2]))
            last = ".".join(k for _, k in stack)
            comment = re.search(r"#\s*(.+)$", m[3])
            if comment:
                out.setdefault(last, comment[1].strip())
    return out


def _first_sentence(doc: str | None) -> str:
    pars = _paragraphs(doc or "")
    if not pars:
        return ""
    return re.split(r"(?<=\.)\s+(?=[A-Z`])", pars[0])[0]


def _is_own_doc(model: type) -> str:
    """The model's own docstring (not one inherited from ``Strict``/``BaseModel``)."""
    doc = model.__dict__.get("__doc__")
    return inspect.cleandoc(doc) if isinstance(doc, str) else ""


def meanings(model: type[BaseModel], prefix: str) -> dict[str, str]:
    """Every field of ``model`` -> its meaning (the order of the module docstring)."""
    names = set(model.model_fields)
    found: dict[str, str] = {}
    for name, f in model.model_fields.items():
        if f.description:
            found[name] = " ".join(f.description.split())
    for name, text in _attribute_docstrings(model).items():
        found.setdefault(name, text)
    docs = []
    if model.__name__ in SOURCES:
        src = SOURCES[model.__name__][0]
        docs.append(_is_own_doc(src) if isinstance(src, type) and issubclass(src, BaseModel)
                    else inspect.cleandoc(src.__doc__ or ""))
    docs.append(_is_own_doc(model))
    for doc in docs:
        listed = _listed_entries(doc, names)
        for entry in listed:
            for k in entry.keys:  # a group's text is the whole entry, head included
                found.setdefault(k, entry.text if len(entry.keys) == 1 else
                                 f"{', '.join(entry.keys)}: {entry.text}")
        for name, text in _inline_entries(doc, names).items():
            found.setdefault(name, text)
        for name in names - set(found):  # defined inside another entry ("a: m; b: rad")
            entry = next((e for e in listed if re.search(rf"\b{name}:", e.text)), None)
            if entry is not None:
                found[name] = f"{', '.join(entry.keys)}: {entry.text}"
    for doc in docs:
        for name in names - set(found):
            text = _mentions(doc, name)
            if text:
                found[name] = text
    samples = _sample_comments()
    for name in names - set(found):
        if prefix + name in samples:
            found[name] = samples[prefix + name]
    for name in names - set(found):
        if prefix + name in NOTES:
            found[name] = NOTES[prefix + name]
    for name in names - set(found):  # a section: the first sentence of its model
        inner = _inner_model(model.model_fields[name].annotation)
        if inner is not None and _first_sentence(_is_own_doc(inner[1])):
            found[name] = _first_sentence(_is_own_doc(inner[1]))
    return found


# ------------------------------------------------------------------------------ the page


def rows(model: type[BaseModel], prefix: str = "",
         skip: set[str] = frozenset()) -> list[tuple[str, type[BaseModel], list[Row]]]:
    """``(section key, model, rows)`` for ``model`` and every model below it, depth first
    (``skip``: top-level fields to leave out)."""
    mean = meanings(model, prefix)
    here: list[Row] = []
    out = [(prefix.rstrip("."), model, here)]
    for name, f in model.model_fields.items():
        if name in skip:
            continue
        key = prefix + name
        tp = type_text(f.annotation, list(f.metadata))
        here.append(Row(key, tp, _default(model, name, f), mean.get(name, "")))
        inner = _inner_model(f.annotation)
        if inner is not None:
            out += rows(inner[1], key + inner[0])
    return out


def _cell(text: str) -> str:
    text = re.sub(r"``([^`]+)``", r"`\1`", " ".join(text.split()))
    return text.replace("|", "\\|") or "—"


def _table(section_rows: list[Row]) -> list[str]:
    lines = ["| key | type | default | meaning |", "|---|---|---|---|"]
    for r in section_rows:
        lines.append(f"| `{r.key}` | {_cell(r.type)} | {_cell(r.default)} | {_cell(r.meaning)} |")
    return lines


def _sections(found, level: str = "##") -> list[str]:
    out = []
    for key, model, section_rows in found:
        if not section_rows:
            continue
        title = f"`{key}`" if key else "Top level"
        out += ["", f"{level} {title}", ""]
        intro = _first_sentence(_is_own_doc(model)) if key else ""
        if intro:
            out += [_cell(intro), ""]
        out += _table(section_rows)
    return out


def reference(tune: bool = True) -> str:
    """The config reference page as Markdown (``tune``: with the ``tune:`` section of tune
    configs)."""
    head = [
        "# Config reference",
        "",
        "<!-- Generated from the config models by `jaxcr configs --reference > "
        "docs/CONFIG.md` (in a checkout: `python -m jaxcr.main configs --reference`); do "
        "not edit by hand: tests/test_commands.py fails when it is out of date. -->",
        "",
        "Every key of an experiment config (`jaxcr run CONFIG`, `configs/*.yaml`; the "
        "models are `jaxcr/config/models.py`) and of a tune config's `tune:` section "
        "(`jaxcr tune CONFIG`; `jaxcr/tune/space.py`): its type, default and meaning. "
        "`a.b` is key `b` of section `a`; `variants[].name` is `name` in each item of the "
        "`variants` list (`--set variants.0.name=...` sets the first); `paper.<name>.x` is "
        "`x` under any name of the `paper` mapping. A `null` default under `options`, "
        "`params` or `robot` means the value of the preset or of the paper's robot (shown "
        "beside it); under `variants[].world`, the top-level `world`'s. Lengths are in m, "
        "angles in rad unless a key says otherwise (`world` uses deg and deg/s where it "
        "says so). Cross-field checks (ranges that depend on other keys, names that must "
        "exist) are `jaxcr.config.resolve`'s and are named in its one-line errors.",
    ]
    body = _sections(rows(models.Config))
    if tune:
        from jaxcr.tune.space import TuneConfig  # the tune package imports the config's

        extra = set(TuneConfig.model_fields) - set(models.Config.model_fields)
        found = []
        for name in sorted(extra):
            found += rows(TuneConfig, skip=set(TuneConfig.model_fields) - {name})
        body += ["", "## Tune configs", "",
                 "A tune config is an experiment config plus these keys (`jaxcr tune`, "
                 "`configs/tune_*.yaml`)."]
        body += _sections(found, "###")
    return "\n".join(head + body) + "\n"

