"""The lanes the planner and engine tests share (``tests/test_planner.py``,
``tests/test_engine.py``): the paper's robot from the spatial C0 with 120 steps, towards
box targets; fixtures are imported by name (``from lanes import box``)."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxcr import planner, scenarios
from jaxcr.params import Options
from jaxcr.robot import Robot

ROBOT = Robot()
C0 = jnp.array(scenarios.C0_SPATIAL)
OPTS = Options(max_steps=120)


def lane(tree, i):
    """Lane ``i`` of a batched pytree (leading axis)."""
    return jax.tree.map(lambda a: jnp.asarray(a[i]), tree)


@pytest.fixture(scope="module")
def box():
    """12 box targets of seed 0."""
    return scenarios.box_targets(0, np.arange(12))


@pytest.fixture(scope="module")
def plan1():
    """One whole plan of one lane from C0 (``planner.plan``), jitted once per module."""
    return jax.jit(lambda t, p: planner.plan(ROBOT, C0, t, p, OPTS))
