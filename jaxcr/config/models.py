"""The models of a config file (pydantic): its keys, types, ranges and defaults.

``parse`` reads a file (``yamlfile``), applies ``--set`` overrides and type-checks it as
a ``Config`` (no cross-field checks, no jax arrays); ``jaxcr.config.resolve`` takes it
from there. Every error is one ``ConfigError`` line.

Length: one module because the models are one schema -- ``Config`` nests every section's
model, and ``--set``, ``parse`` and the error rendering walk that one tree.
"""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path
from typing import Annotated, Any, Literal, Optional

from pydantic import (BaseModel, ConfigDict, Field, ValidationError, create_model,
                      field_validator)

from jaxcr import presets, scenarios
from jaxcr import robot as robot_mod
from jaxcr.config.yamlfile import parse_yaml, read_mapping
from jaxcr.errors import ConfigError, pydantic_message, show
from jaxcr.params import CHOICES, Options, Params



class Strict(BaseModel):
    """The base of every config model: unknown keys refused, frozen, strict types."""

    model_config = ConfigDict(extra="forbid", frozen=True, strict=True)


Finite = Annotated[float, Field(allow_inf_nan=False)]
Range = Annotated[list[Finite], Field(min_length=2, max_length=2)]
PosFloat = Annotated[float, Field(gt=0, allow_inf_nan=False)]
PosInt = Annotated[int, Field(gt=0)]


class Box(Strict):
    """Table 3 sampling box for the target centre (m), each ``[min, max]``."""

    x: Range = list(scenarios.BOX["x"])
    y: Range = list(scenarios.BOX["y"])
    z: Range = list(scenarios.BOX["z"])


#: The most targets a ``grid`` scenario may have (use ``box`` for large Monte Carlos).
MAX_GRID_POINTS = 100_000


class Grid(Strict):
    """Points per axis of the ``grid`` scenario (``scenarios.grid_targets``): centres on
    an ``x x y x z`` grid over ``box`` (ends included; 1 = the middle), each with
    ``axis_angle`` angles over ``scenario.axis_angle``."""

    x: PosInt = scenarios.GRID["x"]
    y: PosInt = scenarios.GRID["y"]
    z: PosInt = scenarios.GRID["z"]
    axis_angle: PosInt = scenarios.GRID["axis_angle"]


class Scenario(Strict):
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


class RobotOverrides(Strict):
    """The robot's geometry (``jaxcr.robot.Robot``; m, rad): a key left out keeps the
    paper's value. Top level only: every variant plans with the same robot. Bounds (the
    constants of ``jaxcr.robot``; docs/MODEL.md, "A robot of your own"):

    ``link_lengths``: ``[h0, h1, ..., hJ]`` of one segment, 2 .. 9 lengths (``J = 1 .. 8``
    Hooke joints per segment), each in [1 mm, 10 m], the joints equally spaced
    (``h1 = ... = h_{J-1} = 2 h0 = 2 hJ``, ``Robot.equally_spaced``: the grasping geometry
    of eq. 23-26 assumes it). ``n_segments``: 3 .. 16, and at least ``n_grasp + 1`` for
    ``scenario.r_tar`` (eq. 23 gives ``n_grasp >= 2``; the planner needs a delivery
    segment). ``key_points_per_segment``: 1 .. 300. ``q_max``: in (0, pi/2] rad.
    ``r_cr``: in [0.1 mm, h0]. ``cable_hole_radius``: in [0.1 mm, r_cr].
    ``disk_spacing``: in [0.1 mm, the joint spacing 2 h0]. The bounds that join two keys
    (and ``n_grasp``) are checked by ``resolve``, naming the key that was set.

    ``link_lengths``, ``n_segments`` and ``key_points_per_segment`` came later: left out,
    they leave a config's digest as it was (``resolve.LATER_ROBOT_KEYS``).
    """

    link_lengths: Optional[list[Finite]] = None
    n_segments: Optional[int] = None
    key_points_per_segment: Optional[int] = None
    q_max: Optional[Finite] = None
    r_cr: Optional[Finite] = None
    cable_hole_radius: Optional[Finite] = None
    disk_spacing: Optional[Finite] = None

    @field_validator("*")
    @classmethod
    def _bounds(cls, value, info):
        problem = None if value is None else robot_mod.bound_problem(info.field_name, value)
        if problem:
            raise ValueError(problem)
        return value


