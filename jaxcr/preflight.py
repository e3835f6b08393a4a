"""Checks of a resolved run before it starts: the first step it would take and what it
would cost. Each refuses with a ``ConfigError`` naming the field to change.

* ``check_first_step``: the first planning period of every variant, from its C0 towards
  targets that stand for the scenario (``scenarios.probe_targets``), is run through the
  planner's own physics (``planner.physics``, the planner that will run: the paper's
  fields of eq. 34 *plus* the caging objective's increment ``caging.joint_increment``
  where ``options.objective`` is not ``none``, with ``fields.planning_target`` and
  ``caging.relaxed(params, 0)`` as the planner applies them). Two refusals:

  - the step length ``dt`` of eq. (35) is refused when, for some probe, the first
    update would move a joint by more than the whole joint range ``2 q_max``::

        min(dt max_j |dQ_j(C0)|, max_joint_step) > 2 q_max

    with ``dQ`` the planner's whole increment *before* the step control: ``dt dQ`` is
    the move ``planner.physics`` makes with ``step_control="cap"``,
    ``joint_limits="none"`` and no cap (``first_updates``), so neither the cap, nor
    ``slide``/``backtrack``, nor the joint-limit clip hides it (``physics`` does not
    return its increment; this reads it off ``physics`` itself rather than a copy of
    its arithmetic). Such a step does not integrate eq. (35); it throws the arm from
    limit to limit (docs/MODEL.md, "Step length"). ``max_joint_step`` enters as before:
    a cap at or below ``2 q_max`` keeps every first step within the range, whatever
    ``dt``.
  - a planner whose first step is non-finite at *every* probe (``planner.physics(...).q``
    or the observed gap not finite: each lane would stop at step 0 with status
    ``non_finite``) is refused, naming the field most likely responsible: ``dt`` when it
    is not finite in the run's precision, else the largest gain that enters ``dQ`` when
    ``dQ`` itself (the update at ``dt = 1``) is not finite, else ``dt`` when ``dt dQ``
    overflows, else ``options.step_control`` (or ``c0``, whose observation is then
    non-finite). A step that is non-finite for only some probes is the planner's
    verdict on those targets and is not refused.

  The actual first move ``max_j |q1_j - q0_j|`` (``q1 = planner.physics(...).q``: caps,
  step control and joint limits applied) is reported beside the update
  (``FirstStep``; ``check`` puts them in ``Estimate.first_steps``), for information.
  The update and the first period are one compiled program per (robot, options) for
  ``PROBE_LANES`` lanes (``first_steps_at``); the rule is checked for every variant
  before any first period is judged. ``first_updates`` alone (``jaxcr.plan``'s rule on
  its own lanes) is a smaller program of its own.

  With ``objective="lm"`` (the ``enveloping`` preset) the caging increment is the
  damped Gauss-Newton step divided by ``dt``, so its first update ``dt dQ`` does not
  grow with ``dt`` (the paper's fields are off there): a huge ``dt`` is refused only
  through the paper's fields or ``objective="hinge"``. The plain gradient steps from
  ``gd_step`` on, which do scale with ``dt``, are not the first step and are not checked.
* ``check_budget``: the memory a run needs is estimated from its rows and its recorded
  trajectories (``estimate``, ``trajectory_bytes``: every recorded lane holds
  ``max_steps + 1`` records whatever its plan does); above ``limits.memory_gib`` it is
  refused, saying the estimate and the field to lower (``rounds``, or
  ``options.max_steps`` / ``trajectories.rounds`` when the trajectories are most of it).

The command-line tool and ``jaxcr.run`` call ``check`` after ``config.resolve`` and
before anything is written; ``jaxcr.plan`` applies the first-step rule to its own lanes
(``first_step_sizes``).

Length: one module because both checks are one contract -- what a resolved run may do
before anything is written, refused the same way (one ``ConfigError`` naming the field to
change, ``_field``) -- and ``check`` runs them in order.
"""

from __future__ import annotations

import dataclasses
import functools
import warnings
from typing import Mapping, NamedTuple, Optional

import jax
import jax.numpy as jnp
import numpy as np

