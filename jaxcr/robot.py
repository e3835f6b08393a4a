"""The continuum robot's parameters (Section 2 and Section 4, "initial settings").

The robot is ``n_segments`` identical segments in series; a segment is
``Tz(h0) R(q) Tz(h1) R(q) Tz(h2) R(q) Tz(h3)`` with ``R(q) = Rx(qx) Ry(qy)`` a Hooke
joint (eq. 1-2). Linkage cables keep the joints of a segment equal, so the
configuration is ``q = [q1x, q1y, ..., q4x, q4y]`` (2 numbers per segment).
"""

from __future__ import annotations

import math
import numbers

import numpy as np

from jaxcr import struct


@struct.dataclass
class Robot:
    """Geometry of the paper's robot. Lengths in metres, angles in radians.

    A ``Robot`` is a static, hashable description: every field is static (part of the
    pytree's treedef; the tree has no leaves), so each value is one compiled program
    (``planner.make`` is cached on ``(robot, options)``; a ``jax.jit`` that takes a
    ``Robot`` argument retraces per value). To sweep a robot number (``q_max``,
    ``r_cr``, ...), use one variant per value; the numbers are not traced, and a
    gradient with respect to them is not taken through a plan.

    Attributes:
      link_lengths: ``(h0, h1, ..., h_J)`` of one segment, ``J = joints_per_segment``;
        the paper: h0 = h3 = 0.065 m, h1 = h2 = 0.13 m.
      n_segments: number of segments, ``n_CR`` (paper: 4).
      key_points_per_segment: key points for the repulsive field (paper: 30, 13 mm apart).
      q_max: joint limit, ``|q| <= q_max`` (paper: pi/3).
      r_cr: radius of the rigid links ``r_CR`` (paper: 0.035 m).
      cable_hole_radius: ``r_t`` of eq. (4)-(5). Table 1 is lost: documented default.
      disk_spacing: ``h`` of eq. (4)-(6), hole-to-hole distance at q = 0 (Table 1 lost).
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