def _options_model() -> type[BaseModel]:
    """Overrides of ``Options``: one optional field per choice in ``CHOICES`` (values
    from the ``Literal`` types) plus the positive integers; ``n_grasp`` and ``hold_steps``
    are computed."""
    fields: dict[str, Any] = {}
    for f in dataclasses.fields(Options):
        if f.name in ("n_grasp", "hold_steps", "base"):
            continue
        if f.name in CHOICES:
            fields[f.name] = (Optional[Literal[CHOICES[f.name]]], None)  # type: ignore[valid-type]
        else:
            fields[f.name] = (Optional[PosInt], None)
    return create_model("OptionsOverrides", __base__=Strict, **fields)


def _params_model() -> type[BaseModel]:
    """Overrides of ``Params``: gains ``k_*`` and ``hold_margin`` >= 0, everything else
    > 0 and finite except ``max_joint_step``, which may be ``.inf`` (no cap)."""
    fields: dict[str, Any] = {}
    for f in dataclasses.fields(Params):
        if f.name.startswith("k_") or f.name == "hold_margin":
            tp = Annotated[float, Field(ge=0, allow_inf_nan=False)]
        elif f.name in ("max_joint_step", "max_cable_speed"):
            tp = Annotated[float, Field(gt=0, allow_inf_nan=True)]
        else:
            tp = PosFloat
        fields[f.name] = (Optional[tp], None)
    return create_model("ParamsOverrides", __base__=Strict, **fields)


NonNeg = Annotated[float, Field(ge=0, allow_inf_nan=False)]

#: The largest tumble rate (deg/s) a config may ask for: half a turn per second, far
#: beyond any capture study (they test up to 10 deg/s); above it the plan's 10 Hz
#: clock could not follow the target anyway.
MAX_TUMBLE_RATE = 180.0
#: The largest drift speed (m/s): the arm reaches about 1 m, so a target faster than
#: this crosses its workspace within a second.
MAX_DRIFT_SPEED = 1.0
#: The most hold periods (``hold / period``) a plan may take (the trajectory records
#: grow with them).
MAX_HOLD_STEPS = 100_000


def _rate(hi: float):
    """A number in ``[0, hi]`` or a ``[min, max]`` range of them (drawn per round)."""
    one = Annotated[float, Field(ge=0, le=hi, allow_inf_nan=False)]
    return one | Annotated[list[one], Field(min_length=2, max_length=2)]


class World(Strict):
    """The space world the plan runs in (ours; docs/MODEL.md "Time" and "Target
    motion"): the planning clock, the hold after encircling, the target's motion.

    ``period``: the planning period ``T`` (s); step ``k`` is at ``k T``. ``hold``: ``H``
    (s), how long after the stop test first holds the plan must keep the target
    encircled (``Options.hold_steps = ceil(H / T)``; 0: stop there, as the paper).
    ``tumble_rate``: the precession rate ``w_p`` (deg/s), a number or a ``[min, max]``
    range drawn uniformly per round. ``nutation``: the angle (deg) between the angular
    momentum and the target's axis (90: flat spin, the state a rocket body settles in;
    0: pure spin about its own axis). The momentum direction's azimuth about the axis is
    drawn per round. ``drift_speed``: the centre's constant speed (m/s; number or
    range), its direction uniform on the sphere per round. ``density``: kg/m^3 of the
    solid cylinder (mass and momentum only). ``lookahead``: how far ahead (s) the
    planner's fields see the target (prediction, ours; 0: where it is now).

    The servicer (ours; docs/MODEL.md "A free-floating servicer"): ``base``: ``fixed``
    (the paper) or ``free`` (zero momentum: every move turns and shifts the base;
    ``Options.base`` follows it). ``mass_ratio``: base mass over the arm's.
    ``base_size``: side of the cubic base (m). ``link_density`` (kg/m^3) and
    ``link_wall`` (m): the links' tube material and wall (the arm's mass model).
    """

    period: Annotated[float, Field(gt=0, le=10, allow_inf_nan=False)] = 0.1
    hold: Annotated[float, Field(ge=0, le=3600, allow_inf_nan=False)] = 0.0
    tumble_rate: _rate(MAX_TUMBLE_RATE) = 0.0  # type: ignore[valid-type]
    nutation: Annotated[float, Field(ge=0, le=90, allow_inf_nan=False)] = 90.0
    drift_speed: _rate(MAX_DRIFT_SPEED) = 0.0  # type: ignore[valid-type]
    density: Annotated[float, Field(gt=0, le=1e5, allow_inf_nan=False)] = 2700.0
    lookahead: Annotated[float, Field(ge=0, le=60, allow_inf_nan=False)] = 0.0
    base: Literal["fixed", "free"] = "fixed"
    mass_ratio: Annotated[float, Field(ge=0.1, le=1e6, allow_inf_nan=False)] = 20.0
    base_size: Annotated[float, Field(gt=0, le=100, allow_inf_nan=False)] = 1.0
    link_density: Annotated[float, Field(gt=0, le=1e5, allow_inf_nan=False)] = 2700.0
    link_wall: Annotated[float, Field(gt=0, le=0.035, allow_inf_nan=False)] = 0.003


