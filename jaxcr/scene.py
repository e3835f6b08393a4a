"""One lane's world: the target at t = 0, how it moves, and the planning clock (ours).

The paper plans around a target that hovers; a ``Scene`` adds time. Planning step ``k``
happens at ``t_k = k T`` (``T``: ``Scene.period``, s). The planner (``jaxcr.planner``)
observes the target where it is at ``t_k`` (``at``). Its fields may see it
``lookahead`` seconds ahead (``Scene.lookahead``: prediction, ours). It certifies each
move against the target's own motion over the period (``speed_bound``). Every field is
a leaf, so a sweep over tumble rates, drift speeds or periods is one more ``vmap``.

Obstacles besides the target (``Scene.obstacles``, ours) are static in the arm's base
frame: spheres, capsules and boxes (``jaxcr.obstacles``).

A plain ``Target`` stands for the hovering target of the paper (``still``): static
``Motion``, ``T = PERIOD``, no lookahead. Static poses are the target's own values
(``motion.pose``), so a hovering scene plans exactly what the target alone does.

One lane; ``vmap`` for batches.
"""

from __future__ import annotations

import jax.numpy as jnp

from jaxcr import motion as mo
from jaxcr import obstacles as ob
from jaxcr import servicer as sv
from jaxcr import struct, vec
from jaxcr.target import Target

#: Default planning period ``T`` (s): 10 Hz, a common rate for a cable-driven arm's
#: planner. With ``enveloping``'s 0.03 rad cap per period the joints turn at most
#: 0.3 rad/s (docs/MODEL.md "Time").
PERIOD = 0.1


@struct.dataclass
class Scene:
    """One lane's world (every field a leaf; a batch adds a leading axis).

    Attributes:
      target: the ``Target`` at ``t = 0`` (scalar ``radius``/``length``, ``(3,)``
        ``centre``/``axis``).
      motion: how it moves (``jaxcr.motion.Motion``; ``Motion.static()``: it hovers).
      period: ``()`` ``T`` (s), the planning period: step ``k`` is at ``t = k T``.
      lookahead: ``()`` (s) how far ahead of ``t`` the planner's fields see the target
        (prediction, ours; 0: where it is now). The stop test and the clearances see
        it where it is.
      servicer: the mass model of the arm and its base (``jaxcr.servicer.Servicer``),
        read only with a free base (``Options.base = "free"``); ``None``: its defaults.
      obstacles: static obstacles besides the target (``obstacles.Obstacles``: spheres,
        capsules, boxes; ours), fixed in the arm's base (mount) frame; ``None`` (or none
        of any kind): there are none, and no obstacle code is traced (``obstacles``).
    """

    target: Target
    motion: mo.Motion
    period: jnp.ndarray
    lookahead: jnp.ndarray
    servicer: sv.Servicer | None = None
    obstacles: ob.Obstacles | None = None


def still(target: Target, period=PERIOD) -> Scene:
    """The hovering target of the paper: static motion, period ``period``, no lookahead
    (dtype of ``target.radius``)."""
    dt = jnp.asarray(target.radius).dtype
    return Scene(target=target, motion=mo.Motion.static(dt),
                 period=jnp.asarray(period, dt), lookahead=jnp.zeros((), dt))


def of(world: Scene | Target) -> Scene:
    """``world`` as a ``Scene`` (a ``Target`` becomes ``still(target)``)."""
    return world if isinstance(world, Scene) else still(world)


def servicer(scene: Scene) -> sv.Servicer:
    """The scene's ``Servicer`` (its defaults, in the period's dtype, when it has none)."""
    if scene.servicer is not None:
        return scene.servicer
    return sv.Servicer.make(dtype=scene.period.dtype)


def obstacles(scene: Scene) -> ob.Obstacles | None:
    """The scene's obstacles, or ``None`` when it has none (``obstacles.present``: decided
    from the shapes, so it is static under ``jit`` and a scene without obstacles traces
    exactly the program of one that has no such field)."""
    return scene.obstacles if ob.present(scene.obstacles) else None


def time(scene: Scene, step) -> jnp.ndarray:
    """``()`` ``t = step T`` (s) of planning step ``step``."""
    return scene.period * jnp.asarray(step, scene.period.dtype)


def at(scene: Scene, t) -> Target:
    """The ``Target`` at time ``t`` (s) (``motion.pose``)."""
    return mo.pose(scene.target, scene.motion, t)


def speed_bound(scene: Scene, target: Target) -> jnp.ndarray:
    """``()`` a bound on the speed of every point of ``target`` (m/s; the scene's target
    posed anywhere, possibly expanded): ``|v| + |w| sqrt(r^2 + (L / 2)^2)`` (a rigid
    body's point moves at ``v + w x (p - c)``; ``|w|`` is constant for a torque-free
    body). Over one period the clearance of any link changes by at most ``T`` times it
    more than the arm's own motion does (``planner.physics``); 0 when the target hovers."""
    w = vec.norm(mo.angular_velocity(scene.target, scene.motion, 0.0), 0.0)
    reach = jnp.sqrt(target.radius ** 2 + (target.length / 2) ** 2)
    return vec.norm(scene.motion.velocity, 0.0) + w * reach


def surface_velocity(scene: Scene, t, p: jnp.ndarray) -> jnp.ndarray:
    """``(..., 3)`` velocity (m/s) of the target's body point now at ``p (..., 3)``,
    time ``t`` (``motion.point_velocity``)."""
    return mo.point_velocity(scene.target, scene.motion, t, p)
