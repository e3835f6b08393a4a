"""The continuum robot's parameters (Section 2 and Section 4, "initial settings").

The robot is ``n_segments`` identical segments in series; a segment is
``Tz(h0) R(q) Tz(h1) R(q) Tz(h2) R(q) Tz(h3)`` with ``R(q) = Rx(qx) Ry(qy)`` a Hooke
joint (eq. 1-2; the paper's 3 joints per segment; ``J`` joints in general, one more link
length than joints). Linkage cables keep the joints of a segment equal, so the
configuration is ``q = [q1x, q1y, ..., qSx, qSy]`` (2 numbers per segment, ``S =
n_segments``; the paper: S = 4, 8 numbers).

``Robot`` itself only refuses what no formula can take (no links, no segments, no key
points); the bounds below are what a config or ``jaxcr.plan(robot=...)`` may describe
(checked by ``jaxcr.config``, one line naming the field; docs/MODEL.md, "A robot of your
own"). Internal code builds sub-robots outside them (``grasping.delivery_end_frame``
takes the delivery segments alone).
"""

from __future__ import annotations

import math
import numbers

import numpy as np

from jaxcr import struct
from jaxcr.errors import show

#: A link length (m) of a robot a config may describe: 1 mm .. 10 m.
MIN_LINK_LENGTH, MAX_LINK_LENGTH = 1e-3, 10.0
#: Hooke joints per segment a config may ask for (``len(link_lengths) - 1``): 1 .. 8. The
#: kinematics takes any number; the bound keeps the unrolled programs small.
MAX_JOINTS_PER_SEGMENT = 8
#: Segments a config may ask for: eq. (23) gives at least 2 grasping segments
#: (``ceil(...) + 1``) and the planner needs at least one delivery segment before them, so
#: at least 3; at most 16 (every segment's joints are unrolled into the compiled program).
MIN_SEGMENTS, MAX_SEGMENTS = 3, 16
#: Key points per segment a config may ask for: 1 .. 300 (paper: 30).
MAX_KEY_POINTS_PER_SEGMENT = 300
#: The smallest ``r_cr``, ``cable_hole_radius`` and ``disk_spacing`` (m) a config may set.
MIN_RADIUS = 1e-4
#: Relative tolerance of the equal joint spacing ``h1 = ... = h_{J-1} = 2 h0 = 2 hJ``.
SPACING_RTOL = 1e-6


