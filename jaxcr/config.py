"""Experiment configuration: YAML file -> validated, frozen ``Config`` -> resolved variants.

A config file describes one experiment (docs in ``configs/*.yaml``)::

    name: table3            # default: the file's stem; output dir default results/<name>/
    seed: 0
    rounds: 1000            # rounds per variant; table2/planar: leave out (= their 3 targets)
    precision: float64      # float32 | float64
    chunk_size: 250         # rounds per Parquet part
    scenario: {kind: box, r_tar: 0.12, target_length: 0.5,
               box: {x: [0.2, 0.4], y: [-0.2, 0.2], z: [0.3, 0.4]},
               axis_angle: [0.5236, 1.0472], delivery_bends: [-0.2, 0.0, 0.2]}
    c0: [...]               # start configuration (default: the paper's C0 for the scenario)
    robot: {}               # overrides of Robot's numeric fields
    preset: paper_best      # a name in jaxcr.presets.PRESETS
    options: {}             # overrides of Options (n_grasp is computed, not set)
    params: {}              # overrides of Params
    variants: [{name, preset?, options?, params?}, ...]
    engine: {chunk_steps: 32, bucket_factor: 4, cpu_fma: false}
    trajectories: {rounds: [], variants: []}   # rounds to record per step; [] variants = all
    paper: {variant_name: {success_rate, axis_error, steps}}

Every variant is resolved in this order: top-level ``preset`` -> top-level
``options``/``params`` -> the variant's ``preset`` -> the variant's ``options``/``params``.

``scenario.kind`` ``table2`` and ``planar`` have a fixed target set (P1-P3, one target
per delivery bend): ``rounds`` defaults to that count and, if given, must equal it.

Every error is a ``ConfigError`` whose text is one line ``path: what was expected, got
value``; nothing here touches the file system except reading the config file.
"""

from __future__ import annotations

import dataclasses
import difflib
import hashlib
import json
import math
import re
import types
import typing
from pathlib import Path
from typing import Annotated, Any, Literal, Optional

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, create_model

from jaxcr import presets
from jaxcr.params import CHOICES, Options, Params

# ------------------------------------------------------------------------------ errors


class ConfigError(ValueError):
    """A bad config, override or command-line value; ``str()`` is one line for the user."""

    def __init__(self, path: str, message: str):
        self.path, self.message = path, message
        super().__init__(f"{path}: {message}" if path else message)


def _show(value: Any) -> str:
    """A short one-line rendering of a user value for error messages."""
    text = repr(value)
    text = " ".join(text.split())
    return text if len(text) <= 120 else text[:117] + "..."


def _dotted(loc: tuple) -> str:
    return ".".join(str(p) for p in loc)


# ------------------------------------------------------------------------------ YAML

_FLOAT = re.compile(
    r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
    |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
    |[-+]?\.[0-9_]+(?:[eE][-+]?[0-9]+)?
    |[-+]?\.(?:inf|Inf|INF)
    |\.(?:nan|NaN|NAN))$""",
    re.X,
)


class _Loader(yaml.SafeLoader):
    """Safe YAML loader that also reads ``1e-3`` as a float (YAML 1.2) and rejects
    duplicate mapping keys."""

    def construct_mapping(self, node, deep=False):
        seen = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=True)
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    None, None, f"duplicate key {key!r}", key_node.start_mark
                )
            seen.add(key)
        return super().construct_mapping(node, deep)


_Loader.yaml_implicit_resolvers = {
    k: [r for r in v if r[0] != "tag:yaml.org,2002:float"]
    for k, v in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
_Loader.add_implicit_resolver("tag:yaml.org,2002:float", _FLOAT, list("-+0123456789."))


def parse_yaml(text: str, where: str) -> Any:
    """YAML text -> Python data (``ConfigError`` naming ``where`` and the position)."""
    try:
        return yaml.load(text, Loader=_Loader)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        pos = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(exc, "problem", None) or str(exc)
        raise ConfigError(where, f"invalid YAML{pos}: {' '.join(str(problem).split())}") from None


# ------------------------------------------------------------------------------ models


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, strict=True)


Finite = Annotated[float, Field(allow_inf_nan=False)]
Range = Annotated[list[Finite], Field(min_length=2, max_length=2)]
PosFloat = Annotated[float, Field(gt=0, allow_inf_nan=False)]
PosInt = Annotated[int, Field(gt=0)]


class Box(_Model):
    """Table 3 sampling box for the target centre (m), each ``[min, max]``."""

    x: Range = [0.2, 0.4]
    y: Range = [-0.2, 0.2]
    z: Range = [0.3, 0.4]


class Scenario(_Model):
    """Which targets the rounds plan for (``jaxcr.scenarios``)."""

    kind: Literal["box", "table2", "planar"] = "box"
    r_tar: PosFloat = 0.12
    target_length: PosFloat = 0.5
    box: Box = Box()
    axis_angle: Range = [math.pi / 6, math.pi / 3]
    delivery_bends: Annotated[list[Finite], Field(min_length=1)] = [-0.2, 0.0, 0.2]


class RobotOverrides(_Model):
    """Overrides of ``jaxcr.robot.Robot``'s numeric fields (m, rad)."""

    q_max: Optional[PosFloat] = None
    r_cr: Optional[PosFloat] = None
    cable_hole_radius: Optional[PosFloat] = None
    disk_spacing: Optional[PosFloat] = None


