"""Target sets of the paper's experiments (Section 4.2) as batched ``Target`` pytrees.

This module owns the scenario kinds: what targets a kind plans for (``targets``), how
many rounds it has (``fixed_count``), its start configuration (``default_c0``) and its
defaults. Nothing else branches on the kind.

* ``box``: the Table 3 Monte Carlo, centres uniform in a box, axis angle uniform;
* ``table2``: the three points P1-P3 of Table 2;
* ``planar``: one planar target per delivery-segment bend (Section 4.2.1);
* ``grid``: a regular grid of target centres over the box (and of axis angles over
  their range), for success maps (ours, not in the paper).

Every random round draws from its own key ``fold_in(PRNGKey(seed), round)``, so a
round's target does not depend on the batch size, the chunking or which other rounds
run.

Valid starts. A box draw may put the solid target cylinder through the arm at the
round's start configuration (``contact.clearance < 0``: about a fifth of Table 3's
draws at r_tar = 0.12 m, L = 0.5 m from the spatial C0), a placement no real target can
have. ``invalid_starts: keep`` (the default, the paper's Monte Carlo) plans for every
draw as it comes; ``invalid_starts: resample`` (``box`` only) redraws such a round until
its target clears the start of *every* variant (each variant's own C0, perturbed per
round as ``start_configurations``), so all variants of a round still plan for one
target. Attempt 0 is the ``keep`` draw itself, so a round whose first draw is valid keeps
its target bit for bit; attempt ``k >= 1`` draws the same distribution from
``fold_in(fold_in(round key, 2), k)`` (salt 1 is the start perturbation's). So a
round's target depends on (seed, round, its starts, robot, scenario) only, never on the
batch, the chunking or the other rounds; ``TargetSet.rejected`` counts the draws it
rejected (``box_targets`` with ``starts``; at most ``MAX_DRAWS`` attempts, then a
``ConfigError``).

Length: one module because the kinds are one contract -- every function here answers
one question (targets, counts, C0, defaults, paper or not) for every kind, and a new kind
touches all of them at once.
"""

from __future__ import annotations

import functools
import math
from typing import Literal, NamedTuple, Protocol, Sequence

import jax
import jax.numpy as jnp
import numpy as np

from jaxcr import contact, grasping, kinematics
from jaxcr.errors import ConfigError
from jaxcr.robot import Robot
from jaxcr.target import Target

#: Start configuration of the planar runs (Section 4.2.1).
C0_PLANAR = (0.0, -0.2, 0.0, 0.15, 0.0, 0.15, 0.0, 0.2)
#: Start configuration of the spatial runs (Section 4.2.2, Tables 2-3).
C0_SPATIAL = (0.05, 0.05, 0.05, 0.15, -0.05, 0.15, 0.0, 0.2)
#: Table 2 target positions (radius 0.4 m at azimuth 30, 45, 60 deg, z = 0.4 m).
TABLE2_POINTS = {
    "P1": (0.3464, 0.2, 0.4),
    "P2": (0.2828, 0.2828, 0.4),
    "P3": (0.2, 0.3464, 0.4),
}

Kind = Literal["box", "table2", "planar", "grid"]
#: The scenario kinds, in the order the docs list them.
KINDS: tuple[str, ...] = Kind.__args__
#: Target cylinder length (m) when a scenario gives none: the paper gives none (docs/MODEL.md).
TARGET_LENGTH = 0.5
#: Table 3's sampling box for the target centre (m): x, y, z ranges.
BOX = {"x": (0.2, 0.4), "y": (-0.2, 0.2), "z": (0.3, 0.4)}
#: Table 3's range of the axis angle about z (rad): [pi/6, pi/3].
AXIS_ANGLE = (math.pi / 6, math.pi / 3)
#: The planar scenario's delivery-segment bends q_1y (rad), one target each.
DELIVERY_BENDS = (-0.2, 0.0, 0.2)
#: Points per axis of the ``grid`` kind: x, y, z over the box, axis angles over their range.
GRID = {"x": 5, "y": 5, "z": 3, "axis_angle": 1}
#: What a scenario does with a draw whose target overlaps the arm at the round's start.
InvalidStarts = Literal["keep", "resample"]
#: Attempts per round of ``invalid_starts: resample`` before it gives up (the round's
#: target region then (almost) always overlaps the start).
MAX_DRAWS = 1000
#: Salt of the redraws: attempt ``k >= 1`` uses ``fold_in(fold_in(round key, 2), k)``.
REDRAW_SALT = 2