@struct.dataclass
class Robot:
    """Geometry of the paper's robot. Lengths in metres, angles in radians.

    A ``Robot`` is a static, hashable description: every field is static (part of the
    pytree's treedef; the tree has no leaves), so each value is one compiled program
    (``planner.make`` is cached on ``(robot, options)``; a ``jax.jit`` that takes a
    ``Robot`` argument retraces per value). To sweep a robot number (``q_max``,
    ``r_cr``, ...), use one variant per value; the numbers are not traced, and a
    gradient with respect to them is not taken through a plan.

    Attributes (with the bounds a config / ``jaxcr.plan(robot=...)`` may set, the module
    constants above):
      link_lengths: ``(h0, h1, ..., h_J)`` of one segment, ``J = joints_per_segment``;
        the paper: h0 = h3 = 0.065 m, h1 = h2 = 0.13 m. Config: 2 .. 9 lengths, each in
        [1 mm, 10 m], joints equally spaced (``h1 = ... = h_{J-1} = 2 h0 = 2 hJ``,
        ``equally_spaced``: the grasping geometry of eq. 23-26 is a regular polygon of
        side ``2 h0``).
      n_segments: number of segments, ``n_CR`` (paper: 4). Config: 3 .. 16, and at
        least ``n_grasp + 1`` (eq. 23) for the scenario's ``r_tar``.
      key_points_per_segment: key points for the repulsive field (paper: 30, 13 mm apart).
        Config: 1 .. 300.
      q_max: joint limit, ``|q| <= q_max`` (paper: pi/3). Config: in (0, pi/2].
      r_cr: radius of the rigid links ``r_CR`` (paper: 0.035 m). Config: in
        [0.1 mm, h0] (no link tube wider than the shortest link is long).
      cable_hole_radius: ``r_t`` of eq. (4)-(5). Table 1 is lost: documented default.
        Config: in [0.1 mm, r_cr] (the holes lie within the link).
      disk_spacing: ``h`` of eq. (4)-(6), hole-to-hole distance at q = 0 (Table 1 lost).
        Config: in [0.1 mm, joint_spacing] (the holes of neighbouring joints do not cross).
    """

    link_lengths: tuple[float, ...] = struct.static_field(default=(0.065, 0.13, 0.13, 0.065))
    n_segments: int = struct.static_field(default=4)
    key_points_per_segment: int = struct.static_field(default=30)
    q_max: float = struct.static_field(default=math.pi / 3)
    r_cr: float = struct.static_field(default=0.035)
    cable_hole_radius: float = struct.static_field(default=0.025)
    disk_spacing: float = struct.static_field(default=0.02)

    def __post_init__(self) -> None:
        for name in ("q_max", "r_cr", "cable_hole_radius", "disk_spacing"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, numbers.Real):
                raise TypeError(f"{name}: expected a number (a Robot is static: sweep it with "
                                f"one variant per value), got {type(value).__name__}")
        for name in ("n_segments", "key_points_per_segment"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, numbers.Integral):
                raise TypeError(f"{name}: expected an integer, got {type(value).__name__}")
        if not isinstance(self.link_lengths, tuple) or any(
                isinstance(h, bool) or not isinstance(h, numbers.Real) for h in self.link_lengths):
            raise TypeError(f"link_lengths: expected a tuple of numbers (a Robot is hashable), "
                            f"got {self.link_lengths!r}")
        if len(self.link_lengths) < 2:
            raise ValueError("link_lengths: expected at least 2 lengths (h0, h1)")
        if any(not (h > 0) for h in self.link_lengths):
            raise ValueError(f"link_lengths: expected positive lengths, got {self.link_lengths}")
        if self.n_segments < 1:
            raise ValueError(f"n_segments: expected >= 1, got {self.n_segments}")
        if self.key_points_per_segment < 1:
            raise ValueError(
                f"key_points_per_segment: expected >= 1, got {self.key_points_per_segment}"
            )

    # --- static derived quantities (plain Python / numpy, usable at trace time) ---
    @property
    def joints_per_segment(self) -> int:
        """Hooke joints per segment (paper: 3)."""
        return len(self.link_lengths) - 1

    @property
    def n_joints(self) -> int:
        """Total Hooke joints ``N`` (paper: 12)."""
        return self.n_segments * self.joints_per_segment

    @property
    def n_q(self) -> int:
        """Length of the coupled configuration ``q`` (paper: 8)."""
        return 2 * self.n_segments

    @property
    def segment_length(self) -> float:
        """Backbone length of one segment (paper: 0.39 m)."""
        return float(sum(self.link_lengths))

    @property
    def joint_spacing(self) -> float:
        """Distance between neighbouring joints of a straight arm (paper: 0.13 m): ``h1``,
        or ``hJ + h0`` across segments (the same for an ``equally_spaced`` robot)."""
        h = self.link_lengths
        return float(h[1]) if len(h) > 2 else float(h[0] + h[1])

    @property
    def equally_spaced(self) -> bool:
        """Whether every joint is ``2 h0`` from its neighbours and the segment ends lie
        ``h0`` beyond their outer joints: ``h0 = hJ`` and ``h1 = ... = h_{J-1} = 2 h0``
        (to ``SPACING_RTOL``). The grasping geometry (eq. 23-26: ``l_CR``, ``r_grasp``,
        the feasible ``r_tar``) is derived for such a segment, with ``h_v = h0``."""
        h = [float(x) for x in self.link_lengths]
        close = lambda a, b: abs(a - b) <= SPACING_RTOL * max(abs(a), abs(b))  # noqa: E731
        return close(h[0], h[-1]) and all(close(x, 2 * h[0]) for x in h[1:-1])

    @property
    def n_key_points(self) -> int:
        return self.n_segments * self.key_points_per_segment

    def key_point_layout(self) -> tuple[np.ndarray, np.ndarray]:
        """Which link each key point lies on and how far along it.

        Key points sit at arc length ``s_k = k L / K`` (k = 1..K) from the segment base
        along the backbone (paper: 13 mm apart, the last at the segment end; the
        robot base itself is not a key point).

        Returns:
          link: ``(n_key_points,)`` int, global link index ``segment * (J+1) + i``.
          offset: ``(n_key_points,)`` float, distance from that link's proximal end (m).
        """
        lengths = np.asarray(self.link_lengths, dtype=np.float64)
        starts = np.concatenate([[0.0], np.cumsum(lengths)[:-1]])
        k = self.key_points_per_segment
        s = np.arange(1, k + 1) * self.segment_length / k
        # a point exactly on a joint belongs to the link before it (its distal end)
        local = np.searchsorted(np.cumsum(lengths), s - 1e-12, side="left")
        local = np.minimum(local, len(lengths) - 1)
        offset = s - starts[local]
        n_links = len(lengths)
        link = (np.arange(self.n_segments)[:, None] * n_links + local[None, :]).reshape(-1)
        return link.astype(np.int32), np.tile(offset, self.n_segments)

    def key_point_slices(self) -> tuple[tuple[int, int], ...]:
        """``(start, stop)`` of the key points on each link, links base to tip (static).

        Key points are ordered along the backbone, so each link holds a contiguous run.
        """
        link, _ = self.key_point_layout()
        n_links = self.n_segments * (self.joints_per_segment + 1)
        starts = np.searchsorted(link, np.arange(n_links), side="left")
        stops = np.searchsorted(link, np.arange(n_links), side="right")
        return tuple((int(a), int(b)) for a, b in zip(starts, stops))


