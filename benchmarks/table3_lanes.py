"""The Table 3 lanes the one-period benchmarks share (import it after ``runtime.configure``).

``lanes(preset, b)``: box targets of seed 0 (r_tar = 0.12 m) clear of the arm at the
spatial C0 (``invalid_starts: resample``, as the Table 3 configs draw them), K_atto = 2,
the preset's options and parameters, its planner and every lane's initial state;
``advanced(lanes, periods)`` the same lanes that many planning periods into their plans,
``planning_targets(lanes)`` the targets as the planner sees them.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from jaxcr import fields, grasping, planner, presets, scenarios
from jaxcr.params import Options, Params
from jaxcr.robot import Robot


class Lanes(NamedTuple):
    robot: Robot
    options: Options
    params: Params  # (b,) leaves
    targets: object  # (b,) target leaves
    planner: planner.Planner
    state: object  # (b,) planner state leaves


def lanes(preset: str, b: int, r_tar: float = 0.12) -> Lanes:
    robot = Robot()
    p = presets.preset(preset)
    options = Options(n_grasp=grasping.n_grasp(robot, r_tar), **p["options"])
    params = Params.stack([Params(**p["params"]).replace(k_atto=2.0)], b, np.float64)
    c0 = np.tile(np.asarray(scenarios.C0_SPATIAL), (b, 1))
    targets = scenarios.box_targets(0, np.arange(b), r_tar=r_tar, dtype=np.float64,
                                    robot=robot, starts=c0).targets
    pl = planner.make(robot, options)
    state = jax.vmap(pl.lane.init)(jnp.asarray(c0), targets)
    return Lanes(robot, options, params, targets, pl, state)


def advanced(lanes: Lanes, periods: int) -> Lanes:
    """``lanes`` with every lane's state ``periods`` planning periods on (``Lane.step``)."""
    step = jax.jit(jax.vmap(lambda s, t, p: lanes.planner.lane.step(s, t, p)[0]))
    state = lanes.state
    for _ in range(periods):
        state = step(state, lanes.targets, lanes.params)
    return lanes._replace(state=jax.block_until_ready(state))


def planning_targets(lanes: Lanes):
    """``(b,)`` target leaves as the planner sees them (``fields.planning_target``)."""
    return jax.vmap(lambda t: fields.planning_target(t, lanes.options))(lanes.targets)
