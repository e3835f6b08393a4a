"""Sideways and axial escape of the target from the arm (``jaxcr.enclosure``): analytic
rings, C-shapes and spirals, a brute-force configuration-space flood-fill oracle,
rigid-motion invariance, jit/vmap and float32, and the axial test."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from scipy import ndimage

from jaxcr import contact, enclosure, kinematics, scenarios
from jaxcr.robot import Robot
from jaxcr.target import Target

R_CR = 0.035
R_TAR = 0.12
R = R_TAR + R_CR
LENGTH = 0.5
AXIS = np.array([0.0, 0.0, 1.0])


def target(centre=(0.0, 0.0, 0.0), axis=AXIS, r=R_TAR, length=LENGTH, dtype=np.float64):
    return Target(jnp.asarray(centre, dtype), jnp.asarray(axis, dtype),
                  jnp.asarray(r, dtype), jnp.asarray(length, dtype))


def frame(axis):
    """A right-handed orthonormal ``(u, v)`` of the plane normal to ``axis`` (ours,
    independent of ``enclosure.plane_basis``)."""
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    helper = np.eye(3)[np.argmin(np.abs(axis))]
    u = helper - axis * (helper @ axis)
    u /= np.linalg.norm(u)
    return u, np.cross(axis, u)


def lift(xy, axial=0.0, centre=(0.0, 0.0, 0.0), axis=AXIS):
    """``(N, 3)`` points with cross-section coordinates ``xy (N, 2)`` (counter-clockwise
    about ``+axis``) and axial coordinates ``axial``."""
    u, v = frame(axis)
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    xy = np.asarray(xy, float)
    return (np.asarray(centre, float) + xy[:, :1] * u + xy[:, 1:] * v
            + np.asarray(axial, float).reshape(-1, 1) * axis)


def ring(gap, n=12, rho=R + 0.01):
    """A regular arc of ``n`` links on the circle of radius ``rho``, open by ``gap`` rad."""
    phi = gap / 2 + np.arange(n + 1) * (2 * math.pi - gap) / n
    return rho * np.stack([np.cos(phi), np.sin(phi)], -1)


def spiral(turns=2.0, n=40, rho0=R + 0.015, pitch=0.01):
    phi = np.linspace(0.0, 2 * math.pi * turns, n + 1)
    rho = rho0 + pitch * phi / (2 * math.pi)
    return rho[:, None] * np.stack([np.cos(phi), np.sin(phi)], -1)


_jit_side = jax.jit(enclosure.sideways)
_jit_escape = jax.jit(enclosure.axial_escape)


def side(xy, tg=None, r_cr=R_CR):
    return _jit_side(jnp.asarray(lift(xy)), tg or target(), r_cr)


# ------------------------------------------------------------------------ analytic shapes


@pytest.mark.parametrize("gap", np.deg2rad([60.0, 100.0, 130.0, 140.0, 150.0]))
def test_ring_opening_is_the_chord_minus_the_tubes(gap):
    xy = ring(gap)
    out = side(xy)
    chord = np.linalg.norm(xy[0] - xy[-1])
    assert abs(float(out.opening) - (chord - 2 * R_CR)) < 1e-9
    assert int(out.winding) == 1 and bool(out.in_slab)
    assert bool(out.blocked) == (chord - 2 * R_CR < 2 * R_TAR)
    # the target's radius moves the threshold, not the opening: blocked flips exactly there
    for eps, want in ((1e-9, True), (-1e-9, False)):
        out2 = side(xy, target(r=float(out.opening) / 2 + eps))
        assert float(out2.opening) == float(out.opening) and bool(out2.blocked) == want


def test_ring_blocked_flips_at_the_critical_gap():
    rho = R + 0.01
    critical = 2 * math.asin(R / rho)  # chord 2 rho sin(gap / 2) = 2 R: opening = 2 r_tar
    for eps, want in ((1e-7, False), (-1e-7, True)):
        out = side(ring(critical + eps, rho=rho))
        assert abs(float(out.opening) - 2 * R_TAR) < 1e-6 and bool(out.blocked) == want


def test_closed_ring_is_blocked_with_zero_opening_and_mirror_winds_backwards():
    xy = ring(0.0)
    out = side(xy)
    assert bool(out.blocked) and abs(float(out.opening) + 2 * R_CR) < 1e-9
    mirror = side(xy * np.array([1.0, -1.0]))
    assert int(out.winding) == 1 and int(mirror.winding) == -1


def test_c_shape_under_half_a_turn_does_not_wind():
    phi = np.linspace(0.0, np.deg2rad(150.0), 11)
    out = side((R + 0.01) * np.stack([np.cos(phi), np.sin(phi)], -1))
    assert np.isinf(float(out.opening)) and int(out.winding) == 0 and not bool(out.blocked)


def test_double_spiral_is_blocked_and_winds_consistently():
    xy = spiral()
    out = side(xy)
    assert bool(out.blocked) and int(out.winding) in (1, 2)
    # reversing the chain or mirroring the plane reverses every cycle; both: unchanged
    rev, mir = side(xy[::-1]), side(xy * np.array([1.0, -1.0]))
    both = side(xy[::-1] * np.array([1.0, -1.0]))
    for o, w in ((rev, -1), (mir, -1), (both, 1)):
        assert int(o.winding) == w * int(out.winding)
        assert abs(float(o.opening) - float(out.opening)) < 1e-12
    # widely spaced turns: only the closing shortcut across two turns matters
    wide = side(spiral(pitch=0.35, n=60))
    assert not bool(wide.blocked) and abs(int(wide.winding)) in (1, 2)


def test_out_of_slab_is_never_blocked():
    lifted = lift(ring(0.0), axial=np.linspace(-0.1, 0.3, 13))  # tip past the face 0.25
    out = _jit_side(jnp.asarray(lifted), target(), R_CR)
    assert not bool(out.in_slab) and not bool(out.blocked) and float(out.opening) < 0


def test_fewer_than_three_links_cannot_wind():
    out = side(ring(0.5, n=2))
    assert np.isinf(float(out.opening)) and not bool(out.blocked)


# ------------------------------------------------------------------------ the oracle


def flood_blocked(xy, radii, h):
    """Brute force, per radius of ``radii``: the disk's centre is free where it is
    ``>= radius`` from every segment of ``xy`` on a grid of pitch ``h`` with the origin
    a cell centre; blocked iff the free cells 4-connected to the origin's do not reach
    the border."""
    k = int(np.ceil((np.abs(xy).max() + max(radii) + 3 * h) / h))
    g = np.arange(-k, k + 1) * h
    px, py = np.meshgrid(g, g, indexing="ij")
    pts = np.stack([px.ravel(), py.ravel()], -1)
    dist = np.full(len(pts), np.inf)
    for a, b in zip(xy[:-1], xy[1:]):
        d = b - a
        t = np.clip((pts - a) @ d / max(d @ d, 1e-30), 0.0, 1.0)
        dist = np.minimum(dist, np.linalg.norm(a + t[:, None] * d - pts, axis=1))
    out = []
    for radius in radii:
        labels, _ = ndimage.label((dist >= radius).reshape(px.shape))
        mine = labels[k, k]
        assert mine > 0
        border = np.concatenate([labels[0], labels[-1], labels[:, 0], labels[:, -1]])
        out.append(not np.any(border == mine))
    return out


def origin_distance(xy):
    a, d = xy[:-1], np.diff(xy, axis=0)
    t = np.clip(-np.sum(a * d, 1) / np.maximum(np.sum(d * d, 1), 1e-30), 0.0, 1.0)
    return np.linalg.norm(a + t[:, None] * d, axis=1).min()


def test_blocked_agrees_with_a_configuration_space_flood_fill():
    rng = np.random.default_rng(7)
    h, n_links, n_cases = 0.004, 12, 160
    cases = []
    while len(cases) < n_cases:
        sweep = rng.uniform(0.8 * math.pi, 2.6 * math.pi)
        steps = sweep / n_links + rng.normal(0.0, 0.2, n_links)
        phi = rng.uniform(0, 2 * math.pi) + np.concatenate([[0.0], np.cumsum(steps)])
        rho = rng.uniform(R + 0.03, R + 0.12) + rng.uniform(-0.1, 0.1) * phi / (2 * math.pi)
        rho = np.maximum(rho + rng.normal(0.0, 0.02, n_links + 1), 0.05)
        xy = rho[:, None] * np.stack([np.cos(phi), np.sin(phi)], -1)
        if origin_distance(xy) > R + 3 * h:  # the target does not touch the links
            cases.append(xy)
    xy = np.stack(cases)
    # a random placement per case: centre, axis, in-plane frame, axial coordinates
    centres = rng.uniform(-1.0, 1.0, (n_cases, 3))
    axes = rng.normal(size=(n_cases, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    chains = np.stack([lift(x, rng.uniform(-0.2, 0.2, n_links + 1), c, a)
                       for x, c, a in zip(xy, centres, axes)])
    tgs = Target(jnp.asarray(centres), jnp.asarray(axes), jnp.full(n_cases, R_TAR),
                 jnp.full(n_cases, LENGTH))
    out = jax.jit(jax.vmap(enclosure.sideways, in_axes=(0, 0, None)))(
        jnp.asarray(chains), tgs, R_CR)
    assert bool(jnp.all(out.in_slab))
    direct = _jit_side(jnp.asarray(chains), tgs, R_CR)  # leading axes, no vmap
    np.testing.assert_array_equal(direct.opening, out.opening)
    np.testing.assert_array_equal(direct.blocked, out.blocked)
    compared = ambiguous = 0
    for x, blocked, opening in zip(xy, np.asarray(out.blocked), np.asarray(out.opening)):
        # the truth is monotone in the radius; grid errors are under h: both margins
        # agreeing settles the case, otherwise the threshold is within 2 h of R
        lo, hi = flood_blocked(x, (R - 2 * h, R + 2 * h), h)
        if lo == hi:
            assert blocked == lo, (x, opening)
            compared += 1
        else:
            assert lo is False and hi is True
            assert abs(opening - 2 * R_TAR) < 6 * h
            ambiguous += 1
    n_blocked = int(np.sum(np.asarray(out.blocked)))
    print(f"flood-fill oracle: {compared} compared, {ambiguous} near the threshold, "
          f"{n_blocked} blocked")
    assert compared >= 0.9 * n_cases and 0.2 * n_cases < n_blocked < 0.8 * n_cases


# ------------------------------------------------------------------------ invariance, jit, dtype


@settings(max_examples=25, deadline=None)
@given(st.lists(st.floats(-1.0, 1.0), min_size=4, max_size=4),
       st.lists(st.floats(-2.0, 2.0), min_size=3, max_size=3),
       st.sampled_from([0, 1, 2]))
def test_rigid_motion_leaves_the_opening_unchanged(quat, shift, which):
    q = np.asarray(quat) + np.array([1e-3, 0.0, 0.0, 0.0])
    w, x, y, z = q / np.linalg.norm(q)
    rot = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                    [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                    [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
    xy = [ring(np.deg2rad(120.0)), spiral(), ring(np.deg2rad(30.0))][which]
    pts = lift(xy, np.linspace(-0.1, 0.1, len(xy)))
    tg0, axis0 = target(centre=(0.1, -0.2, 0.3)), AXIS
    pts = pts + np.array([0.1, -0.2, 0.3])
    base = _jit_side(jnp.asarray(pts), tg0, R_CR)
    moved = _jit_side(jnp.asarray(pts @ rot.T + shift),
                      target(centre=rot @ np.array([0.1, -0.2, 0.3]) + shift,
                             axis=rot @ axis0), R_CR)
    assert abs(float(moved.opening) - float(base.opening)) < 1e-9
    assert int(moved.winding) == int(base.winding)
    assert bool(moved.blocked) == bool(base.blocked)


def test_jit_vmap_and_float32_match_float64():
    gaps = np.deg2rad([20.0, 90.0, 135.0, 150.0, 175.0])
    chains = np.stack([lift(ring(g)) for g in gaps])
    f = jax.jit(jax.vmap(enclosure.sideways, in_axes=(0, None, None)))
    out64 = f(jnp.asarray(chains), target(), R_CR)
    singles = [side(ring(g)) for g in gaps]
    np.testing.assert_allclose(out64.opening, [float(o.opening) for o in singles], atol=1e-12)
    np.testing.assert_array_equal(out64.blocked, [bool(o.blocked) for o in singles])
    out32 = f(jnp.asarray(chains, jnp.float32), target(dtype=np.float32), np.float32(R_CR))
    assert out32.opening.dtype == jnp.float32 and out32.winding.dtype == jnp.int32
    np.testing.assert_allclose(out32.opening, out64.opening, atol=2e-6)
    np.testing.assert_array_equal(out32.blocked, out64.blocked)
    np.testing.assert_array_equal(out32.winding, out64.winding)
    esc = jax.jit(jax.vmap(enclosure.axial_escape, in_axes=(0, None, None)))
    assert esc(jnp.asarray(chains, jnp.float32), target(dtype=np.float32), R_CR).all()


def test_robot_backbone_runs_through():
    robot = Robot()
    kin = kinematics.forward(robot, jnp.asarray(scenarios.C0_SPATIAL))
    v = contact.backbone(robot, kin)
    tg = target(centre=(0.3, 0.0, 0.4), axis=(0.0, 1.0, 0.0))
    out = jax.jit(enclosure.sideways)(v[4:], tg, robot.r_cr)
    assert out.opening.shape == () and out.blocked.dtype == jnp.bool_
    assert bool(_jit_escape(v, tg, robot.r_cr))


# ------------------------------------------------------------------------ axial escape


def staple(offset=0.0, plus=True, minus=True, beyond=0.1, width=0.3):
    """Links in the plane spanned by ``u`` and the axis, ``offset`` along ``v``: across
    the axis line ``beyond`` past the + face (``plus``), down the side at ``width``,
    across past the - face (``minus``)."""
    u, v = frame(AXIS)
    top, bottom = LENGTH / 2 + beyond, -LENGTH / 2 - beyond
    pts = [(-width, top), (width, top)] if plus else [(width, top)]
    pts += [(width, 0.0), (width, bottom)]
    pts += [(-width, bottom)] if minus else []
    return jnp.asarray([x * u + a * AXIS + offset * v for x, a in pts])


def test_a_wrap_of_the_middle_escapes_axially():
    for xy in (ring(0.0), spiral(), ring(np.deg2rad(120.0))):
        assert bool(_jit_escape(jnp.asarray(lift(xy)), target(), R_CR))


def test_links_across_both_end_faces_block_the_axial_slide():
    assert not bool(_jit_escape(staple(), target(), R_CR))
    assert bool(_jit_escape(staple(plus=False), target(), R_CR))
    assert bool(_jit_escape(staple(minus=False), target(), R_CR))
    # a link passing beside the face's extension blocks iff it comes within r_tar + r_cr
    for eps, escapes in ((1e-6, False), (-1e-6, True)):
        assert bool(_jit_escape(staple(offset=R - eps), target(), R_CR)) == escapes
    # rigid motion of both: unchanged
    rot = np.linalg.qr(np.random.default_rng(3).normal(size=(3, 3)))[0]
    rot *= np.sign(np.linalg.det(rot))
    moved = target(centre=(0.4, 0.1, -0.2), axis=rot @ AXIS)
    pts = np.asarray(staple()) @ rot.T + np.array([0.4, 0.1, -0.2])
    assert not bool(_jit_escape(jnp.asarray(pts), moved, R_CR))