from jaxcr import engine, planner, results, runner, scenarios, warmstart
from jaxcr.config import ConfigError, Resolved
from jaxcr.params import Options, Params
from jaxcr.robot import Robot

#: Peak bytes per ``runs.parquet`` row while the parts are joined: the parts, the joined
#: and sorted frames and the Arrow table each hold a copy (``results.row_bytes`` each).
JOIN_COPIES = 4
#: Bytes per lane of one part on the device (state, target, params and the step's
#: temporaries: 120 key points' forces and Jacobian products), a generous bound.
LANE_BYTES = 64 * 1024
#: Copies of the per-step records held at once while trajectories are recorded
#: (``engine.record``: the host buffer and its device copy, the records put back in lane
#: order, the copy filled past each plan's stop).
RECORD_COPIES = 4
#: Copies of ``trajectories.parquet``'s rows held at once (``runner.record_trajectories``:
#: each lane's frame, their concatenation, the Arrow table written).
TRAJECTORY_ROW_COPIES = 3
#: Plan-steps per second the time estimate assumes (2 CPU cores, float64; README "Speed"
#: measures about 2.7e5 in float32): an order of magnitude, not a promise.
REFERENCE_RATE = 1e5


class Estimate(NamedTuple):
    """What a run needs, roughly.

    Attributes:
      rows: ``runs.parquet`` rows (rounds x variants).
      memory_bytes: peak memory estimate (bytes): the join of the parts plus one part's
        lanes plus the recorded trajectories (``trajectory_bytes``).
      max_plan_steps: an upper bound on the planning steps (every plan to ``max_steps``).
      seconds: ``max_plan_steps / REFERENCE_RATE``: an upper bound at the reference rate.
      first_steps: per variant name, its first planning period (``FirstStep``), for
        information; set by ``check`` (``None`` from ``estimate``).
      trajectory_bytes: the part of ``memory_bytes`` that the recorded trajectories
        need (``trajectory_bytes``; 0 when none are configured).
    """

    rows: int
    memory_bytes: int
    max_plan_steps: int
    seconds: float
    first_steps: Optional[Mapping[str, "FirstStep"]] = None
    trajectory_bytes: int = 0

    def describe(self) -> str:
        """``"2000 rows, about 2.3 MB of memory, at most ~10 s of planning"``."""
        return (f"{self.rows} rows, about {_bytes(self.memory_bytes)} of memory, at most "
                f"~{_duration(self.seconds)} of planning at {REFERENCE_RATE:.0e} plan-steps/s")


def _bytes(n: float) -> str:
    for unit, size in (("TiB", 2**40), ("GiB", 2**30), ("MiB", 2**20), ("kiB", 2**10)):
        if n >= size:
            return f"{n / size:.3g} {unit}"
    return f"{int(n)} B"


def _duration(s: float) -> str:
    for unit, size in (("days", 86400), ("h", 3600), ("min", 60)):
        if s >= size:
            return f"{s / size:.3g} {unit}"
    return f"{s:.2g} s"


def record_values(n_segments: int) -> int:
    """Numbers in one per-step record (``planner.Trajectory``): ``q`` (2S), status, gap,
    clearance, 4 field norms, time (7), centre, axis, base position (3 each), base
    quaternion (4), cables (3S): ``5 S + 21``."""
    return 2 * n_segments + 1 + 7 + 3 * 3 + 4 + 3 * n_segments


def _recorded(resolved: Resolved) -> list:
    """The variants whose trajectories are recorded (``runner.record_trajectories``)."""
    sel = resolved.config.trajectories
    if not sel.rounds:
        return []
    names = set(sel.variants or resolved.variant_names)
    return [v for v in resolved.variants if v.name in names]


