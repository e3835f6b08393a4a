"""Each round's world: the target's motion drawn from the round's key, and the lanes'
``Scene`` (ours; docs/MODEL.md "Target motion").

A config's ``world`` section (``jaxcr.config.World``, per variant) gives the planning
period, the lookahead and the motion's *magnitudes*: a tumble rate and a drift speed,
each a number or a ``[min, max]`` range. Per round, from ``fold_in(fold_in(PRNGKey(seed),
round), MOTION_SALT)``, five uniforms ``u`` draw the rest:

* ``u0``: the tumble rate within its range (unused for a number);
* ``u1``: the drift speed within its range (likewise);
* ``u2``: the azimuth ``phi = 2 pi u2`` of the angular momentum about the target's
  initial axis ``a0``: ``n = cos(nu) a0 + sin(nu) (cos(phi) e1 + sin(phi) e2)``
  (``nu``: ``world.nutation``; ``e1, e2``: a fixed orthonormal pair normal to ``a0``);
* ``u3, u4``: the drift direction, uniform on the sphere (``z = 2 u3 - 1``, azimuth
  ``2 pi u4``).

Obstacles besides the target (a config's top-level ``obstacles`` list, ours) are the
same in every round and lane: ``lane_obstacles`` turns the list into one lane's
``obstacles.Obstacles`` (``None`` for an empty list), and ``scenes`` repeats it per lane.

So the variants of a round see the same directions and, with the same ranges, the same
rates (common random numbers), and a round's motion depends on (seed, round, its target,
the world) only. The target's initial pose is the scenario's draw, unchanged
(``scenarios.targets``; valid starts as configured).
"""

from __future__ import annotations

from typing import Protocol, Sequence

import numpy as np

from jaxcr import scenarios
from jaxcr.motion import Motion
from jaxcr.obstacles import Obstacles
from jaxcr.scene import Scene
from jaxcr.servicer import Servicer
from jaxcr.target import Target

#: The salt of the motion's uniforms (1: the start perturbation, 2: target redraws).
MOTION_SALT = 3


class WorldSpec(Protocol):
    """What ``motions`` and ``scenes`` read of a config's ``World`` (units there)."""

    period: float  # s
    tumble_rate: float | Sequence[float]  # deg/s, number or [min, max]
    nutation: float  # deg
    drift_speed: float | Sequence[float]  # m/s, number or [min, max]
    density: float  # kg/m^3
    lookahead: float  # s
    mass_ratio: float  # base mass / arm mass
    base_size: float  # m
    link_density: float  # kg/m^3
    link_wall: float  # m


class ObstacleSpec(Protocol):
    """What ``lane_obstacles`` reads of a config's ``Obstacle`` (m, rad; base frame)."""

    kind: str  # sphere | capsule | box
    centre: Sequence[float] | None  # sphere, box
    radius: float | None  # sphere, capsule
    start: Sequence[float] | None  # capsule
    end: Sequence[float] | None  # capsule
    half_extents: Sequence[float] | None  # box
    rotation: Sequence[float] | None  # box: rotation vector (rad); None: axis-aligned


def lane_obstacles(specs: Sequence[ObstacleSpec], dtype=np.float64) -> Obstacles | None:
    """One lane's ``obstacles.Obstacles`` (numpy leaves) of a config's ``obstacles`` list
    (``None`` when it is empty: the scenes then carry none, and plan exactly as without
    the key)."""
    if not specs:
        return None
    pick = lambda kind: [o for o in specs if o.kind == kind]  # noqa: E731
    return Obstacles.make(
        spheres=[(o.centre, o.radius) for o in pick("sphere")],
        capsules=[(o.start, o.end, o.radius) for o in pick("capsule")],
        boxes=[(o.centre, o.half_extents, (0.0, 0.0, 0.0) if o.rotation is None else o.rotation)
               for o in pick("box")], dtype=dtype)


def _draw(value, u: np.ndarray) -> np.ndarray:
    """``value`` for every round, or ``min + (max - min) u`` for a ``[min, max]`` range."""
    if isinstance(value, (list, tuple)):
        lo, hi = float(value[0]), float(value[1])
        return lo + (hi - lo) * u
    return np.full(u.shape, float(value))


def _normal_pair(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(R, 3)`` twice: a right-handed orthonormal pair ``e1, e2`` normal to unit ``a``."""
    helper = np.where((np.abs(a[:, 2]) < 0.9)[:, None], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0])
    e1 = np.cross(a, helper)
    e1 /= np.linalg.norm(e1, axis=-1, keepdims=True)
    return e1, np.cross(a, e1)


def motions(world: WorldSpec, seed: int, rounds, targets: Target, dtype=np.float64) -> Motion:
    """The ``Motion`` of each round (numpy leaves, leading axis ``R``) of targets
    ``targets`` (their axes at t = 0; module docstring)."""
    rounds = np.asarray(rounds, np.int64)
    u = scenarios.round_uniforms(seed, rounds, 5, salt=MOTION_SALT)
    a0 = np.asarray(targets.axis, np.float64)
    a0 = a0 / np.linalg.norm(a0, axis=-1, keepdims=True)
    e1, e2 = _normal_pair(a0)
    nu, phi = np.radians(world.nutation), 2 * np.pi * u[:, 2]
    n = np.cos(nu) * a0 + np.sin(nu) * (np.cos(phi)[:, None] * e1 + np.sin(phi)[:, None] * e2)
    z, az = 2 * u[:, 3] - 1, 2 * np.pi * u[:, 4]
    rho = np.sqrt(np.maximum(1 - z * z, 0.0))
    direction = np.stack([rho * np.cos(az), rho * np.sin(az), z], -1)
    speed = _draw(world.drift_speed, u[:, 1])
    return Motion(velocity=(speed[:, None] * direction).astype(dtype),
                  momentum_axis=n.astype(dtype),
                  tumble_rate=np.radians(_draw(world.tumble_rate, u[:, 0])).astype(dtype),
                  density=np.full(len(rounds), world.density, dtype))


def scenes(world: WorldSpec, seed: int, rounds, targets: Target, dtype=np.float64,
           obstacles: Sequence[ObstacleSpec] = ()) -> Scene:
    """The lanes' ``Scene`` of each round (numpy leaves, leading axis ``R``): the
    scenario's targets at t = 0, their ``motions``, ``world.period``,
    ``world.lookahead``, the servicer's mass model (``servicer.Servicer``: read only
    with a free base) and the ``obstacles`` (the config's list, the same in every lane;
    none: ``Scene.obstacles = None``)."""
    n = len(np.asarray(rounds))
    full = lambda x: np.full(n, x, dtype)  # noqa: E731
    lane = lane_obstacles(obstacles, dtype)
    tiled = None if lane is None else _tile(lane, n)
    return Scene(target=targets, motion=motions(world, seed, rounds, targets, dtype),
                 period=full(world.period), lookahead=full(world.lookahead),
                 servicer=Servicer(density=full(world.link_density), wall=full(world.link_wall),
                                   mass_ratio=full(world.mass_ratio),
                                   base_size=full(world.base_size)),
                 obstacles=tiled)


def _tile(obs: Obstacles, n: int) -> Obstacles:
    """``obs`` with a leading lane axis of ``n`` (numpy copies)."""
    return Obstacles(**{f: np.repeat(np.asarray(getattr(obs, f))[None], n, 0)
                        for f in obs.__dataclass_fields__})