def _options_model() -> type[BaseModel]:
    """Overrides of ``Options``: one optional field per choice in ``CHOICES`` (values
    from there) plus the positive integers (``max_steps``); ``n_grasp`` is computed."""
    fields: dict[str, Any] = {}
    for f in dataclasses.fields(Options):
        if f.name == "n_grasp":
            continue
        if f.name in CHOICES:
            fields[f.name] = (Optional[Literal[CHOICES[f.name]]], None)  # type: ignore[valid-type]
        else:
            fields[f.name] = (Optional[PosInt], None)
    return create_model("OptionsOverrides", __base__=_Model, **fields)


def _params_model() -> type[BaseModel]:
    """Overrides of ``Params``: gains ``k_*`` >= 0, everything else > 0 and finite
    except ``max_joint_step``, which may be ``.inf`` (no cap)."""
    fields: dict[str, Any] = {}
    for f in dataclasses.fields(Params):
        if f.name.startswith("k_"):
            tp = Annotated[float, Field(ge=0, allow_inf_nan=False)]
        elif f.name == "max_joint_step":
            tp = Annotated[float, Field(gt=0, allow_inf_nan=True)]
        else:
            tp = PosFloat
        fields[f.name] = (Optional[tp], None)
    return create_model("ParamsOverrides", __base__=_Model, **fields)


OptionsOverrides = _options_model()
ParamsOverrides = _params_model()
PresetName = Literal[tuple(presets.PRESETS)]  # type: ignore[valid-type]


class Variant(_Model):
    """One planner variant, layered on top of the top-level preset/options/params."""

    name: Annotated[str, Field(min_length=1)]
    preset: Optional[PresetName] = None
    options: OptionsOverrides = OptionsOverrides()
    params: ParamsOverrides = ParamsOverrides()


class Engine(_Model):
    """``planner.BatchEngine`` settings.

    ``chunk_steps``/``bucket_factor`` change speed only. ``cpu_fma: false`` (default)
    compiles CPU code without fused multiply-add (XLA ``--xla_cpu_max_isa=AVX``): XLA
    contracts ``a*b+c`` into FMA in vectorised loops but not in their scalar remainders,
    so with FMA a round's last bits (and, through the planner's sensitivity, sometimes
    its outcome) depend on which batch it ran in -- chunk_size and lane compaction.
    Without FMA every round is bitwise the same however it is batched.
    """

    chunk_steps: PosInt = 32
    bucket_factor: Annotated[int, Field(ge=2)] = 4
    cpu_fma: bool = False


#: At most this many recorded rounds per config (memory bound, see ``Trajectories``).
MAX_TRAJECTORY_ROUNDS = 256