def _world_overrides() -> type[BaseModel]:
    """``World`` with every field optional (a variant's own world, layered on top)."""
    fields = {name: (Optional[f.annotation], None) for name, f in World.model_fields.items()}
    return create_model("WorldOverrides", __base__=Strict, **fields)


WorldOverrides = _world_overrides()
OptionsOverrides = _options_model()
ParamsOverrides = _params_model()
PresetName = Literal[tuple(presets.PRESETS)]  # type: ignore[valid-type]


class Variant(Strict):
    """One planner variant, layered on top of the top-level preset/options/params."""

    name: Annotated[str, Field(min_length=1)]
    preset: Optional[PresetName] = None
    options: OptionsOverrides = OptionsOverrides()
    params: ParamsOverrides = ParamsOverrides()
    c0: Optional[list[Finite]] = None
    world: WorldOverrides = WorldOverrides()


#: The most obstacles a config may list (each is compared with every link at every
#: candidate step; their number does not change the compiled program's size).
MAX_OBSTACLES = 256
#: The largest coordinate or size (m) of an obstacle: the arm reaches about 1 m.
MAX_OBSTACLE_REACH = 100.0
#: The keys of each obstacle kind (``kind`` besides): required, then optional.
OBSTACLE_KEYS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "sphere": (("centre", "radius"), ()),
    "capsule": (("start", "end", "radius"), ()),
    "box": (("centre", "half_extents"), ("rotation",)),
}


class Obstacle(Strict):
    """A static obstacle besides the target (ours; docs/MODEL.md "Obstacles (ours)"), in
    the arm's base frame (m): ``{kind: sphere, centre, radius}``, ``{kind: capsule,
    start, end, radius}`` (the core segment's ends) or ``{kind: box, centre,
    half_extents, rotation}`` (``rotation``: a rotation vector, axis times angle in rad,
    that turns the base frame's axes onto the box's; left out: ``[0, 0, 0]``,
    axis-aligned). Coordinates within +-``MAX_OBSTACLE_REACH`` m, sizes positive and at
    most that. Which keys a kind takes is checked by ``resolve`` (``OBSTACLE_KEYS``)."""

    kind: Literal["sphere", "capsule", "box"]
    centre: Optional[list[Finite]] = None
    radius: Optional[Finite] = None
    start: Optional[list[Finite]] = None
    end: Optional[list[Finite]] = None
    half_extents: Optional[list[Finite]] = None
    rotation: Optional[list[Finite]] = None

    @field_validator("centre", "start", "end")
    @classmethod
    def _point(cls, value):
        if value is not None and (len(value) != 3
                                  or not all(abs(x) <= MAX_OBSTACLE_REACH for x in value)):
            raise ValueError(f"expected a point [x, y, z] (m, each within "
                             f"+-{MAX_OBSTACLE_REACH:g})")
        return value

    @field_validator("radius")
    @classmethod
    def _radius(cls, value):
        if value is not None and not 0 < value <= MAX_OBSTACLE_REACH:
            raise ValueError(f"expected a positive number (m, at most {MAX_OBSTACLE_REACH:g})")
        return value

    @field_validator("half_extents")
    @classmethod
    def _half(cls, value):
        if value is not None and (len(value) != 3
                                  or not all(0 < x <= MAX_OBSTACLE_REACH for x in value)):
            raise ValueError(f"expected 3 positive numbers [hx, hy, hz] (m, each at most "
                             f"{MAX_OBSTACLE_REACH:g})")
        return value

    @field_validator("rotation")
    @classmethod
    def _rotation(cls, value):
        if value is not None and (len(value) != 3 or not all(abs(x) <= 10 for x in value)):
            raise ValueError("expected a rotation vector [rx, ry, rz] (rad, each within +-10)")
        return value


