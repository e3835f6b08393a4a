"""Experiment configuration: YAML file -> validated ``Config`` -> one frozen ``Resolved``.

A config file describes one experiment (docs in ``configs/*.yaml``)::

    name: table3            # default: the file's stem; output dir default results/<name>/
    seed: 0
    rounds: 1000            # rounds per variant; table2/planar: leave out (= their 3 targets)
    precision: auto         # float32 | float64 | auto (float64 on CPU, float32 on GPUs)
    chunk_size: 250         # rounds per Parquet part
    scenario: {kind: box, r_tar: 0.12, target_length: 0.5,
               box: {x: [0.2, 0.4], y: [-0.2, 0.2], z: [0.3, 0.4]},
               axis_angle: [0.5236, 1.0472], delivery_bends: [-0.2, 0.0, 0.2],
               grid: {x: 5, y: 5, z: 3, axis_angle: 1},   # grid: points per axis
               invalid_starts: keep}   # keep | resample (box: redraw targets on the arm)
    c0: [...]               # start configuration (default: the paper's C0 for the scenario)
    c0_perturbation: 0.0    # rad: each round starts at c0 + U(-w, w) per joint (robustness)
    robot: {}               # overrides of Robot's numeric fields
    preset: paper_best      # a name in jaxcr.presets.PRESETS
    options: {}             # overrides of Options (n_grasp is computed, not set)
    params: {}              # overrides of Params
    variants: [{name, preset?, options?, params?, c0?}, ...]
    engine: {slots: null, chunk_steps: 8, cpu_devices: null, compilation_cache: true,
             compilation_cache_dir: null, cpu_fma: false}
    trajectories: {rounds: [], variants: []}   # rounds to record per step; [] variants = all
    limits: {memory_gib: 4.0}   # refuse runs estimated to need more (jaxcr.preflight)
    distributed: {shards: null, cpus_per_shard: 1, gpus_per_shard: 0, retries: 2}  # --backend ray
    paper: {variant_name: {success_rate, axis_error, steps}}   # the paper's Table 3

``paper`` holds the paper's Table 3 numbers; they are shown beside ours only when the run
plans the paper's Table 3 scenario (``paper_applies``): otherwise the comparison would be
between different experiments.

Every variant is resolved in this order: its own ``preset`` if it names one, else the
top-level ``preset`` (a variant's preset replaces the top-level one: it is a whole reading)
-> top-level ``options``/``params`` -> the variant's ``options``/``params``;
its start configuration is its own ``c0``, else the top-level ``c0``, else the scenario
kind's C0.

Two stages: ``parse`` reads the file and type-checks it (pydantic, no jax arrays);
``resolve`` checks across fields (ranges, names, joint limits, ``r_tar``) and builds the
one frozen ``Resolved`` -- config, robot, every variant's ``Robot``/``Options``/``Params``,
round count, start configuration and digest -- that the runner, the metadata and
``--resume`` all use. ``load`` does both. (The command-line tools call
``runtime.configure`` between the two, before the first array exists.)

Every error is a ``errors.ConfigError`` whose text is one line ``path: what was
expected, got value``; nothing here touches the file system except reading the config.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import re
from pathlib import Path
from typing import Annotated, Any, Literal, Optional

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, create_model

from jaxcr import grasping, presets, runtime, scenarios
from jaxcr.errors import ConfigError, pydantic_message, show, suggest
from jaxcr.params import CHOICES, Options, Params
from jaxcr.robot import Robot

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


#: The largest config text read (characters): configs are a few kB.
MAX_YAML_CHARS = 1_000_000
#: The most nodes a YAML document may expand to, counting every alias use in full:
#: bounds "billion laughs" documents, whose aliases expand exponentially.
MAX_YAML_NODES = 100_000


def _expanded_nodes(node: yaml.Node, limit: int) -> int:
    """Nodes of ``node`` with every alias counted in full (stops past ``limit``)."""
    memo: dict[int, int] = {}

    def count(n: yaml.Node) -> int:
        key = id(n)
        if key in memo:
            return memo[key]
        memo[key] = 1  # a recursive alias counts once (construction rejects nothing here)
        if isinstance(n, yaml.SequenceNode):
            total = 1 + sum(count(c) for c in n.value)
        elif isinstance(n, yaml.MappingNode):
            total = 1 + sum(count(k) + count(v) for k, v in n.value)
        else:
            total = 1
        memo[key] = min(total, limit + 1)
        return memo[key]

    return count(node)


def parse_yaml(text: str, where: str) -> Any:
    """YAML text -> Python data (``ConfigError`` naming ``where`` and the position).

    Refuses texts over ``MAX_YAML_CHARS`` characters and documents that expand to more
    than ``MAX_YAML_NODES`` nodes (aliases counted in full) before building them.
    """
    if len(text) > MAX_YAML_CHARS:
        raise ConfigError(where, f"expected at most {MAX_YAML_CHARS} characters of YAML, "
                                 f"got {len(text)}")
    loader = _Loader(text)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        if _expanded_nodes(node, MAX_YAML_NODES) > MAX_YAML_NODES:
            raise ConfigError(where, f"expected YAML of at most {MAX_YAML_NODES} nodes with "
                                     "aliases expanded, got more (an alias bomb?)")
        return loader.construct_document(node)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        pos = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(exc, "problem", None) or str(exc)
        raise ConfigError(where, f"invalid YAML{pos}: {' '.join(str(problem).split())}") from None
    except RecursionError:
        raise ConfigError(where, "expected YAML nested less deeply") from None
    finally:
        loader.dispose()


# ------------------------------------------------------------------------------ models


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, strict=True)


Finite = Annotated[float, Field(allow_inf_nan=False)]
Range = Annotated[list[Finite], Field(min_length=2, max_length=2)]
PosFloat = Annotated[float, Field(gt=0, allow_inf_nan=False)]
PosInt = Annotated[int, Field(gt=0)]


class Box(_Model):
    """Table 3 sampling box for the target centre (m), each ``[min, max]``."""

    x: Range = list(scenarios.BOX["x"])
    y: Range = list(scenarios.BOX["y"])
    z: Range = list(scenarios.BOX["z"])


#: The most targets a ``grid`` scenario may have (use ``box`` for large Monte Carlos).
MAX_GRID_POINTS = 100_000


class Grid(_Model):
    """Points per axis of the ``grid`` scenario (``scenarios.grid_targets``): centres on
    an ``x x y x z`` grid over ``box`` (ends included; 1 = the middle), each with
    ``axis_angle`` angles over ``scenario.axis_angle``."""

    x: PosInt = scenarios.GRID["x"]
    y: PosInt = scenarios.GRID["y"]
    z: PosInt = scenarios.GRID["z"]
    axis_angle: PosInt = scenarios.GRID["axis_angle"]


class Scenario(_Model):
    """Which targets the rounds plan for (kinds and defaults: ``jaxcr.scenarios``).

    ``invalid_starts``: what a ``box`` draw whose solid target overlaps the arm at the
    round's start (``contact.clearance < 0`` at any variant's start configuration) becomes:
    ``keep`` (default; the paper's Monte Carlo, every draw planned as drawn) or
    ``resample`` (drawn again, reproducibly from the round's key, until it clears every
    variant's start; ``scenarios.TargetSet.rejected`` counts the rejected draws). ``resample`` is for
    ``kind: box`` only (the fixed kinds' targets cannot be redrawn), and the paper's values
    are then not shown beside ours (``paper_applies``).
    """

    kind: scenarios.Kind = "box"
    r_tar: PosFloat = 0.12
    target_length: PosFloat = scenarios.TARGET_LENGTH
    box: Box = Box()
    axis_angle: Range = list(scenarios.AXIS_ANGLE)
    delivery_bends: Annotated[list[Finite], Field(min_length=1)] = list(scenarios.DELIVERY_BENDS)
    grid: Grid = Grid()
    invalid_starts: scenarios.InvalidStarts = "keep"


class RobotOverrides(_Model):
    """Overrides of ``jaxcr.robot.Robot``'s numeric fields (m, rad)."""

    q_max: Optional[PosFloat] = None
    r_cr: Optional[PosFloat] = None
    cable_hole_radius: Optional[PosFloat] = None
    disk_spacing: Optional[PosFloat] = None


def _options_model() -> type[BaseModel]:
    """Overrides of ``Options``: one optional field per choice in ``CHOICES`` (values
    from the ``Literal`` types) plus the positive integers; ``n_grasp`` is computed."""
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
    c0: Optional[list[Finite]] = None


class Engine(_Model):
    """Scheduling (``jaxcr.engine.Settings``), devices, the compilation cache, CPU code.

    ``slots`` (lanes computed at once per device; ``null``: ``engine.default_slots``),
    ``chunk_steps`` (steps between refills) and ``cpu_devices`` change speed only. ``cpu_fma: false`` (default) compiles CPU code
    without fused multiply-add (``runtime.disable_cpu_fma``), so every round is bitwise the
    same however it is batched. ``cpu_devices``: JAX devices on a CPU host (``null``: one
    per core, ``runtime.default_cpu_devices``). ``compilation_cache``: keep compiled
    programs between runs in ``compilation_cache_dir`` (``null``: the user cache folder,
    ``runtime.default_cache_dir``); ``JAXCR_COMPILATION_CACHE`` overrides both (``0`` off,
    or a folder). ``bucket_factor`` is ignored (the bucketed engine it tuned is gone; the
    key stays so older result folders still load).
    """

    slots: Optional[PosInt] = None
    chunk_steps: PosInt = 8
    cpu_devices: Optional[PosInt] = None
    compilation_cache: bool = True
    compilation_cache_dir: Optional[str] = None
    bucket_factor: Optional[Annotated[int, Field(ge=2)]] = None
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


class Limits(_Model):
    """What a run may cost before it is refused (``jaxcr.preflight``).

    ``memory_gib``: the largest estimated memory (GiB) a run may need; the estimate is
    the rows held when the parts are joined plus one part's lanes (``preflight.estimate``).
    Raise it to run larger experiments on a larger machine.
    """

    memory_gib: PosFloat = 4.0


class Distributed(_Model):
    """How ``--backend ray`` spreads a run's shards (``jaxcr.distributed``); where a run
    is computed does not change its rows, so this is not part of the digest.

    ``shards``: how many shards (default: the Ray cluster's CPUs / ``cpus_per_shard``, at
    most the number of parts); ``cpus_per_shard``, ``gpus_per_shard``: the Ray resources
    each shard's task asks for (one JAX process per task); ``retries``: how often a failed
    shard task is started again (it resumes from its finished parts). ``python -m
    jaxcr.tune --backend ray`` starts ``shards`` actors (default as above, at most the
    population + 1), each with these resources, that plan the population every iteration.
    """

    shards: Optional[Annotated[int, Field(gt=0, le=9999)]] = None
    cpus_per_shard: PosFloat = 1.0
    gpus_per_shard: Annotated[float, Field(ge=0, allow_inf_nan=False)] = 0.0
    retries: Annotated[int, Field(ge=0)] = 2


class PaperRef(_Model):
    """The paper's numbers for one variant (Table 3), shown beside ours."""

    success_rate: Optional[Annotated[float, Field(ge=0, le=1)]] = None
    axis_error: Optional[Finite] = None
    steps: Optional[Finite] = None


class Config(_Model):
    """A type-checked experiment config (see the module docstring); ``resolve`` it."""

    name: Annotated[str, Field(pattern=r"^[A-Za-z0-9][A-Za-z0-9._-]*$")] = "experiment"
    seed: Annotated[int, Field(ge=0, lt=2**31)] = 0
    rounds: Optional[PosInt] = None
    precision: Literal["auto", "float32", "float64"] = "auto"
    chunk_size: PosInt = 250
    scenario: Scenario = Scenario()
    c0: Optional[list[Finite]] = None
    c0_perturbation: Annotated[float, Field(ge=0, allow_inf_nan=False)] = 0.0
    robot: RobotOverrides = RobotOverrides()
    preset: PresetName = "paper_best"
    options: OptionsOverrides = OptionsOverrides()
    params: ParamsOverrides = ParamsOverrides()
    variants: Annotated[list[Variant], Field(min_length=1)] = [Variant(name="default")]
    engine: Engine = Engine()
    trajectories: Trajectories = Trajectories()
    limits: Limits = Limits()
    distributed: Distributed = Distributed()
    paper: dict[str, PaperRef] = {}


_SPECIAL_KEYS = {("options", "n_grasp"):
                 "not settable: n_grasp is computed with grasping.n_grasp(robot, scenario.r_tar)"}


def validate_data(data: dict, model: type[Config] = Config) -> Config:
    """Raw dict -> ``model`` (``Config`` or a subclass: types, ranges, unknown keys);
    ``ConfigError`` on the first error."""
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        raise ConfigError("", pydantic_message(model, exc.errors()[0], _SPECIAL_KEYS)) from None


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
                "--set", f"{text!r}: {here} is not a mapping or list (it is {show(node)})"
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


# ------------------------------------------------------------------------------ parsing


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
        raise ConfigError(str(p), f"expected a mapping at the top level, got {show(data)}")
    return data


def parse(path: str | Path, overrides: list[str] = (), model: type[Config] = Config) -> Config:
    """Read, override and type-check a config as ``model`` (no cross-field checks,
    creates no arrays)."""
    data = read_raw(path)
    data.setdefault("name", Path(path).stem)
    data = apply_overrides(data, list(overrides))
    return validate_data(data, model)


# ------------------------------------------------------------------------------ resolution


@dataclasses.dataclass(frozen=True)
class ResolvedVariant:
    """One variant ready to plan: the jaxcr dataclasses used under ``jit``.

    Attributes:
      name: the variant's name.
      robot: its ``Robot``. options: its ``Options`` (``n_grasp`` from eq. 23).
      params: its ``Params`` (Python floats).
      c0: its start configuration ``(2S,)`` (rad).
    """

    name: str
    robot: Robot
    options: Options
    params: Params
    c0: tuple[float, ...]

    def to_dict(self) -> dict:
        """Plain JSON-able description (for metadata and the digest)."""
        return {
            "name": self.name,
            "robot": _plain(dataclasses.asdict(self.robot)),
            "options": _plain(dataclasses.asdict(self.options)),
            "params": _plain(dataclasses.asdict(self.params)),
            "c0": [float(q) for q in self.c0],
        }


def _plain(d: Any) -> Any:
    if isinstance(d, dict):
        return {k: _plain(v) for k, v in d.items()}
    if isinstance(d, (list, tuple)):
        return [_plain(v) for v in d]
    return float(d) if isinstance(d, float) else d


@dataclasses.dataclass(frozen=True)
class Resolved:
    """A config checked across its fields and resolved, once: what a run uses.

    Attributes:
      config: the type-checked ``Config`` as written (with ``--set`` applied).
      robot: the ``Robot`` with the config's overrides.
      variants: every variant resolved, in config order.
      n_rounds: rounds per variant (table2/planar/grid: the number of fixed targets).
      c0: the top-level start configuration (``config.c0`` or the scenario kind's C0),
        rad; a variant may have its own (``ResolvedVariant.c0``).
      precision: ``config.precision`` with ``auto`` decided for this machine
        (``runtime.effective_precision``: float64 on CPU, float32 on accelerators).
      digest: sha256 of the config (less ``limits``, ``distributed``), the precision and
        the resolved variants: equal
        digests = the same run.
    """

    config: Config
    robot: Robot
    variants: tuple[ResolvedVariant, ...]
    n_rounds: int
    c0: tuple[float, ...]
    precision: str
    digest: str

    @property
    def variant_names(self) -> list[str]:
        return [v.name for v in self.variants]

    @property
    def dtype(self) -> type:
        """The numpy float type of ``precision``."""
        return np.float64 if self.precision == "float64" else np.float32

    @property
    def paper(self) -> dict[str, PaperRef]:
        """The paper values shown beside ours: ``config.paper`` when the run plans the
        paper's Table 3 scenario, else none (``paper_applies``)."""
        return self.config.paper if paper_applies(self.config, self.robot)[0] else {}

    def variant(self, name: str) -> ResolvedVariant:
        """The variant called ``name`` (``KeyError`` naming the known ones)."""
        for v in self.variants:
            if v.name == name:
                return v
        raise KeyError(f"variant {name!r}; expected one of {self.variant_names}")


def _check_range(path: str, pair: list[float]) -> None:
    if pair[0] > pair[1]:
        raise ConfigError(path, f"expected min <= max, got {show(pair)}")


def _check_names(config: Config) -> None:
    names = [v.name for v in config.variants]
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
                f"trajectories.variants.{i}", f"unknown variant {name!r}{suggest(name, names)}"
            )
    for name in config.paper:
        if name not in names:
            raise ConfigError(f"paper.{name}", f"unknown variant {name!r}{suggest(name, names)}")


def paper_applies(config: Config, robot: Robot) -> tuple[bool, str]:
    """Whether ``config.paper`` (the paper's Table 3) compares with this run, and why not.

    It does when the run plans Table 3's scenario (``scenarios.paper_mismatch``) with the
    paper's robot and every variant starts from the spatial C0, unperturbed. Returns ``(applies,
    reason)``; ``reason`` names the first field that differs (``""`` when it applies).
    """
    why = scenarios.paper_mismatch(config.scenario)
    if not why and config.c0_perturbation > 0:
        why = "c0_perturbation: the paper's rounds all start at C0"
    if not why and robot != Robot():
        why = "robot: differs from the paper's robot"
    if not why:
        for i, v in enumerate(config.variants):
            c0 = v.c0 if v.c0 is not None else config.c0
            if c0 is not None and tuple(c0) != scenarios.C0_SPATIAL:
                where = f"variants.{i}.c0" if v.c0 is not None else "c0"
                why = f"{where}: differs from the paper's spatial C0"
                break
    return not why, why


def _round_count(config: Config) -> int:
    """Rounds per variant; ``ConfigError`` where ``rounds`` and the scenario disagree."""
    sc = config.scenario
    if sc.kind == "grid":
        points = math.prod(sc.grid.model_dump().values())
        if points > MAX_GRID_POINTS:
            raise ConfigError("scenario.grid", f"expected at most {MAX_GRID_POINTS} grid points "
                              f"(x * y * z * axis_angle), got {points}")
    fixed = scenarios.fixed_count(sc)
    if fixed is None and config.rounds is None:
        raise ConfigError(
            "rounds", f"expected a positive integer (required for scenario.kind {sc.kind}), "
            "got None"
        )
    if fixed is not None and config.rounds is not None and config.rounds != fixed:
        raise ConfigError(
            "rounds",
            f"expected {fixed} (scenario.kind {sc.kind} has {fixed} fixed targets) "
            f"or no value, got {config.rounds}",
        )
    n = fixed if fixed is not None else int(config.rounds)
    for i, r in enumerate(config.trajectories.rounds):
        if r >= n:
            raise ConfigError(f"trajectories.rounds.{i}", f"expected a round in [0, {n}), got {r}")
        if r in config.trajectories.rounds[:i]:
            raise ConfigError(f"trajectories.rounds.{i}", f"duplicate round {r}")
    return n


def _check_c0(robot: Robot, c0: tuple[float, ...], path: str) -> None:
    """``c0``: one angle per joint, each within the joint limit (``path`` names it)."""
    if len(c0) != robot.n_q:
        raise ConfigError(
            path, f"expected {robot.n_q} joint angles (2 per segment), got {show(list(c0))}"
        )
    for i, q in enumerate(c0):
        if abs(q) > robot.q_max:
            raise ConfigError(
                f"{path}.{i}", f"expected |angle| <= q_max = {robot.q_max:.6g} rad, got {q}"
            )


def _check_geometry(config: Config, robot: Robot, c0: tuple[float, ...]) -> int:
    """Ranges, ``r_tar`` (eq. 23 and the feasible range) and every ``c0``; returns
    n_grasp."""
    sc = config.scenario
    if sc.invalid_starts == "resample" and sc.kind != "box":
        raise ConfigError("scenario.invalid_starts", f"expected keep for scenario.kind "
                          f"{sc.kind} (fixed targets cannot be redrawn; resample is for box), "
                          "got 'resample'")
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
        n_grasp = grasping.n_grasp(robot, sc.r_tar)
    except ValueError as exc:
        raise ConfigError(
            "scenario.r_tar",
            f"expected a radius that leaves a delivery segment ({exc}), got {sc.r_tar}",
        ) from None
    _check_c0(robot, c0, "c0")
    starts = [("c0", c0)]
    for i, v in enumerate(config.variants):
        if v.c0 is not None:
            _check_c0(robot, tuple(v.c0), f"variants.{i}.c0")
            starts.append((f"variants.{i}.c0", tuple(v.c0)))
    w = config.c0_perturbation
    for where, start in starts:
        if w > 0 and max(abs(q) for q in start) + w > robot.q_max:
            raise ConfigError(
                "c0_perturbation",
                f"expected max|{where}| + c0_perturbation <= q_max = {robot.q_max:.6g} rad "
                f"(every perturbed start within the joint limits), got {w}")
    return n_grasp


def _layer(base: dict, model: BaseModel) -> dict:
    return {**base, **model.model_dump(exclude_none=True)}


def _variants(config: Config, robot: Robot, n_grasp: int,
              c0: tuple[float, ...]) -> tuple[ResolvedVariant, ...]:
    """Every variant's Robot / Options / Params / C0, in config order (module docstring
    order); ``c0`` is the top-level start configuration."""
    out = []
    for v in config.variants:
        base = presets.preset(config.preset if v.preset is None else v.preset)
        opts = _layer(base["options"], config.options)
        pars = _layer(base["params"], config.params)
        opts, pars = _layer(opts, v.options), _layer(pars, v.params)
        opts["n_grasp"] = n_grasp
        own = tuple(v.c0) if v.c0 is not None else c0
        out.append(ResolvedVariant(v.name, robot, Options(**opts), Params(**pars), own))
    return tuple(out)


def _digest(config: Config, variants: tuple[ResolvedVariant, ...], precision: str) -> str:
    """sha256 of what decides the rows; ``limits`` (what a run may cost) and
    ``distributed`` (where it runs) do not, so a run started under one limit or on one
    machine can be resumed under another. ``scenario.invalid_starts: keep`` (the default)
    is left out too, so runs from before that key existed keep their digest."""
    exclude: dict = {"limits": True, "distributed": True}
    if config.scenario.invalid_starts == "keep":
        exclude["scenario"] = {"invalid_starts"}
    blob = {"config": config.model_dump(mode="python", exclude=exclude),
            "variants": [v.to_dict() for v in variants], "precision": precision}
    text = json.dumps(blob, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def resolve(config: Config) -> Resolved:
    """Check ``config`` across its fields and resolve it (``ConfigError`` on the first
    problem): the one object a run is made from."""
    _check_names(config)
    n_rounds = _round_count(config)
    robot = Robot(**config.robot.model_dump(exclude_none=True))
    c0 = tuple(config.c0) if config.c0 is not None else scenarios.default_c0(config.scenario.kind)
    n_grasp = _check_geometry(config, robot, c0)
    variants = _variants(config, robot, n_grasp, c0)
    precision = runtime.effective_precision(config.precision)
    return Resolved(config, robot, variants, n_rounds, c0, precision,
                    _digest(config, variants, precision))


def load(path: str | Path, overrides: list[str] = ()) -> Resolved:
    """``resolve(parse(path, overrides))``; raises ``ConfigError``."""
    return resolve(parse(path, overrides))
