"""Resolution: a type-checked ``Config`` checked across its fields -> one frozen ``Resolved``.

``resolve`` checks ranges, names, joint limits and ``r_tar`` (eq. 23 and the feasible
range) and builds every variant's ``Robot``/``Options``/``Params``/C0 in the order the
package docstring gives, the round count, the precision and the digest: the one object
the runner, the metadata and ``--resume`` use. ``paper_applies`` / ``paper_values`` say
when the paper's Table 3 numbers compare with a run.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import BaseModel

from jaxcr import grasping, presets, runtime, scenarios
from jaxcr.config.models import (MAX_GRID_POINTS, MAX_HOLD_STEPS, OBSTACLE_KEYS, Config,
                                 PaperRef, World, parse, top_c0, variant_c0)
from jaxcr.errors import ConfigError, show, suggest
from jaxcr.params import Options, Params
from jaxcr.robot import Robot, design_problem



#: Fields added after result folders existed, with the value that means "as before":
#: ``ResolvedVariant.to_dict`` leaves a field out at that value (so the digests and the
#: metadata of runs from before it stay as they were), and ``results.reader`` puts it back.
LATER_DEFAULTS: dict[str, dict[str, Any]] = {
    "options": {"hold_steps": 0, "base": "fixed", "reaction": "ignore", "base_substeps": 4},
    "params": {"hold_margin": 0.0, "k_attitude": 0.0, "max_cable_speed": math.inf},
    "world": {"base": "fixed", "mass_ratio": 20.0, "base_size": 1.0, "link_density": 2700.0,
              "link_wall": 0.003},
}


#: ``robot:`` keys added after result folders existed: left out of the digest while unset
#: (``None``), so a config that does not set them keeps its digest. (The resolved
#: ``Robot`` in ``ResolvedVariant.to_dict`` always had them.)
LATER_ROBOT_KEYS = ("link_lengths", "n_segments", "key_points_per_segment")


@dataclasses.dataclass(frozen=True)
class ResolvedVariant:
    """One variant ready to plan: the jaxcr dataclasses used under ``jit``.

    Attributes:
      name: the variant's name.
      robot: its ``Robot``. options: its ``Options`` (``n_grasp`` from eq. 23).
      params: its ``Params`` (Python floats).
      c0: its start configuration ``(2S,)`` (rad).
      world: its ``World`` (the top-level ``world`` with the variant's own on top;
        ``Options.hold_steps`` is computed from it).
    """

    name: str
    robot: Robot
    options: Options
    params: Params
    c0: tuple[float, ...]
    world: World = World()

    def to_dict(self) -> dict:
        """Plain JSON-able description (for metadata and the digest). A hovering world
        (``World()``) and the ``LATER_DEFAULTS`` at their values are left out, so runs
        from before they existed keep their digest (``results.reader`` fills them back)."""
        parts = {"options": _plain(dataclasses.asdict(self.options)),
                 "params": _plain(dataclasses.asdict(self.params))}
        for part in ("options", "params"):
            for key, value in LATER_DEFAULTS[part].items():
                if parts[part][key] == value:
                    del parts[part][key]
        out = {
            "name": self.name,
            "robot": _plain(dataclasses.asdict(self.robot)),
            "options": parts["options"],
            "params": parts["params"],
            "c0": [float(q) for q in self.c0],
        }
        if self.world != World():
            out["world"] = _world_dump(self.world.model_dump(mode="json"))
        return out


def _world_dump(world: dict) -> dict:
    """``world`` without the ``LATER_DEFAULTS`` world fields at their values."""
    return {k: v for k, v in world.items()
            if not (k in LATER_DEFAULTS["world"] and LATER_DEFAULTS["world"][k] == v)}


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
        """The paper values shown beside ours (``paper_values``)."""
        return paper_values(self.config, self.robot)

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
            if variant_c0(config, i) != scenarios.C0_SPATIAL:
                where = f"variants.{i}.c0" if v.c0 is not None else "c0"
                why = f"{where}: differs from the paper's spatial C0"
                break
    return not why, why


def paper_values(config: Config, robot: Robot) -> dict[str, PaperRef]:
    """The paper values shown beside ours: ``config.paper`` when the run plans the
    paper's Table 3 scenario (``paper_applies``), else none."""
    return config.paper if paper_applies(config, robot)[0] else {}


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


def _robot(config: Config) -> Robot:
    """The ``Robot`` of ``config.robot`` (the paper's where a key is left out), checked
    across its keys (one-key bounds: ``models.RobotOverrides``); a ``ConfigError`` names
    the key that was set (the first of the pair when both were)."""
    own = config.robot.model_dump(exclude_none=True)
    if "link_lengths" in own:
        own["link_lengths"] = tuple(float(h) for h in own["link_lengths"])
    robot = Robot(**own)
    problem = design_problem(robot, set(own))
    if problem:
        raise ConfigError(f"robot.{problem[0]}", problem[1])
    return robot


def _check_segments(config: Config, robot: Robot) -> None:
    """``robot.n_segments`` (when set): at least ``n_grasp + 1``, eq. (23) for
    ``scenario.r_tar`` (the grasping segments and a delivery segment before them)."""
    if config.robot.n_segments is None:
        return
    r_tar = config.scenario.r_tar
    need = grasping.n_grasp(robot.replace(n_segments=10**6), r_tar)  # eq. (23) alone
    if robot.n_segments < need + 1:
        raise ConfigError("robot.n_segments", f"expected at least n_grasp + 1 = {need + 1} "
                          f"segments (eq. 23 gives n_grasp = {need} grasping segments for "
                          f"scenario.r_tar = {r_tar:g} m, and the planner needs a delivery "
                          f"segment before them), got {robot.n_segments}")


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
    _check_segments(config, robot)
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