class Spec(Protocol):
    """What a scenario description provides (``config.Scenario`` is one)."""

    kind: str
    r_tar: float
    target_length: float
    axis_angle: Sequence[float]
    delivery_bends: Sequence[float]
    invalid_starts: str  # "keep" | "resample" (read with getattr, default "keep")

    @property
    def box(self): ...  # with attributes x, y, z: (min, max) each

    @property
    def grid(self): ...  # with attributes x, y, z, axis_angle: points per axis


class TargetSet(NamedTuple):
    """A batch of targets and what describes each round (host numpy, leading axis R)."""

    targets: Target  # leaves (R, ...) as numpy arrays
    round: np.ndarray  # (R,) int
    axis_angle: np.ndarray  # (R,) rad, rotation of the y axis about z
    label: np.ndarray  # (R,) str, e.g. "P1" or "" for random rounds
    rejected: np.ndarray  # (R,) int, draws rejected for overlapping the start (resample)


def axis_from_angle(angle) -> np.ndarray:
    """``(..., 3)`` the y axis turned about z by ``angle``: ``Rz(angle) e_y``."""
    a = np.asarray(angle, dtype=np.float64)
    return np.stack([-np.sin(a), np.cos(a), np.zeros_like(a)], -1)


def _targets(centre, angle, r_tar, length, dtype) -> Target:
    centre = np.asarray(centre, dtype=np.float64)
    n = centre.shape[0]
    return Target(
        centre=centre.astype(dtype),
        axis=axis_from_angle(angle).astype(dtype),
        radius=np.full(n, r_tar, dtype),
        length=np.full(n, length, dtype),
    )


def round_keys(seed: int, rounds: np.ndarray) -> jax.Array:
    """``(R,)`` PRNG keys ``fold_in(PRNGKey(seed), round)``."""
    base = jax.random.PRNGKey(seed)
    return jax.vmap(lambda r: jax.random.fold_in(base, r))(jnp.asarray(rounds, jnp.uint32))


@functools.partial(jax.jit, static_argnames=("size", "salt", "minval"))
def _round_uniforms(seed, rounds, size: int, salt: int | None, minval: float):
    """``(R, size)`` float32 uniforms on ``[minval, 1)`` from ``round_keys(seed, rounds)``
    (folded once more with ``salt`` if given): one compiled program instead of a compile
    per operation on the start-up path."""
    keys = jax.vmap(lambda r: jax.random.fold_in(jax.random.PRNGKey(seed), r))(rounds)
    if salt is not None:
        keys = jax.vmap(lambda k: jax.random.fold_in(k, salt))(keys)
    return jax.vmap(lambda k: jax.random.uniform(k, (size,), jnp.float32, minval, 1.0))(keys)


def round_uniforms(seed: int, rounds, size: int, salt: int | None = None,
                   minval: float = 0.0) -> np.ndarray:
    """``(R, size)`` float64 copies of the float32 uniforms each round draws from its key
    ``fold_in(PRNGKey(seed), round)`` (``fold_in(., salt)`` first if ``salt`` is given)."""
    rounds = jnp.asarray(np.asarray(rounds, np.int64), jnp.uint32)
    u = _round_uniforms(jnp.asarray(seed), rounds, size=size, salt=salt, minval=minval)
    return np.asarray(u, np.float64)


@functools.partial(jax.jit, static_argnames=("size",))
def _redraw_uniforms(seed, rounds, attempt, size: int):
    """``(R, size)`` float32 uniforms on ``[0, 1)`` of redraw ``attempt`` (traced: one
    program for every attempt) from ``fold_in(fold_in(round key, REDRAW_SALT), attempt)``."""
    keys = jax.vmap(lambda r: jax.random.fold_in(jax.random.PRNGKey(seed), r))(rounds)
    keys = jax.vmap(lambda k: jax.random.fold_in(jax.random.fold_in(k, REDRAW_SALT),
                                                 attempt))(keys)
    return jax.vmap(lambda k: jax.random.uniform(k, (size,), jnp.float32))(keys)