class Engine(Strict):
    """Scheduling (``jaxcr.engine.Settings``), devices, the compilation cache, CPU code.

    ``slots`` (lanes computed at once per device; ``null``: ``engine.default_slots``),
    ``chunk_steps`` (steps between refills), ``group`` (lanes stepped together: the
    slots run in groups of at most this many, the running plans packed first and the
    groups behind them skipped; ``null``: ``engine.default_group``, 32 on CPU, all slots
    at once elsewhere) and ``cpu_devices`` change speed only. ``cpu_fma: false`` (default) compiles CPU code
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
    group: Optional[PosInt] = None
    cpu_devices: Optional[PosInt] = None
    compilation_cache: bool = True
    compilation_cache_dir: Optional[str] = None
    bucket_factor: Optional[Annotated[int, Field(ge=2)]] = None
    cpu_fma: bool = False


#: At most this many recorded rounds per config (memory bound, see ``Trajectories``).
MAX_TRAJECTORY_ROUNDS = 256


class Trajectories(Strict):
    """Rounds (and variants; empty = all) recorded step by step; no rounds = off.

    Memory: ``(max_steps + 1) x (2 n_segments + 7)`` numbers per recorded (variant, round)
    -- 60 kB in float64 for the paper's robot and 500 steps -- so at most
    ``MAX_TRAJECTORY_ROUNDS`` = 256 rounds (15 MB per variant) may be recorded.
    """

    rounds: Annotated[list[Annotated[int, Field(ge=0)]], Field(max_length=MAX_TRAJECTORY_ROUNDS)] = []
    variants: list[str] = []


class Limits(Strict):
    """What a run may cost before it is refused (``jaxcr.preflight``).

    ``memory_gib``: the largest estimated memory (GiB) a run may need; the estimate is
    the rows held when the parts are joined plus one part's lanes (``preflight.estimate``).
    Raise it to run larger experiments on a larger machine.

    ``first_step``: what a variant whose first update would move a joint by more than the
    joint range does (``preflight.check_first_step``): ``refuse`` (default: the run is
    refused, naming ``dt``) or ``warn`` (a one-line warning names the variant and the run
    goes on), for studies that plan such readings on purpose to show how they fail (the
    variant sweep, ``configs/sweep.yaml``).
    """

    memory_gib: PosFloat = 4.0
    first_step: Literal["refuse", "warn"] = "refuse"


class Distributed(Strict):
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


class PaperRef(Strict):
    """The paper's numbers for one variant (Table 3), shown beside ours."""

    success_rate: Optional[Annotated[float, Field(ge=0, le=1)]] = None
    axis_error: Optional[Finite] = None
    steps: Optional[Finite] = None


class Config(Strict):
    """A type-checked experiment config (see the module docstring); ``resolve`` it."""

    name: Annotated[str, Field(pattern=r"^[A-Za-z0-9][A-Za-z0-9._-]*$")] = "experiment"
    seed: Annotated[int, Field(ge=0, lt=2**31)] = 0
    rounds: Optional[PosInt] = None
    precision: Literal["auto", "float32", "float64"] = "auto"
    chunk_size: PosInt = 250
    scenario: Scenario = Scenario()
    world: World = World()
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
    obstacles: Annotated[list[Obstacle], Field(max_length=MAX_OBSTACLES)] = []


_SPECIAL_KEYS = {("options", "n_grasp"):
                 "not settable: n_grasp is computed with grasping.n_grasp(robot, scenario.r_tar)",
                 ("options", "hold_steps"):
                 "not settable: hold_steps is computed from world.hold / world.period",
                 ("options", "base"):
                 "not settable: options.base is computed from world.base (fixed or free)"}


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


def parse(path: str | Path, overrides: list[str] = (), model: type[Config] = Config) -> Config:
    """Read, override and type-check a config as ``model`` (no cross-field checks,
    creates no arrays)."""
    data = read_mapping(path)
    data.setdefault("name", Path(path).stem)
    data = apply_overrides(data, list(overrides))
    return validate_data(data, model)


def top_c0(config: Config) -> tuple[float, ...]:
    """The top-level start configuration (rad): ``c0``, else the scenario kind's C0 for
    the config's number of segments (``scenarios.default_c0``: the paper's C0 for 4)."""
    if config.c0 is not None:
        return tuple(config.c0)
    n = config.robot.n_segments
    return scenarios.default_c0(config.scenario.kind,
                                robot_mod.Robot().n_segments if n is None else n)


def variant_c0(config: Config, index: int) -> tuple[float, ...]:
    """The start configuration of variant ``index`` (rad): the one rule every reader of a
    config uses -- its own ``c0``, else the top-level one (``top_c0``)."""
    own = config.variants[index].c0
    return tuple(own) if own is not None else top_c0(config)