def trajectory_bytes(resolved: Resolved, n_devices: int | None = None) -> int:
    """The memory recording the configured trajectories needs (bytes; 0: none).

    Per (robot, Options) group of the recorded variants (one ``engine.record`` each, as
    ``runner.plan_lanes`` batches them): its lanes (rounds x variants) padded as the
    engine pads its queue over ``n_devices`` (default ``jax.device_count()``), times
    ``planner.n_records`` (``max_steps + 1 + hold_steps``) records of ``record_values``
    numbers, ``RECORD_COPIES`` times; plus up to that many ``trajectories.parquet`` rows
    per lane (``results.trajectory_columns``), ``TRAJECTORY_ROW_COPIES`` times. Every
    group's records stay held until the rows are written."""
    chosen = _recorded(resolved)
    if not chosen:
        return 0
    n_rounds = len(resolved.config.trajectories.rounds)
    n_dev = jax.device_count() if n_devices is None else n_devices
    n_seg = resolved.robot.n_segments
    item = np.dtype(resolved.dtype).itemsize
    row = sum(results.KIND_BYTES[c.kind] for c in results.trajectory_columns(n_seg))
    total = 0
    for group in runner.group_variants(chosen):
        lanes = len(group) * n_rounds
        queue, _ = engine.queue_size(lanes, runner.settings(resolved), n_dev, "cpu")
        t = planner.n_records(chosen[group[0]].options)
        total += RECORD_COPIES * n_dev * queue * t * record_values(n_seg) * item
        total += TRAJECTORY_ROW_COPIES * lanes * t * row
    return int(total)


def estimate(resolved: Resolved, n_devices: int | None = None) -> Estimate:
    """The memory and time estimate of a run (``Estimate``); ``n_devices``: as
    ``trajectory_bytes``."""
    cfg = resolved.config
    n_var = len(resolved.variants)
    rows = resolved.n_rounds * n_var
    n_seg = resolved.robot.n_segments
    memory = rows * results.row_bytes(n_seg) * JOIN_COPIES
    memory += min(cfg.chunk_size, resolved.n_rounds) * n_var * LANE_BYTES
    traj = trajectory_bytes(resolved, n_devices)
    steps = sum(resolved.n_rounds * (v.options.max_steps + 1 + v.options.hold_steps)
                for v in resolved.variants)
    return Estimate(rows, int(memory + traj), int(steps), steps / REFERENCE_RATE,
                    trajectory_bytes=traj)


def _trajectory_refusal(resolved: Resolved, est: Estimate, limit: float) -> ConfigError:
    """The refusal of a run whose recorded trajectories are most of its memory: naming
    ``trajectories.rounds`` and the ``max_steps`` field of the longest recorded variant."""
    chosen = _recorded(resolved)
    longest = max(chosen, key=lambda v: planner.n_records(v.options))
    index = resolved.variants.index(longest)
    steps_field = _field(resolved, index, "options", "max_steps")
    n = len(resolved.config.trajectories.rounds)
    return ConfigError(
        "trajectories.rounds",
        f"expected recorded trajectories that fit limits.memory_gib = {limit:g} GiB, got "
        f"{n} round{'s' if n != 1 else ''} x {len(chosen)} variant"
        f"{'s' if len(chosen) != 1 else ''} recorded with {steps_field} = "
        f"{longest.options.max_steps} ({planner.n_records(longest.options)} records per "
        f"lane): about {_bytes(est.trajectory_bytes)} for the trajectories, "
        f"{_bytes(est.memory_bytes)} in all > {limit:g} GiB; lower {steps_field} or "
        "trajectories.rounds, or raise limits.memory_gib")


def check_budget(resolved: Resolved) -> Estimate:
    """``estimate`` or a ``ConfigError`` when it is above ``limits.memory_gib``: naming
    ``trajectories.rounds`` and ``options.max_steps`` when the recorded trajectories
    need more than the rest of the run, else ``rounds`` (``scenario`` for a fixed set
    of targets)."""
    est = estimate(resolved)
    limit = resolved.config.limits.memory_gib
    if est.memory_bytes > limit * 2**30:
        if est.trajectory_bytes > est.memory_bytes - est.trajectory_bytes:
            raise _trajectory_refusal(resolved, est, limit)
        field = "rounds" if resolved.config.rounds is not None else "scenario"
        raise ConfigError(
            field,
            f"expected a run that fits limits.memory_gib = {limit:g} GiB, got "
            f"{resolved.n_rounds} rounds x {len(resolved.variants)} variants = "
            f"{est.describe()}; lower {field} or raise limits.memory_gib")
    return est


#: Lanes per call of the first-step functions: one compiled shape serves every check.
PROBE_LANES = 32