def draw_uniforms(seed: int, rounds, size: int, attempt: int = 0) -> np.ndarray:
    """``(R, size)`` float64 copies of the float32 uniforms of draw ``attempt`` of each
    round: attempt 0 is ``round_uniforms(seed, rounds, size)`` (today's draw), attempt
    ``k >= 1`` comes from ``fold_in(fold_in(round key, REDRAW_SALT), k)``."""
    if attempt == 0:
        return round_uniforms(seed, rounds, size)
    rounds = jnp.asarray(np.asarray(rounds, np.int64), jnp.uint32)
    u = _redraw_uniforms(jnp.asarray(seed), rounds, jnp.asarray(attempt, jnp.uint32),
                         size=size)
    return np.asarray(u, np.float64)


def _box_draw(u, x, y, z, axis_angle) -> np.ndarray:
    """``(R, 4)`` centre x, y, z and axis angle from ``(R, 4)`` uniforms."""
    lo = np.array([x[0], y[0], z[0], axis_angle[0]], np.float32).astype(np.float64)
    hi = np.array([x[1], y[1], z[1], axis_angle[1]], np.float32).astype(np.float64)
    return lo + u * (hi - lo)


def box_targets(
    seed: int,
    rounds,
    r_tar: float = 0.12,
    length: float = TARGET_LENGTH,
    x=BOX["x"],
    y=BOX["y"],
    z=BOX["z"],
    axis_angle=AXIS_ANGLE,
    dtype=np.float64,
    robot: Robot | None = None,
    starts=None,
    max_draws: int = MAX_DRAWS,
) -> TargetSet:
    """The Table 3 Monte Carlo: position uniform in the box, axis angle uniform; with
    ``starts``, only targets clear of the arm (``invalid_starts: resample``).

    Args:
      seed: experiment seed. rounds: ``(R,)`` round indices (any subset, any order).
      robot, starts: ``None`` keeps every draw (``invalid_starts: keep``); else
        ``starts`` is ``(V, R, 2S)`` (or ``(R, 2S)``), each variant's start configuration
        of each round in the order of ``rounds``, and a round whose draw overlaps the arm
        (``start_clearance < 0``) is drawn again, attempt ``k`` from
        ``draw_uniforms(..., attempt=k)``, until it clears; ``rejected`` counts its
        rejected draws (0: the first draw, bit for bit).
      max_draws: attempts per round before a ``ConfigError`` naming
        ``scenario.invalid_starts`` and the round.

    Every attempt draws and tests all ``R`` rounds (one batch shape: one compile of each
    program); only rounds still pending take the new draw, and the loop stops as soon as
    none is, so a round's target depends on (seed, round, its starts) only.
    """
    rounds = np.asarray(rounds, dtype=np.int64)
    rejected = np.zeros(len(rounds), np.int64)
    if starts is None:
        draw = _box_draw(round_uniforms(seed, rounds, 4), x, y, z, axis_angle)
    else:
        draw = _resample(seed, rounds, robot, starts, r_tar, length, (x, y, z, axis_angle),
                         rejected, max_draws)
    return TargetSet(
        targets=_targets(draw[:, :3], draw[:, 3], r_tar, length, dtype),
        round=rounds,
        axis_angle=draw[:, 3],
        label=np.full(rounds.shape, "", dtype=object),
        rejected=rejected,
    )


#: ``start_clearance`` pads its (start, target) lanes to a multiple of this, so batches
#: of up to this many lanes (a part's rounds x variants, a last shorter part) share one
#: compiled program.
CLEARANCE_LANES = 1024


@jax.jit
def _lane_clearance(robot: Robot, q, centre, axis, radius, length):
    """``(L,)`` ``contact.clearance`` of lanes of (configuration, target): one program
    (``robot`` is a pytree argument)."""
    target = Target(centre=centre, axis=axis, radius=radius, length=length)
    return contact.clearance(robot, kinematics.forward(robot, q), target)


def start_clearance(robot: Robot, targets: Target, starts) -> np.ndarray:
    """``(R,)`` each round's clearance (m, < 0: overlap) between the arm at each of its
    start configurations ``starts`` (``(V, R, 2S)`` or ``(R, 2S)``: one per variant) and
    its solid target (``targets``, leaves ``(R, ...)``): the smallest over the starts.

    Computed in float64 where JAX has it, whatever the run's precision, on the ``V R``
    lanes padded to a multiple of ``CLEARANCE_LANES`` (each lane's value does not depend
    on the others)."""
    starts = np.asarray(starts, np.float64)
    starts = starts[None] if starts.ndim == 2 else starts
    n_v, n_r = starts.shape[:2]
    n = n_v * n_r
    pad = -n % CLEARANCE_LANES
    lane = np.concatenate([np.arange(n), np.zeros(pad, np.int64)])  # padding: lane 0
    q = starts.reshape(n, -1)[lane]
    leaves = [np.tile(np.asarray(a, np.float64), (n_v,) + (1,) * (np.ndim(a) - 1))[lane]
              for a in (targets.centre, targets.axis, targets.radius, targets.length)]
    c = _lane_clearance(robot, jnp.asarray(q), *map(jnp.asarray, leaves))
    return np.asarray(c, np.float64)[:n].reshape(n_v, n_r).min(axis=0)