def _variants(config: Config, robot: Robot, n_grasp: int) -> tuple[ResolvedVariant, ...]:
    """Every variant's Robot / Options / Params / C0 (``variant_c0``), in config order
    (the layering order of the package docstring)."""
    out = []
    for i, v in enumerate(config.variants):
        base = presets.preset(config.preset if v.preset is None else v.preset)
        opts = _layer(base["options"], config.options)
        pars = _layer(base["params"], config.params)
        opts, pars = _layer(opts, v.options), _layer(pars, v.params)
        opts["n_grasp"] = n_grasp
        world = _world(config, i)
        opts["hold_steps"] = hold_steps(world)
        opts["base"] = world.base
        out.append(ResolvedVariant(v.name, robot, Options(**opts), Params(**pars),
                                   variant_c0(config, i), world))
    return tuple(out)


def hold_steps(world: World) -> int:
    """``ceil(hold / period)``: the periods of the hold (a hold that is a whole number of
    periods to 1e-9 is exactly that many)."""
    return int(math.ceil(world.hold / world.period - 1e-9)) if world.hold > 0 else 0


def _world(config: Config, index: int) -> World:
    """Variant ``index``'s ``World``: the top-level one with the variant's own fields on
    top; ``ConfigError`` naming the field for a reversed range or a hold of more than
    ``MAX_HOLD_STEPS`` periods."""
    own = config.variants[index].world.model_dump(exclude_none=True)
    world = World.model_validate({**config.world.model_dump(), **own})
    where = (lambda k: f"variants.{index}.world.{k}") if own else (lambda k: f"world.{k}")
    for key in ("tumble_rate", "drift_speed"):
        value = getattr(world, key)
        if isinstance(value, list):
            _check_range(where(key) if key in own or not own else f"world.{key}", value)
    if hold_steps(world) > MAX_HOLD_STEPS:
        key = "hold" if "hold" in own or not own else "period"
        raise ConfigError(where(key), f"expected hold / period <= {MAX_HOLD_STEPS} periods, "
                                      f"got {world.hold:g} s / {world.period:g} s")
    return world


def _check_obstacles(config: Config) -> None:
    """Each obstacle has the keys of its kind (``models.OBSTACLE_KEYS``) and no other;
    ``ConfigError`` naming the key."""
    for i, o in enumerate(config.obstacles):
        required, optional = OBSTACLE_KEYS[o.kind]
        keys = " and ".join(", ".join(required).rsplit(", ", 1))
        keys += f" (and {', '.join(optional)})" if optional else ""
        given = o.model_dump(exclude_none=True)
        for key in required:
            if key not in given:
                raise ConfigError(f"obstacles.{i}.{key}", f"missing required key (a {o.kind} "
                                  f"has {keys})")
        for key in given:
            if key != "kind" and key not in required + optional:
                raise ConfigError(f"obstacles.{i}.{key}", f"not a key of a {o.kind} (a "
                                  f"{o.kind} has {keys}), got {show(given[key])}")


def _digest(config: Config, variants: tuple[ResolvedVariant, ...], precision: str) -> str:
    """sha256 of what decides the rows; ``limits`` (what a run may cost) and
    ``distributed`` (where it runs) do not, so a run started under one limit or on one
    machine can be resumed under another. ``scenario.invalid_starts: keep`` (the default)
    is left out too, so runs from before that key existed keep their digest, and so is
    ``engine.group`` (which slots a step computes together: the rows are bitwise the same
    for every value, ``tests/test_engine.py``)."""
    exclude: dict = {"limits": True, "distributed": True, "engine": {"group"}}
    if config.scenario.invalid_starts == "keep":
        exclude["scenario"] = {"invalid_starts"}
    if config.world == World():  # hovering: runs from before the world keep their digest
        exclude["world"] = True
    if not config.obstacles:  # none: runs from before obstacles keep their digest
        exclude["obstacles"] = True
    if all(not v.world.model_dump(exclude_none=True) for v in config.variants):
        exclude["variants"] = {"__all__": {"world"}}
    dump = config.model_dump(mode="python", exclude=exclude)
    for key in LATER_ROBOT_KEYS:  # unset later robot keys: as before they existed
        if dump["robot"].get(key, 0) is None:
            del dump["robot"][key]
    for world in [dump.get("world")] + [v.get("world") for v in dump.get("variants", [])]:
        for key, value in LATER_DEFAULTS["world"].items():  # as before they existed
            if world is not None and world.get(key, value) in (value, None):
                world.pop(key, None)
    for part in ("options", "params"):
        for fields in [dump[part]] + [v[part] for v in dump["variants"]]:
            for key in LATER_DEFAULTS[part]:  # unset later fields: as before they existed
                if key in fields and fields[key] is None:
                    del fields[key]
    blob = {"config": dump,
            "variants": [v.to_dict() for v in variants], "precision": precision}
    text = json.dumps(blob, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def resolve(config: Config) -> Resolved:
    """Check ``config`` across its fields and resolve it (``ConfigError`` on the first
    problem): the one object a run is made from."""
    _check_names(config)
    n_rounds = _round_count(config)
    robot = _robot(config)
    c0 = top_c0(config)
    n_grasp = _check_geometry(config, robot, c0)
    _check_obstacles(config)
    variants = _variants(config, robot, n_grasp)
    precision = runtime.effective_precision(config.precision)
    return Resolved(config, robot, variants, n_rounds, c0, precision,
                    _digest(config, variants, precision))


def load(path: str | Path, overrides: list[str] = ()) -> Resolved:
    """``resolve(parse(path, overrides))``; raises ``ConfigError``."""
    return resolve(parse(path, overrides))