class Trajectories(_Model):
    """Rounds (and variants; empty = all) recorded step by step; no rounds = off.

    Memory: ``(max_steps + 1) x (2 n_segments + 7)`` numbers per recorded (variant, round)
    -- 60 kB in float64 for the paper's robot and 500 steps -- so at most
    ``MAX_TRAJECTORY_ROUNDS`` = 256 rounds (15 MB per variant) may be recorded.
    """

    rounds: Annotated[list[Annotated[int, Field(ge=0)]], Field(max_length=MAX_TRAJECTORY_ROUNDS)] = []
    variants: list[str] = []


class PaperRef(_Model):
    """The paper's numbers for one variant (Table 3), shown beside ours."""

    success_rate: Optional[Annotated[float, Field(ge=0, le=1)]] = None
    axis_error: Optional[Finite] = None
    steps: Optional[Finite] = None


class Config(_Model):
    """A validated experiment config (see the module docstring)."""

    name: Annotated[str, Field(pattern=r"^[A-Za-z0-9][A-Za-z0-9._-]*$")] = "experiment"
    seed: Annotated[int, Field(ge=0, lt=2**31)] = 0
    rounds: Optional[PosInt] = None
    precision: Literal["float32", "float64"] = "float64"
    chunk_size: PosInt = 250
    scenario: Scenario = Scenario()
    c0: Optional[list[Finite]] = None
    robot: RobotOverrides = RobotOverrides()
    preset: PresetName = "paper_best"
    options: OptionsOverrides = OptionsOverrides()
    params: ParamsOverrides = ParamsOverrides()
    variants: Annotated[list[Variant], Field(min_length=1)] = [Variant(name="default")]
    engine: Engine = Engine()
    trajectories: Trajectories = Trajectories()
    paper: dict[str, PaperRef] = {}

    # ---- derived values (valid once check_config passed)
    def n_rounds(self) -> int:
        """Rounds per variant (table2/planar: the number of fixed targets)."""
        fixed = scenario_count(self.scenario)
        return fixed if fixed is not None else int(self.rounds)

    def start_configuration(self) -> tuple[float, ...]:
        """``c0``, or the paper's C0 for the scenario (planar or spatial)."""
        if self.c0 is not None:
            return tuple(self.c0)
        from jaxcr import scenarios

        return scenarios.C0_PLANAR if self.scenario.kind == "planar" else scenarios.C0_SPATIAL

    def variant_names(self) -> list[str]:
        return [v.name for v in self.variants]


def scenario_count(scenario: Scenario) -> int | None:
    """Fixed number of targets of ``scenario`` (None for the random box)."""
    if scenario.kind == "table2":
        from jaxcr import scenarios

        return len(scenarios.TABLE2_POINTS)
    if scenario.kind == "planar":
        return len(scenario.delivery_bends)
    return None


# ------------------------------------------------------------------------------ pydantic errors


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


def _step(tp: Any, key: Any) -> Any:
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


def _model_at(loc: tuple) -> type[BaseModel] | None:
    """The pydantic model class at location ``loc`` inside ``Config``."""
    tp: Any = Config
    for key in loc:
        tp = _step(tp, key)
        if tp is None:
            return None
    tp = _strip(tp)
    return tp if isinstance(tp, type) and issubclass(tp, BaseModel) else None


def _unknown_key(loc: tuple) -> str:
    """Message for a key that the model at ``loc[:-1]`` does not have."""
    key = str(loc[-1])
    if key == "n_grasp" and len(loc) >= 2 and loc[-2] == "options":
        return "not settable: n_grasp is computed with grasping.n_grasp(robot, scenario.r_tar)"
    model = _model_at(loc[:-1])
    known = list(model.model_fields) if model else []
    close = difflib.get_close_matches(key, known, n=1)
    if close:
        return f"unknown key; did you mean {close[0]!r}?"
    return f"unknown key; expected one of {', '.join(known)}" if known else "unknown key"


def _line(path: str, message: str) -> str:
    return f"{path}: {message}" if path else message