def _resample(seed, rounds, robot, starts, r_tar, length, ranges, rejected,
              max_draws) -> np.ndarray:
    """``(R, 4)`` the first draw of each round clear of the arm at its ``starts``
    (``box_targets``); fills ``rejected`` in place."""
    starts = np.asarray(starts, np.float64)
    starts = starts[None] if starts.ndim == 2 else starts
    if starts.shape[1] != len(rounds):
        raise ValueError(f"starts: expected (V, {len(rounds)}, 2S), got {starts.shape}")
    draw = np.zeros((len(rounds), 4))
    pending = np.ones(len(rounds), bool)
    for attempt in range(max_draws):
        if not pending.any():
            break
        d = _box_draw(draw_uniforms(seed, rounds, 4, attempt), *ranges)
        trial = _targets(d[:, :3], d[:, 3], r_tar, length, np.float64)
        ok = pending & (start_clearance(robot, trial, starts) >= 0)
        draw[ok] = d[ok]
        rejected[ok] = attempt
        pending &= ~ok
    if pending.any():
        r = int(rounds[np.argmax(pending)])
        raise ConfigError("scenario.invalid_starts",
                          f"resample: round {r} found no target clear of its start "
                          f"configuration in {max_draws} draws (the box lies on the arm?); "
                          "use keep or another box")
    return draw



def table2_targets(r_tar: float = 0.12, length: float = TARGET_LENGTH,
                   dtype=np.float64) -> TargetSet:
    """P1-P3 of Table 2, each with its axis turned by its own azimuth (30/45/60 deg),
    so the robot curls in the vertical plane through the target."""
    names = list(TABLE2_POINTS)
    centre = np.array([TABLE2_POINTS[k] for k in names])
    angle = np.arctan2(centre[:, 1], centre[:, 0])
    return TargetSet(
        targets=_targets(centre, angle, r_tar, length, dtype),
        round=np.arange(len(names)),
        axis_angle=angle,
        label=np.array(names, dtype=object),
        rejected=np.zeros(len(names), np.int64),
    )


def planar_targets(
    robot: Robot,
    r_tar: float,
    delivery_bends=DELIVERY_BENDS,
    length: float = TARGET_LENGTH,
    method: str = "taylor",
    dtype=np.float64,
) -> TargetSet:
    """Three planar targets (Section 4.2.1): axis along y, centres in the x-z plane.

    The paper's positions are only in its lost Figures 12-13. We place each at the
    centre ``O_grasp`` (beta = 0, towards +x) of the planar grasping workspace for the
    delivery segment bent to ``q1y`` in ``delivery_bends`` -- inside the workspace by
    construction (eq. 20-21).
    """
    n_arr = robot.n_segments - grasping.n_grasp(robot, r_tar)
    rg = float(grasping.r_grasp(robot, r_tar, method=method))
    centres = []
    for bend in delivery_bends:
        q = np.zeros(robot.n_q)
        q[1 : 2 * n_arr : 2] = bend
        frame = np.asarray(kinematics.forward(robot, jnp.asarray(q)).segment_ends[n_arr - 1])
        centres.append(frame[:3, :3] @ np.array([rg, 0.0, 0.0]) + frame[:3, 3])
    centre = np.array(centres)
    n = len(centres)
    return TargetSet(
        targets=_targets(centre, np.zeros(n), r_tar, length, dtype),
        round=np.arange(n),
        axis_angle=np.zeros(n),
        label=np.array([f"bend{b:+.2f}" for b in delivery_bends], dtype=object),
        rejected=np.zeros(n, np.int64),
    )


def grid_axis(lo: float, hi: float, n: int) -> np.ndarray:
    """``(n,)`` evenly spaced points of ``[lo, hi]``, both ends included; one point is
    the middle."""
    return np.array([(lo + hi) / 2]) if n == 1 else np.linspace(lo, hi, n)