#: The gains that enter ``dQ``: the paper's fields, then (``options.objective`` not
#: ``none``) the caging objective's, then (``options.caging_fields="on"``) the caging fields'.
_PAPER_GAINS = ("k_rot", "k_attp", "k_atto", "k_rep")
_OBJECTIVE_GAINS = ("k_cgap", "k_cenv", "k_cerr", "k_coff", "k_cclr", "k_canchor")
_FIELD_GAINS = ("k_wrap", "k_wrap_axial", "k_offset", "k_gap", "k_anchor")


class FirstStep(NamedTuple):
    """One variant's first planning period from its C0, over the probe targets.

    Attributes:
      update: the largest unconstrained first update ``dt max_j |dQ_j(C0)|`` (rad,
        ``first_updates``: before the cap, the step control and the joint limits) over
        the probes whose update has no NaN (``inf``: it overflowed; ``nan``: none).
      step: the largest ``min(update, max_joint_step)`` (rad, ``first_step_sizes``):
        what the rule compares with ``2 q_max``.
      move: the largest actual first move ``max_j |q1_j - q0_j|`` (rad) with
        ``q1 = planner.physics(...).q`` over the probes whose first step is finite
        (``nan``: none).
      finite: probes whose first step is finite (``first_moves``).
      probes: probe targets (``scenarios.probe_targets``).
    """

    update: float
    step: float
    move: float
    finite: int
    probes: int

    def describe(self) -> str:
        """``"first update 0.584 rad (capped 0.03), moved 0.03 rad; finite at 27/27 probes"``."""
        return (f"first update {self.update:.3g} rad (capped {self.step:.3g}), moved "
                f"{self.move:.3g} rad; finite at {self.finite}/{self.probes} probes")


def _batched(func, q0: np.ndarray, targets, pars: Params):
    """``func`` over the lanes in calls of ``PROBE_LANES`` lanes (the last one padded
    with lane 0); the outputs' leaves cut back to the ``B`` lanes."""
    n = q0.shape[0]
    idx = np.concatenate([np.arange(n), np.zeros(-n % PROBE_LANES, np.int64)])
    outs = [func(*(jax.tree.map(lambda a: a[idx[i:i + PROBE_LANES]], x)
                   for x in (q0, targets, pars)))
            for i in range(0, len(idx), PROBE_LANES)]
    return jax.tree.map(lambda *xs: np.concatenate([np.asarray(x) for x in xs])[:n], *outs)


def _lanes(params: Params, q0, targets, dtype):
    """Host arrays: ``q0 (B, 2S)``, ``targets`` with ``(B, ...)`` leaves, ``params``
    with ``(B,)`` leaves."""
    q0 = np.asarray(q0, dtype)
    host_t = jax.tree.map(lambda a: np.asarray(a, dtype), targets)
    return q0, host_t, params.broadcast(q0.shape[0], dtype)


#: Compiled first-step functions each of ``_update_function`` and ``_first_step_function``
#: keeps (least recently used dropped first): one per (robot, options) group of a run, as
#: ``planner.make`` keeps its planners (``planner.CACHE_SIZE``).
FUNCTION_CACHE_SIZE = planner.CACHE_SIZE


@functools.lru_cache(maxsize=FUNCTION_CACHE_SIZE)
def _update_function(robot: Robot, raw: Options):
    """jit(vmap) of the first update ``dt dQ(q)`` for lanes of (q, target, params):
    ``planner.physics``'s move with ``raw`` (``step_control="cap"``,
    ``joint_limits="none"``) and no cap, i.e. ``q + dt dQ - q``."""
    def one(q, target, params):
        free = params.replace(max_joint_step=jnp.full_like(params.dt, jnp.inf))
        return planner.physics(robot, q, target, free, raw, 0).q - q
    return warmstart.jit(jax.vmap(one), "first update", (robot, raw))


