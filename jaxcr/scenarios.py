"""Target sets of the paper's experiments (Section 4.2) as batched ``Target`` pytrees.

Every random round draws from its own key ``fold_in(PRNGKey(seed), round)``, so a
round's target does not depend on the batch size, the chunking or which other rounds
run.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from jaxcr import grasping, kinematics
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


class TargetSet(NamedTuple):
    """A batch of targets and what describes each round (host numpy, leading axis R)."""

    targets: Target  # leaves (R, ...) as numpy arrays
    round: np.ndarray  # (R,) int
    axis_angle: np.ndarray  # (R,) rad, rotation of the y axis about z
    label: np.ndarray  # (R,) str, e.g. "P1" or "" for random rounds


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


def box_targets(
    seed: int,
    rounds,
    r_tar: float = 0.12,
    length: float = 0.5,
    x=(0.2, 0.4),
    y=(-0.2, 0.2),
    z=(0.3, 0.4),
    axis_angle=(np.pi / 6, np.pi / 3),
    dtype=np.float64,
) -> TargetSet:
    """The Table 3 Monte Carlo: position uniform in the box, axis angle uniform.

    Args:
      seed: experiment seed. rounds: ``(R,)`` round indices (any subset, any order).
    """
    rounds = np.asarray(rounds, dtype=np.int64)
    keys = round_keys(seed, rounds)
    lo = jnp.array([x[0], y[0], z[0], axis_angle[0]], jnp.float32)
    hi = jnp.array([x[1], y[1], z[1], axis_angle[1]], jnp.float32)
    u = np.asarray(jax.vmap(lambda k: jax.random.uniform(k, (4,), jnp.float32))(keys), np.float64)
    draw = np.asarray(lo, np.float64) + u * (np.asarray(hi, np.float64) - np.asarray(lo, np.float64))
    return TargetSet(
        targets=_targets(draw[:, :3], draw[:, 3], r_tar, length, dtype),
        round=rounds,
        axis_angle=draw[:, 3],
        label=np.full(rounds.shape, "", dtype=object),
    )


def table2_targets(r_tar: float = 0.12, length: float = 0.5, dtype=np.float64) -> TargetSet:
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
    )


def planar_targets(
    robot: Robot,
    r_tar: float,
    delivery_bends=(-0.2, 0.0, 0.2),
    length: float = 0.5,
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
    )