def grid_targets(counts=GRID, r_tar: float = 0.12, length: float = TARGET_LENGTH,
                 x=BOX["x"], y=BOX["y"], z=BOX["z"], axis_angle=AXIS_ANGLE,
                 dtype=np.float64) -> TargetSet:
    """A regular grid of targets for success maps: ``counts["x"] x counts["y"] x
    counts["z"]`` centres over the box times ``counts["axis_angle"]`` axis angles over
    their range (``grid_axis``: ends included, one point = the middle).

    Round ``k`` is the k-th point in C order (x slowest, the axis angle fastest); its
    label ``"i,j,k,l"`` gives the point's index on each axis. ``R = prod(counts)``.
    """
    axes = [grid_axis(*lim, int(counts[a])) for a, lim in
            (("x", x), ("y", y), ("z", z), ("axis_angle", axis_angle))]
    mesh = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 4)
    index = np.stack(np.meshgrid(*(np.arange(len(a)) for a in axes), indexing="ij"),
                     -1).reshape(-1, 4)
    return TargetSet(
        targets=_targets(mesh[:, :3], mesh[:, 3], r_tar, length, dtype),
        round=np.arange(len(mesh)),
        axis_angle=mesh[:, 3],
        label=np.array([",".join(map(str, i)) for i in index], dtype=object),
        rejected=np.zeros(len(mesh), np.int64),
    )


def _grid_counts(spec) -> dict[str, int]:
    g = spec.grid
    return {a: int(getattr(g, a)) for a in GRID}


# ----------------------------------------------------------------------- by kind


def fixed_count(spec: Spec) -> int | None:
    """Number of targets of a fixed-target kind; ``None`` for the random ``box``."""
    if spec.kind == "grid":
        return math.prod(_grid_counts(spec).values())
    return {"box": None, "table2": len(TABLE2_POINTS),
            "planar": len(spec.delivery_bends)}[spec.kind]


def default_c0(kind: str, n_segments: int = 4) -> tuple[float, ...]:
    """The paper's start configuration for the kind: planar C0 or spatial C0.

    For a robot of ``n_segments != 4`` (ours; docs/MODEL.md, "A robot of your own")
    segment ``j`` takes the bends of the paper's segment ``j mod 4`` (0-based, base to
    tip: the paper's pattern repeated, or cut): every segment stays slightly bent as in
    the paper (a straight arm, q = 0, leaves the posture normals of eq. 31 undefined:
    consecutive segment ends collinear), the planar C0 stays planar (every ``q_x = 0``),
    and 4 segments give the paper's C0 exactly."""
    c0 = C0_PLANAR if is_planar(kind) else C0_SPATIAL
    per = len(c0) // 2
    return tuple(c0[2 * (j % per) + a] for j in range(int(n_segments)) for a in (0, 1))


def is_planar(kind: str) -> bool:
    """Whether the kind's targets and robot stay in the x-z plane (Section 4.2.1)."""
    return kind == "planar"


def sampling_box(spec: Spec) -> tuple[tuple[float, float], ...] | None:
    """``((x0, x1), (y0, y1), (z0, z1))`` the centres are drawn from (``box``) or laid
    on (``grid``), or ``None``."""
    if spec.kind not in ("box", "grid"):
        return None
    return tuple(tuple(getattr(spec.box, a)) for a in "xyz")


def paper_mismatch(spec: Spec) -> str:
    """Why ``spec`` is not the paper's Table 3 scenario (``box`` kind, r_tar = 0.12 m,
    the ``BOX`` and ``AXIS_ANGLE`` ranges), naming the first field that differs; ``""``
    when it is. The paper gives no target length, so that may be anything."""
    close = lambda a, b: all(abs(float(x) - float(y)) <= 1e-9 for x, y in zip(a, b))  # noqa: E731
    if spec.kind != "box":
        return f"scenario.kind: {spec.kind}, the paper's Table 3 is box"
    if abs(spec.r_tar - 0.12) > 1e-9:
        return f"scenario.r_tar: {spec.r_tar}, the paper's Table 3 has 0.12"
    for axis in "xyz":
        if not close(getattr(spec.box, axis), BOX[axis]):
            return (f"scenario.box.{axis}: {list(getattr(spec.box, axis))}, the paper's "
                    f"Table 3 has {list(BOX[axis])}")
    if not close(spec.axis_angle, AXIS_ANGLE):
        return f"scenario.axis_angle: {list(spec.axis_angle)}, the paper's Table 3 has [pi/6, pi/3]"
    if invalid_starts(spec) != "keep":
        return (f"scenario.invalid_starts: {invalid_starts(spec)}, the paper's Table 3 keeps "
                "every draw")
    return ""