@functools.lru_cache(maxsize=FUNCTION_CACHE_SIZE)
def _first_step_function(robot: Robot, options: Options):
    """jit(vmap) of the first update (``_update_function``'s) and the first period
    ``planner.physics(robot, q, target, params, options, 0)`` in one program:
    ``(update (2S,), max_j |q1_j - q_j|, finite)`` per lane, finite as the planner tests
    it (``q1`` and the observed gap). One program, not two: for the ``enveloping`` preset
    on 2 cores it is traced and compiled in 24 s where an update and a period program
    took 10.5 s + 17.4 s (XLA computes their common part, the increment, once), with the same
    values bit for bit (``tests/test_preflight.py``; ``benchmarks/first_step_compile.py``)."""
    raw = _raw(options)

    def one(q, target, params):
        free = params.replace(max_joint_step=jnp.full_like(params.dt, jnp.inf))
        update = planner.physics(robot, q, target, free, raw, 0).q - q
        tr = planner.physics(robot, q, target, params, options, 0)
        finite = jnp.all(jnp.isfinite(tr.q)) & jnp.isfinite(tr.observation.gap)
        return update, jnp.max(jnp.abs(tr.q - q)), finite
    return warmstart.jit(jax.vmap(one), "first step", (robot, options))


def _raw(options: Options) -> Options:
    """``options`` for the first update: ``dQ`` does not depend on the step control, the
    joint limits or ``max_steps``, so every variant that differs only in those shares
    one compiled update."""
    return dataclasses.replace(options, step_control="cap", joint_limits="none", max_steps=1)


def first_updates(robot: Robot, options: Options, params: Params, q0: np.ndarray,
                  targets, dtype=np.float64) -> np.ndarray:
    """``(B, 2S)`` the first update ``dt dQ(q0)`` (rad) per lane, ``dQ`` the planner's whole
    increment (eq. 34 plus ``caging.joint_increment`` where ``options.objective`` is not
    ``none``): the move of ``planner.physics`` at step 0 with ``step_control="cap"``,
    ``joint_limits="none"`` and ``max_joint_step = inf``, i.e. before the cap, the step
    control and the joint limits.

    Args:
      q0: ``(B, 2S)`` start configurations. targets: ``Target`` with leaves ``(B, ...)``.
      params: ``Params`` with scalar or ``(B,)`` leaves.
    """
    q0, host_t, pars = _lanes(params, q0, targets, dtype)
    return _batched(_update_function(robot, _raw(options)), q0, host_t, pars)


def first_moves(robot: Robot, options: Options, params: Params, q0: np.ndarray,
                targets, dtype=np.float64) -> tuple[np.ndarray, np.ndarray]:
    """``(B,)`` the actual first move ``max_j |q1_j - q0_j|`` (rad) with
    ``q1 = planner.physics(robot, q0, target, params, options, 0).q`` (cap, step control
    and joint limits applied), and ``(B,)`` whether that first step is finite (``q1``
    and the observed gap: what the planner tests before it stops a lane as
    ``non_finite``). Arguments as ``first_updates``."""
    _, move, finite = first_steps_at(robot, options, params, q0, targets, dtype)
    return move, finite