def _pydantic_message(err: dict) -> str:
    """One line for the first pydantic error."""
    loc, kind, value = tuple(err["loc"]), err["type"], err.get("input")
    path = _dotted(loc)
    if kind == "extra_forbidden":
        return _line(path, _unknown_key(loc))
    if kind == "missing":
        return _line(path, "missing required key")
    ctx = err.get("ctx") or {}
    if kind in ("too_short", "too_long"):
        if kind == "too_short":
            expected = f"a list of at least {ctx.get('min_length')}"
        else:
            expected = f"a list of at most {ctx.get('max_length')}"
        return _line(path, f"expected {expected} items, got {_show(value)}")
    bounds = {"greater_than": ">", "greater_than_equal": ">=",
              "less_than": "<", "less_than_equal": "<="}
    if kind in bounds:
        limit = next(iter(ctx.values()))
        message = f"expected a value {bounds[kind]} {limit}, got {_show(value)}"
        return _line(path, message)
    msg = err["msg"]
    msg = re.sub(r"^Input should be ", "expected ", msg)
    msg = re.sub(r"^Value error, ", "", msg)
    msg = msg[0].lower() + msg[1:] if msg else msg
    return _line(path, f"{msg}, got {_show(value)}")


# ------------------------------------------------------------------------------ --set


def _set_path(data: dict, path: list[str], value: Any, text: str) -> None:
    """Put ``value`` at ``path`` in nested dicts/lists ``data`` (creating dicts)."""
    node: Any = data
    for i, key in enumerate(path):
        last = i == len(path) - 1
        here = ".".join(path[:i]) or "the config"
        if isinstance(node, list):
            if not re.fullmatch(r"\d+", key):
                raise ConfigError(
                    "--set", f"{text!r}: expected a list index after {here}, got {key!r}"
                )
            idx = int(key)
            if idx >= len(node):
                raise ConfigError(
                    "--set", f"{text!r}: index {idx} out of range ({here} has {len(node)} items)"
                )
            if last:
                node[idx] = value
            else:
                node = node[idx]
        elif isinstance(node, dict):
            if last:
                node[key] = value
            else:
                if node.get(key) is None:
                    node[key] = {}
                node = node[key]
        else:
            raise ConfigError(
                "--set", f"{text!r}: {here} is not a mapping or list (it is {_show(node)})"
            )


def apply_overrides(data: dict, overrides: list[str]) -> dict:
    """Apply ``--set a.b.c=value`` strings (YAML scalar/flow values) to raw config data."""
    for text in overrides:
        if "=" not in text:
            raise ConfigError("--set", f"expected key.path=value, got {text!r}")
        key, raw = text.split("=", 1)
        path = key.strip().split(".")
        if not key.strip() or any(not p.strip() for p in path):
            raise ConfigError("--set", f"expected a non-empty dotted key path, got {text!r}")
        value = parse_yaml(raw, f"--set {key}") if raw.strip() else None
        _set_path(data, [p.strip() for p in path], value, text)
    return data


# ------------------------------------------------------------------------------ loading