def probe_targets(spec: Spec, robot: Robot, dtype=np.float64) -> Target:
    """A few targets that stand for the scenario (``preflight``'s first-step check):
    ``box``/``grid``: the box's centre and 8 corners, each at the axis-angle range's two
    ends and middle (27 targets); the other kinds: all their targets."""
    if spec.kind in ("box", "grid"):
        corners = [grid_axis(*getattr(spec.box, a), 2) for a in "xyz"]
        pts = np.stack(np.meshgrid(*corners, indexing="ij"), -1).reshape(-1, 3)
        pts = np.concatenate([pts.mean(0, keepdims=True), pts])
        angles = grid_axis(*spec.axis_angle, 3)
        centre = np.repeat(pts, len(angles), axis=0)
        return _targets(centre, np.tile(angles, len(pts)), spec.r_tar, spec.target_length,
                        dtype)
    return targets(spec, robot, 0, np.arange(fixed_count(spec)), dtype).targets


def take(ts: TargetSet, index: np.ndarray) -> TargetSet:
    """The rounds of ``ts`` at positions ``index``."""
    index = np.asarray(index, dtype=np.int64)
    return TargetSet(
        targets=jax.tree.map(lambda a: np.asarray(a)[index], ts.targets),
        round=np.asarray(ts.round)[index],
        axis_angle=np.asarray(ts.axis_angle)[index],
        label=np.asarray(ts.label)[index],
        rejected=np.asarray(ts.rejected)[index],
    )


def invalid_starts(spec: Spec) -> str:
    """``spec.invalid_starts`` (``"keep"`` for a spec without that field)."""
    return getattr(spec, "invalid_starts", "keep")


def targets(spec: Spec, robot: Robot, seed: int, rounds, dtype=np.float64,
            starts=None) -> TargetSet:
    """The targets of rounds ``rounds`` of scenario ``spec``.

    ``box`` draws each round from its own key; with ``invalid_starts: resample`` it redraws
    the rounds whose target overlaps the arm at any of their ``starts`` (``(V, R, 2S)``,
    required then: ``box_targets``). The fixed kinds (``table2``, ``planar``,
    ``grid``) index their targets by round (round ``k`` is the k-th target).
    """
    rounds = np.asarray(rounds, dtype=np.int64)
    if spec.kind == "box":
        box = spec.box
        if invalid_starts(spec) == "resample":
            if starts is None:
                raise ValueError("scenarios.targets: invalid_starts resample needs the "
                                 "rounds' start configurations (runner.round_targets)")
            return box_targets(seed, rounds, spec.r_tar, spec.target_length, box.x, box.y,
                               box.z, spec.axis_angle, dtype, robot=robot, starts=starts)
        return box_targets(seed, rounds, spec.r_tar, spec.target_length,
                           box.x, box.y, box.z, spec.axis_angle, dtype)
    if spec.kind == "table2":
        full = table2_targets(spec.r_tar, spec.target_length, dtype)
    elif spec.kind == "grid":
        box = spec.box
        full = grid_targets(_grid_counts(spec), spec.r_tar, spec.target_length,
                            box.x, box.y, box.z, spec.axis_angle, dtype)
    else:
        full = planar_targets(robot, spec.r_tar, tuple(spec.delivery_bends),
                              spec.target_length, dtype=dtype)
    return take(full, rounds)


def start_configurations(c0: Sequence[float], seed: int, rounds, half_width: float = 0.0,
                         dtype=np.float64) -> np.ndarray:
    """``(R, 2S)`` start configurations: ``c0`` plus, per round, a uniform perturbation in
    ``[-half_width, half_width]`` per joint (rad) drawn from ``fold_in(round key, 1)``, so
    it depends on (seed, round) only and is independent of the round's target draw.
    ``half_width = 0`` gives ``c0`` for every round exactly."""
    rounds = np.asarray(rounds, dtype=np.int64)
    c0 = np.asarray(c0, dtype=np.float64)
    q0 = np.tile(c0, (len(rounds), 1))
    if half_width > 0:
        q0 = q0 + half_width * round_uniforms(seed, rounds, c0.shape[0], salt=1, minval=-1.0)
    return q0.astype(dtype)