def first_steps_at(robot: Robot, options: Options, params: Params, q0: np.ndarray,
                   targets, dtype=np.float64) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``first_updates`` and ``first_moves`` in one compiled program
    (``_first_step_function``): ``(B, 2S)`` updates, ``(B,)`` moves, ``(B,)`` finite.
    Arguments as ``first_updates``."""
    q0, host_t, pars = _lanes(params, q0, targets, dtype)
    func = _first_step_function(robot, dataclasses.replace(options, max_steps=1))
    update, move, finite = _batched(func, q0, host_t, pars)
    return update, move.astype(np.float64), finite.astype(bool)


def _update_sizes(update: np.ndarray) -> np.ndarray:
    """``(B,)`` ``max_j |update_j|`` per lane; 0 for a lane with a NaN (the planner's
    verdict: it stops that lane as ``non_finite``); ``inf`` stays (an overflowed update
    is larger than any joint range)."""
    size = np.abs(np.asarray(update, np.float64)).max(axis=1)
    return np.where(np.isnan(size), 0.0, size)


def first_step_sizes(robot: Robot, options: Options, params: Params, q0: np.ndarray,
                     targets, dtype=np.float64) -> np.ndarray:
    """``(B,)`` the first update's size ``min(dt max_j |dQ_j(q0)|, max_joint_step)`` (rad)
    per lane (``first_updates``: the planner's whole increment before the step control),
    computed in batches of ``PROBE_LANES``; a lane whose update has a NaN counts 0.

    Args:
      q0: ``(B, 2S)`` start configurations. targets: ``Target`` with leaves ``(B, ...)``.
      params: ``Params`` with scalar or ``(B,)`` leaves.
    """
    update = first_updates(robot, options, params, q0, targets, dtype)
    cap = np.asarray(params.broadcast(update.shape[0], dtype).max_joint_step, np.float64)
    return np.minimum(_update_sizes(update), cap)


def _probes(resolved: Resolved):
    """The probe targets of ``resolved``'s scenario and their number."""
    probes = scenarios.probe_targets(resolved.config.scenario, resolved.robot, resolved.dtype)
    return probes, int(np.asarray(probes.radius).shape[0])


def _starts(v, n: int, dtype) -> np.ndarray:
    return np.tile(np.asarray(v.c0, dtype), (n, 1))


def _variant_first_steps(resolved: Resolved) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Per variant, ``first_steps_at`` from its C0 over the probe targets: ``(update,
    move, finite)``."""
    dtype = resolved.dtype
    probes, n = _probes(resolved)
    return [first_steps_at(v.robot, v.options, v.params, _starts(v, n, dtype), probes, dtype)
            for v in resolved.variants]


def _summary(v, update: np.ndarray, move: np.ndarray, finite: np.ndarray) -> FirstStep:
    size = np.abs(np.asarray(update, np.float64)).max(axis=1)
    ok = ~np.isnan(size)
    step = np.minimum(_update_sizes(update), float(v.params.max_joint_step))
    return FirstStep(update=float(size[ok].max()) if ok.any() else float("nan"),
                     step=float(step.max()),
                     move=float(move[finite].max()) if finite.any() else float("nan"),
                     finite=int(finite.sum()), probes=int(len(finite)))


def first_steps(resolved: Resolved) -> dict[str, float]:
    """Per variant: the largest first update ``min(dt max|dQ|, max_joint_step)`` (rad,
    ``first_step_sizes``) from its C0 over ``scenarios.probe_targets`` (the rule's
    quantity; ``first_step_report`` adds the actual move)."""
    return {v.name: float(np.minimum(_update_sizes(u), float(v.params.max_joint_step)).max())
            for v, (u, _, _) in zip(resolved.variants, _variant_first_steps(resolved))}


def first_step_report(resolved: Resolved) -> dict[str, FirstStep]:
    """Per variant: its first planning period (``FirstStep``: the unconstrained update,
    the rule's step, the actual move through ``planner.physics``), checking nothing."""
    return _report(resolved, _variant_first_steps(resolved), strict=False)


def _report(resolved: Resolved, steps: list, strict: bool) -> dict[str, FirstStep]:
    out = {}
    for i, (v, (update, move, finite)) in enumerate(zip(resolved.variants, steps)):
        if strict and not finite.any():
            raise _non_finite(resolved, i, update, resolved.dtype)
        out[v.name] = _summary(v, update, move, finite)
    return out


def _field(resolved: Resolved, index: int, section: str, name: str) -> str:
    """The config field that set variant ``index``'s ``section.name`` (``params.dt``,
    ``options.step_control``): the variant's own when it sets it, else the top level."""
    if getattr(getattr(resolved.config.variants[index], section), name) is not None:
        return f"variants.{index}.{section}.{name}"
    return f"{section}.{name}"


def _dt_field(resolved: Resolved, index: int) -> str:
    """The config field that set variant ``index``'s dt."""
    return _field(resolved, index, "params", "dt")


def _non_finite(resolved: Resolved, index: int, update: np.ndarray, dtype) -> ConfigError:
    """The ``ConfigError`` for variant ``index`` whose first step is non-finite at every
    probe, naming the field most likely responsible (module docstring)."""
    v = resolved.variants[index]
    p, o = v.params, v.options
    where = (f"variant {v.name!r}: the planner's first step from C0 is non-finite at all "
             f"{len(update)} probe targets")
    expected = "expected a first step that is finite at some probe target"
    if not np.isfinite(np.asarray(p.dt, dtype)):
        return ConfigError(_dt_field(resolved, index),
                           f"{expected} ({where}: dt is not finite in {np.dtype(dtype).name}); "
                           f"lower dt, got {p.dt:g}")
    # the increment itself, apart from dt: the update at dt = 1 (the Gauss-Newton step of
    # objective lm is divided by dt, so its share of dt dQ is the same at any dt)
    unit = first_updates(v.robot, o, p.replace(dt=1.0), _starts(v, len(update), dtype),
                         _probes(resolved)[0], dtype)
    if not np.isfinite(unit).all():
        gains = (_PAPER_GAINS + (_OBJECTIVE_GAINS if o.objective != "none" else ())
                 + (_FIELD_GAINS if o.caging_fields == "on" else ()))
        gain = max(gains, key=lambda g: float(getattr(p, g)))
        return ConfigError(_field(resolved, index, "params", gain),
                           f"{expected} ({where}: its increment dQ is not finite and {gain} "
                           f"is the largest gain in it); lower {gain}, got {getattr(p, gain):g}")
    if not np.isfinite(update).all():
        return ConfigError(_dt_field(resolved, index),
                           f"{expected} ({where}: dt dQ overflows, max_joint_step = "
                           f"{p.max_joint_step:g}); lower dt, got {p.dt:g}")
    size = float(_update_sizes(update).max())
    if o.step_control != "cap":
        return ConfigError(_field(resolved, index, "options", "step_control"),
                           f"{expected} ({where}, though its update dt dQ is finite, at "
                           f"most {size:.3g} rad: the step control makes it non-finite); "
                           f"try another step_control, got {o.step_control!r}")
    c0 = "c0" if resolved.config.variants[index].c0 is None else f"variants.{index}.c0"
    return ConfigError(c0, f"{expected} ({where}, though its update dt dQ is finite, at most "
                           f"{size:.3g} rad: what it observes at C0 is not); got "
                           f"{list(v.c0)}")


def check_first_step(resolved: Resolved) -> dict[str, FirstStep]:
    """``first_step_report``, or a ``ConfigError``: naming the ``dt`` of the first variant
    whose first update would exceed the joint range ``2 q_max`` (every variant's update
    is checked before any first period is judged), or the field most likely responsible
    for a variant whose first step is non-finite at every probe target."""
    steps = _variant_first_steps(resolved)
    for i, (v, (update, _, _)) in enumerate(zip(resolved.variants, steps)):
        span = 2 * float(v.robot.q_max)
        step = float(np.minimum(_update_sizes(update), float(v.params.max_joint_step)).max())
        if step > span and resolved.config.limits.first_step == "warn":
            warnings.warn(f"variant {v.name!r}: its first update moves a joint by "
                          f"max|dt dQ(C0)| = {step:.3g} rad, more than the joint range 2 q_max "
                          f"= {span:.4g} rad (planned anyway: limits.first_step is warn)",
                          FirstStepWarning, stacklevel=2)
        elif step > span:
            raise ConfigError(
                _dt_field(resolved, i),
                f"expected a step whose first update moves no joint by more than the joint "
                f"range 2 q_max = {span:.4g} rad (variant {v.name!r}: max|dt dQ(C0)| = "
                f"{step:.3g} rad, dQ the planner's increment); lower dt or set "
                f"params.max_joint_step (or limits.first_step: warn), got {v.params.dt:g}")
    return _report(resolved, steps, strict=True)


class FirstStepWarning(UserWarning):
    """A variant's first update exceeds the joint range and ``limits.first_step`` is
    ``warn``: it is planned anyway."""


def check(resolved: Resolved, compile_run: bool = False) -> Estimate:
    """``check_budget`` then ``check_first_step``; returns the estimate with
    ``first_steps`` set. ``compile_run``: the run's first part compiles meanwhile, beside
    the first-step check's own program (``runner.compiling``; the CLI and ``jaxcr.run``),
    once the budget has passed."""
    est = check_budget(resolved)
    with runner.compiling(resolved, enabled=compile_run):
        steps = check_first_step(resolved)
    return est._replace(first_steps=steps)