def read_raw(path: str | Path) -> dict:
    """The config file as a dict (``ConfigError`` if missing, unreadable or no mapping)."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        reason = getattr(exc, "strerror", None) or str(exc)
        raise ConfigError("config", f"cannot read {str(p)!r}: {reason}") from None
    data = parse_yaml(text, str(p))
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(str(p), f"expected a mapping at the top level, got {_show(data)}")
    return data


def parse_config(path: str | Path, overrides: list[str] = ()) -> Config:
    """Read, override and type-check a config (no semantic checks, creates no arrays)."""
    data = read_raw(path)
    data.setdefault("name", Path(path).stem)
    data = apply_overrides(data, list(overrides))
    return validate_data(data)


def validate_data(data: dict) -> Config:
    """Raw dict -> ``Config`` (types, ranges, unknown keys); ``ConfigError`` on the first error."""
    try:
        return Config.model_validate(data)
    except ValidationError as exc:
        raise ConfigError("", _pydantic_message(exc.errors()[0])) from None


def load_config(path: str | Path, overrides: list[str] = ()) -> Config:
    """Read, override, validate and check a config file; raises ``ConfigError``."""
    config = parse_config(path, overrides)
    check_config(config)
    return config


# ------------------------------------------------------------------------------ semantic checks


def _check_range(path: str, pair: list[float]) -> None:
    if pair[0] > pair[1]:
        raise ConfigError(path, f"expected min <= max, got {_show(pair)}")


def _suggest(name: str, known: list[str]) -> str:
    close = difflib.get_close_matches(name, known, n=1)
    return f"; did you mean {close[0]!r}?" if close else f"; expected one of {known}"


def _check_names(config: Config) -> None:
    names = config.variant_names()
    for i, name in enumerate(names):
        if name in names[:i]:
            first = names.index(name)
            raise ConfigError(
                f"variants.{i}.name",
                f"duplicate variant name {name!r} (also variants.{first}.name)",
            )
    for i, name in enumerate(config.trajectories.variants):
        if name not in names:
            raise ConfigError(
                f"trajectories.variants.{i}", f"unknown variant {name!r}{_suggest(name, names)}"
            )
    for name in config.paper:
        if name not in names:
            raise ConfigError(f"paper.{name}", f"unknown variant {name!r}{_suggest(name, names)}")


def _check_rounds(config: Config) -> None:
    fixed = scenario_count(config.scenario)
    if fixed is None and config.rounds is None:
        raise ConfigError(
            "rounds", "expected a positive integer (required for scenario.kind box), got None"
        )
    if fixed is not None and config.rounds is not None and config.rounds != fixed:
        raise ConfigError(
            "rounds",
            f"expected {fixed} (scenario.kind {config.scenario.kind} has {fixed} fixed targets) "
            f"or no value, got {config.rounds}",
        )
    n = config.n_rounds()
    for i, r in enumerate(config.trajectories.rounds):
        if r >= n:
            raise ConfigError(f"trajectories.rounds.{i}", f"expected a round in [0, {n}), got {r}")
        if r in config.trajectories.rounds[:i]:
            raise ConfigError(f"trajectories.rounds.{i}", f"duplicate round {r}")


def _check_geometry(config: Config) -> None:
    from jaxcr import grasping

    robot = make_robot(config)
    sc = config.scenario
    for axis in ("x", "y", "z"):
        _check_range(f"scenario.box.{axis}", getattr(sc.box, axis))
    _check_range("scenario.axis_angle", sc.axis_angle)
    lo, hi = grasping.r_tar_range(robot)
    if not lo <= sc.r_tar <= hi:
        raise ConfigError(
            "scenario.r_tar",
            f"expected a radius in grasping.r_tar_range(robot) = [{lo:.5f}, {hi:.5f}] m, "
            f"got {sc.r_tar}",
        )
    try:
        grasping.n_grasp(robot, sc.r_tar)
    except ValueError as exc:
        raise ConfigError(
            "scenario.r_tar",
            f"expected a radius that leaves a delivery segment ({exc}), got {sc.r_tar}",
        ) from None
    c0 = config.start_configuration()
    if len(c0) != robot.n_q:
        raise ConfigError(
            "c0", f"expected {robot.n_q} joint angles (2 per segment), got {_show(list(c0))}"
        )
    for i, q in enumerate(c0):
        if abs(q) > robot.q_max:
            raise ConfigError(
                f"c0.{i}", f"expected |angle| <= q_max = {robot.q_max:.6g} rad, got {q}"
            )


def check_config(config: Config) -> None:
    """Checks across fields (ranges, names, joint limits, r_tar); ``ConfigError``."""
    _check_names(config)
    _check_rounds(config)
    _check_geometry(config)
    resolve(config)


# ------------------------------------------------------------------------------ resolution


@dataclasses.dataclass(frozen=True)
class ResolvedVariant:
    """One variant ready to plan: the jaxcr dataclasses used under ``jit``."""

    name: str
    robot: Any  # jaxcr.robot.Robot
    options: Options
    params: Params

    def to_dict(self) -> dict:
        """Plain JSON-able description (for metadata and the config hash)."""
        return {
            "name": self.name,
            "robot": _plain(dataclasses.asdict(self.robot)),
            "options": _plain(dataclasses.asdict(self.options)),
            "params": _plain(dataclasses.asdict(self.params)),
        }


def _plain(d: Any) -> Any:
    if isinstance(d, dict):
        return {k: _plain(v) for k, v in d.items()}
    if isinstance(d, (list, tuple)):
        return [_plain(v) for v in d]
    return float(d) if isinstance(d, float) else d


def make_robot(config: Config):
    """``Robot`` with the config's overrides."""
    from jaxcr.robot import Robot

    return Robot(**config.robot.model_dump(exclude_none=True))