# ------------------------------------------------------------ the bounds of a config's robot


def bound_problem(key: str, value) -> str | None:
    """What is wrong with one ``robot:`` key's value on its own (the bounds above), as
    the ``expected ...`` of a one-line error, or ``None``."""
    if key == "link_lengths":
        most = MAX_JOINTS_PER_SEGMENT + 1
        if not 2 <= len(value) <= most:
            return (f"expected 2 to {most} lengths [h0, h1, ..., hJ] of one segment (1 to "
                    f"{most - 1} Hooke joints per segment)")
        if not all(MIN_LINK_LENGTH <= h <= MAX_LINK_LENGTH for h in value):
            return f"expected every length in [{MIN_LINK_LENGTH:g}, {MAX_LINK_LENGTH:g}] m"
    elif key == "n_segments" and not MIN_SEGMENTS <= value <= MAX_SEGMENTS:
        return (f"expected an integer in [{MIN_SEGMENTS}, {MAX_SEGMENTS}] (eq. 23 gives at "
                "least n_grasp = 2 grasping segments and the planner needs at least one "
                "delivery segment before them)")
    elif key == "key_points_per_segment" and not 1 <= value <= MAX_KEY_POINTS_PER_SEGMENT:
        return f"expected an integer in [1, {MAX_KEY_POINTS_PER_SEGMENT}]"
    elif key == "q_max" and not 0 < value <= math.pi / 2:
        return "expected a joint limit in (0, pi/2] rad"
    elif (key in ("r_cr", "cable_hole_radius", "disk_spacing")
          and not MIN_RADIUS <= value <= MAX_LINK_LENGTH):
        return f"expected a length in [{MIN_RADIUS:g}, {MAX_LINK_LENGTH:g}] m"
    return None


def design_problem(robot: Robot, given) -> tuple[str, str] | None:
    """The first bound between two fields that ``robot`` breaks, as ``(key, "expected
    ..., got ...")``, or ``None``: equally spaced joints (when ``link_lengths`` is in
    ``given``), ``r_cr <= min(link_lengths)``, ``cable_hole_radius <= r_cr``,
    ``disk_spacing <= joint_spacing``. The key named is the one of the pair in ``given``
    (the keys the user set; the first of the pair when both are)."""
    h = list(robot.link_lengths)
    if "link_lengths" in given and not robot.equally_spaced:
        return ("link_lengths", "expected equally spaced joints, [h, 2h, ..., 2h, h] (h1 = "
                "... = h_(J-1) = 2 h0 = 2 hJ: the grasping geometry of eq. 23-26 curls a "
                f"regular polygon of side 2 h0), got {show(h)}")
    pairs = (  # (key, other key, holds, what the key expects, what the other expects)
        ("r_cr", "link_lengths", robot.r_cr <= min(h),
         f"expected at most the shortest link, {min(h):g} m (no link tube wider than the "
         "link is long)",
         f"expected every link at least r_cr = {robot.r_cr:g} m long (or set robot.r_cr)"),
        ("cable_hole_radius", "r_cr", robot.cable_hole_radius <= robot.r_cr,
         f"expected at most r_cr = {robot.r_cr:g} m (the cable holes lie within the link)",
         f"expected at least cable_hole_radius = {robot.cable_hole_radius:g} m (the cable "
         "holes lie within the link; or set robot.cable_hole_radius)"),
        ("disk_spacing", "link_lengths", robot.disk_spacing <= robot.joint_spacing,
         f"expected at most the joint spacing 2 h0 = {robot.joint_spacing:g} m (the cable "
         "holes of neighbouring joints would cross)",
         f"expected a joint spacing 2 h0 of at least disk_spacing = {robot.disk_spacing:g} m "
         "(or set robot.disk_spacing)"),
    )
    for key, other, holds, mine, theirs in pairs:
        if not holds:
            if key in given or other not in given:
                return key, f"{mine}, got {show(getattr(robot, key))}"
            value = h if other == "link_lengths" else getattr(robot, other)
            return other, f"{theirs}, got {show(value)}"
    return None
