"""Outcome metrics: gap (eq. 24), axis error (eq. 36), enclosure, clearance, aggregates."""

import jax.numpy as jnp
import numpy as np
import pytest

from jaxcr import contact, kinematics, metrics
from jaxcr.params import Options
from jaxcr.robot import Robot
from jaxcr.target import Target

ROBOT = Robot()


def curled(bend=0.6):
    """Delivery straight, the three grasping segments bent about +y (planar curl)."""
    return jnp.array([0, 0, 0, bend, 0, bend, 0, bend], dtype=float)


def circle_target(q, r=0.12):
    """A target centred on the circle the grasping segments' joints lie on."""
    kin = kinematics.forward(ROBOT, q)
    pts = np.asarray(kin.joints[3:])  # joints of segments 2-4 (all on one circle)
    # circumcentre of three of them in the x-z plane
    a, b, c = pts[0][[0, 2]], pts[4][[0, 2]], pts[8][[0, 2]]
    d = 2 * (a[0] * (b[1] - c[1]) + b[0] * (c[1] - a[1]) + c[0] * (a[1] - b[1]))
    ux = ((a @ a) * (b[1] - c[1]) + (b @ b) * (c[1] - a[1]) + (c @ c) * (a[1] - b[1])) / d
    uz = ((a @ a) * (c[0] - b[0]) + (b @ b) * (a[0] - c[0]) + (c @ c) * (b[0] - a[0])) / d
    return Target(jnp.array([ux, 0.0, uz]), jnp.array([0.0, -1.0, 0.0]), jnp.array(r), jnp.array(0.5))


def test_gap_is_distance_between_delivery_end_and_tip():
    q = curled()
    kin = kinematics.forward(ROBOT, q)
    t = circle_target(q)
    g = metrics.gap(ROBOT, kin, t, Options(gap_points="backbone"))
    np.testing.assert_allclose(g, np.linalg.norm(kin.segment_ends[3, :3, 3] - kin.segment_ends[0, :3, 3]))
    # the inner-side points are r_CR closer to the axis: a smaller gap on a curl
    g_in = metrics.gap(ROBOT, kin, t, Options(gap_points="inner"))
    assert g_in < g


def test_axis_error_zero_for_a_planar_curl_about_the_axis_and_two_when_reversed():
    q = curled()
    kin = kinematics.forward(ROBOT, q)
    t = circle_target(q)
    np.testing.assert_allclose(metrics.axis_error(ROBOT, kin, t, 3), 0.0, atol=1e-9)
    flipped = t.replace(axis=-t.axis)
    np.testing.assert_allclose(metrics.axis_error(ROBOT, kin, flipped, 3), 2.0, atol=1e-9)


def test_axis_error_of_a_tilted_axis_by_hand():
    q = curled()
    kin = kinematics.forward(ROBOT, q)
    ang = 0.3
    t = circle_target(q).replace(axis=jnp.array([np.sin(ang), -np.cos(ang), 0.0]))
    # both normals are -y: || 2 (-y - a) || / 2 = |(-y) - a| = 2 sin(ang / 2)
    np.testing.assert_allclose(metrics.axis_error(ROBOT, kin, t, 3), 2 * np.sin(ang / 2), atol=1e-9)


@pytest.mark.parametrize("bend", [0.4, 0.6, 0.9])
def test_enveloping_angle_of_a_curl_around_the_target(bend):
    q = curled(bend)
    kin = kinematics.forward(ROBOT, q)
    t = circle_target(q)
    # the backbone turns by 3 segments x 3 joints x bend; around its own circle centre the
    # swept angle equals that turn (the chords of the end half-links are on the circle)
    env = metrics.enveloping_angle(ROBOT, kin, t, 3)
    assert abs(float(env) - 9 * bend) < 0.08


def test_plane_offset_is_the_axial_shift():
    q = curled()
    kin = kinematics.forward(ROBOT, q)
    t = circle_target(q)
    np.testing.assert_allclose(metrics.plane_offset(ROBOT, kin, t, 3), 0.0, atol=1e-12)
    shifted = t.replace(centre=t.centre + jnp.array([0.0, 0.07, 0.0]))
    # axis is -y: the robot sits 0.07 m along +axis direction... i.e. at axial -(-0.07)
    np.testing.assert_allclose(metrics.plane_offset(ROBOT, kin, shifted, 3), 0.07, atol=1e-12)


def test_clearance_signs():
    q = jnp.zeros(8)
    kin = kinematics.forward(ROBOT, q)
    far = Target(jnp.array([1.0, 0, 0.507]), jnp.array([0, 1.0, 0]), jnp.array(0.12), jnp.array(0.5))
    np.testing.assert_allclose(metrics.clearance(ROBOT, kin, far), 1.0 - 0.12 - 0.035, atol=1e-9)
    through = far.replace(centre=jnp.array([0.0, 0.0, 0.5]))
    assert metrics.clearance(ROBOT, kin, through) < 0


# ------------------------------------------------------------------ encircled (ours)


def _curl(bend: float) -> jnp.ndarray:
    """Delivery segment straight up, every grasping joint bent by ``bend`` about y: the
    grasping segments form a regular polygon (side 0.13 m, turn ``bend`` per joint) whose
    inscribed circle has radius 0.065 / tan(bend / 2), centred on the +x side of P_A."""
    return jnp.array([0.0, 0.0, 0.0, bend, 0.0, bend, 0.0, bend])


@pytest.mark.parametrize("case", ["wrapped", "half_wrap", "off_plane", "off_slab",
                                  "colliding"])
def test_encircled_on_hand_built_configurations(case):
    bend, r_tar, shift = {"wrapped": (0.6, 0.12, 0.0), "half_wrap": (0.3, 0.12, 0.0),
                          "off_plane": (0.6, 0.12, 0.1), "off_slab": (0.6, 0.12, 0.3),
                          "colliding": (0.6, 0.19, 0.0)}[case]
    robot = Robot()
    r_in = 0.065 / np.tan(bend / 2)
    t = Target(jnp.array([r_in, shift, 0.39]), jnp.array([0.0, 1.0, 0.0]), jnp.array(r_tar),
               jnp.array(0.5))
    kin = kinematics.forward(robot, _curl(bend))
    clear = float(metrics.clearance(robot, kin, t))
    self_c = float(contact.self_clearance(robot, kin))
    side = metrics.sideways(robot, kin, t, 3)
    encircled = bool(metrics.encircled(clear, self_c, side.blocked))
    # the polygon sweeps 9 joints x bend around its centre (half links at both ends)
    np.testing.assert_allclose(float(metrics.enveloping_angle(robot, kin, t, 3)), 9 * bend,
                               atol=1e-9)
    assert self_c > 0
    if case in ("wrapped", "off_plane"):
        # in the target's plane or 0.1 m off it, the polygon's edges are r_in from the
        # axis: the tubes clear the side by r_in - r_tar - r_CR, and the ends of the
        # chain close the loop (the opening between the first and last tube)
        np.testing.assert_allclose(clear, r_in - r_tar - 0.035, atol=1e-9)
        assert encircled and bool(side.blocked) and float(side.opening) < 2 * r_tar
        assert bool(metrics.axial_escape(robot, kin, t))  # one wrap: it slides out
    elif case == "half_wrap":
        assert clear > 0 and not encircled and not bool(side.blocked)
    elif case == "off_slab":  # the wrap lies beyond the end face: nothing blocks it
        assert not bool(side.in_slab) and not encircled
    else:
        assert clear < 0 and not encircled