def _layer(base: dict, model: BaseModel) -> dict:
    return {**base, **model.model_dump(exclude_none=True)}


def resolve(config: Config) -> list[ResolvedVariant]:
    """Every variant's Robot / Options (n_grasp from eq. 23) / Params, in config order."""
    from jaxcr import grasping

    robot = make_robot(config)
    n_grasp = grasping.n_grasp(robot, config.scenario.r_tar)
    out = []
    for v in config.variants:
        base = presets.preset(config.preset)
        opts = _layer(base["options"], config.options)
        pars = _layer(base["params"], config.params)
        if v.preset is not None:
            vp = presets.preset(v.preset)
            opts, pars = {**opts, **vp["options"]}, {**pars, **vp["params"]}
        opts, pars = _layer(opts, v.options), _layer(pars, v.params)
        opts["n_grasp"] = n_grasp
        out.append(ResolvedVariant(v.name, robot, Options(**opts), Params(**pars)))
    return out


def config_hash(config: Config) -> str:
    """sha256 of the config and its resolved variants: equal hashes = the same run."""
    blob = {
        "config": config.model_dump(mode="python"),
        "variants": [v.to_dict() for v in resolve(config)],
    }
    text = json.dumps(blob, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()


# ------------------------------------------------------------------------------ the sweep config


def sweep_yaml(rounds: int = 1000, base: str = "paper_best") -> str:
    """Text of ``configs/sweep.yaml``: every open choice of ``params.CHOICES`` changed alone
    from preset ``base`` (one variant per other value), the step length ``dt`` halved and
    doubled and a per-step cap, plus the ``literal``, ``physical`` and ``base`` presets;
    each with (k_atto = 2) and without (k_atto = 0) the posture field.

    Regenerate the file when CHOICES or the presets change::

        python -c "from jaxcr.config import sweep_yaml; print(sweep_yaml(), end='')" \\
            > configs/sweep.yaml
    """
    from jaxcr import scenarios

    best = presets.PRESETS[base]["options"]
    lines = [
        "# The variant sweep of docs/MODEL.md: every open choice of params.CHOICES changed alone",
        f"# from {base} (one variant per other value), dt halved and doubled, a 0.02 rad step cap,",
        f"# plus the literal, physical and {base} presets; each with the posture field",
        "# (k_atto = 2) and without it (k_atto = 0).",
        "# Generated by jaxcr.config.sweep_yaml(): regenerate when CHOICES or the presets change.",
        "name: sweep", "seed: 0", f"rounds: {rounds}", "precision: float64",
        f"chunk_size: {rounds}",
        "scenario: {kind: box, r_tar: 0.12, target_length: 0.5}",
        f"c0: {list(scenarios.C0_SPATIAL)}", f"preset: {base}", "variants:",
    ]

    def both(name: str, extra: str, params: str = "") -> None:
        for posture, k in (("with_posture", 2.0), ("without_posture", 0.0)):
            lines.append(
                f"  - {{name: {name}/{posture}{extra}, params: {{k_atto: {k}{params}}}}}"
            )

    both(base, "")
    both("literal", ", preset: literal")
    both("physical", ", preset: physical")
    for field, values in CHOICES.items():
        for value in values:
            if value != best.get(field):
                both(f"{field}={value}", f", options: {{{field}: {value}}}")
    for dt in ("2.5e-4", "1.0e-3"):
        both(f"dt={dt}", "", f", dt: {dt}")
    both("max_joint_step=0.02", "", ", max_joint_step: 0.02")
    return "\n".join(lines) + "\n"
