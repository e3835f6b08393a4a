"""The free-floating servicer (jaxcr.servicer) against an independent rigid-body model.

The oracle is MuJoCo: an MJCF model built here from the robot's numbers (link lengths,
segments, ``r_CR``) and the servicer's (density, wall, mass ratio, base size) alone --
a free-joint cube base and a chain of tube links, each Hooke joint two hinges (x, then
the once-turned y) -- never from ``servicer.bodies``. Its forward kinematics is checked
against ``kinematics.forward`` to 1e-12 before its masses, centre of mass and momenta
are compared with ``servicer`` (1e-9 relative). Then the base's pose integration
(``advance``), the rotation helpers (against scipy) and ``view``.
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from jaxcr import kinematics
from jaxcr import servicer as sv
from jaxcr import target as tg
from jaxcr.robot import Robot

try:
    import mujoco
except ImportError:  # pragma: no cover - the test extra installs it
    mujoco = None

needs_mujoco = pytest.mark.skipif(mujoco is None, reason="mujoco is not installed")

ROBOT = Robot()
DEFAULT = sv.Servicer.make()
# titanium, a thick wall, a light and small base: every mass-model number off its default
OTHER = sv.Servicer.make(density=4430.0, wall=0.008, mass_ratio=5.0, base_size=0.6)
# a different chain: 3 segments of 2 joints, thinner links
SMALL = Robot(link_lengths=(0.05, 0.1, 0.07), n_segments=3, r_cr=0.02, key_points_per_segment=11)

# robot static, the servicer's numbers leaves (traced): one compilation per robot each
# (the kinematic chain is unrolled, so these take seconds to compile: few of them)
_base_twist = jax.jit(sv.base_twist, static_argnums=0)
_centre_of_mass = jax.jit(sv.centre_of_mass, static_argnums=0)
# momentum for a batch of (qdot, v, w) at one q
_momenta = jax.jit(jax.vmap(sv.momentum, in_axes=(None, None, None, 0, 0, 0)), static_argnums=0)


def _at(robot, servicer, q, qdot, v, w):
    """``momentum`` (numpy) for joint rates and a base twist, for the same rates with the
    base still, and for the base alone: ``{"given", "still", "base"}: (P, L)``."""
    z, z3 = np.zeros_like(qdot), np.zeros(3)
    p, ang = _momenta(robot, servicer, jnp.asarray(q), jnp.asarray([qdot, qdot, z]),
                      jnp.asarray([v, z3, v]), jnp.asarray([w, z3, w]))
    p, ang = np.asarray(p), np.asarray(ang)
    return {k: (p[i], ang[i]) for i, k in enumerate(("given", "still", "base"))}


def _twist(robot, servicer, q, qdot):
    return tuple(np.asarray(x) for x in _base_twist(robot, servicer, jnp.asarray(q),
                                                     jnp.asarray(qdot)))


def _np(x):
    return np.asarray(x, dtype=np.float64)


# ------------------------------------------------------------------ the MuJoCo oracle


def _tube(density, wall, r, h):
    """(mass, (Ixx, Iyy, Izz) about the centre) of a tube of outer radius r, length h."""
    ri = max(r - wall, 0.0)
    s2 = r * r + ri * ri
    m = density * np.pi * (r * r - ri * ri) * h
    it = m * (3 * s2 + h * h) / 12
    return m, (it, it, m * s2 / 2)


def _mjcf(robot: Robot, density, wall, mass_ratio, base_size) -> str:
    """The servicer as MJCF, from the numbers only: body 1 the base (a free joint; its
    frame the mount frame, a uniform cube below it), bodies 2.. the links base to tip.
    A link's frame is its proximal end, its axis z; a link after a joint carries the
    joint as two hinges about x then y (MuJoCo post-multiplies a body's joints in
    order: ``R_parent Rx(qx) Ry(qy)``). A segment's first link is welded to the
    previous segment's last (no joint)."""
    f = lambda *x: " ".join(repr(float(v)) for v in x)  # noqa: E731
    h = [float(x) for x in robot.link_lengths]
    lengths = h * robot.n_segments
    tubes = [_tube(density, wall, robot.r_cr, hl) for hl in lengths]
    m_base = mass_ratio * sum(m for m, _ in tubes)
    i_base = m_base * base_size ** 2 / 6
    xml = ['<mujoco model="servicer">', '<compiler angle="radian"/>',
           '<option gravity="0 0 0"/>', "<worldbody>", '<body name="base">',
           '<freejoint name="free"/>',
           f'<inertial pos="{f(0, 0, -base_size / 2)}" mass="{f(m_base)}" '
           f'diaginertia="{f(i_base, i_base, i_base)}"/>']
    before = 0.0
    for l, (hl, (m, inertia)) in enumerate(zip(lengths, tubes)):
        xml.append(f'<body name="link{l}" pos="{f(0, 0, before)}">')
        if l % len(h):
            xml.append(f'<joint name="x{l}" type="hinge" axis="1 0 0"/>'
                       f'<joint name="y{l}" type="hinge" axis="0 1 0"/>')
        xml.append(f'<inertial pos="{f(0, 0, hl / 2)}" mass="{f(m)}" '
                   f'diaginertia="{f(*inertia)}"/>')
        before = hl
    xml += ["</body>"] * len(lengths) + ["</body>", "</worldbody>", "</mujoco>"]
    return "\n".join(xml)


class Oracle:
    """A MuJoCo model of ``robot`` on a base of ``servicer``'s numbers."""

    def __init__(self, robot: Robot, servicer: sv.Servicer):
        self.robot = robot
        numbers = [float(getattr(servicer, k)) for k in ("density", "wall", "mass_ratio",
                                                         "base_size")]
        self.model = mujoco.MjModel.from_xml_string(_mjcf(robot, *numbers))
        self.data = mujoco.MjData(self.model)
        n_hinges = 2 * robot.n_joints
        assert self.model.nq == 7 + n_hinges and self.model.nv == 6 + n_hinges
        assert self.model.nbody == 2 + robot.n_segments * len(robot.link_lengths)

    def _hinges(self, q):
        """The coupled q (2S,) as one angle per hinge (each segment's pair per joint)."""
        s, j = self.robot.n_segments, self.robot.joints_per_segment
        return np.repeat(_np(q).reshape(s, 1, 2), j, axis=1).reshape(-1)

    def set(self, q, qdot=None, rotation=np.eye(3), position=np.zeros(3),
            v_world=np.zeros(3), w_body=np.zeros(3)):
        """Base pose and free-joint velocity (MuJoCo's convention), joints; forward."""
        d = self.data
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, np.ascontiguousarray(rotation, float).reshape(-1))
        d.qpos[:] = np.concatenate([position, quat, self._hinges(q)])
        qdot = np.zeros_like(_np(q)) if qdot is None else qdot
        d.qvel[:] = np.concatenate([v_world, w_body, self._hinges(qdot)])
        mujoco.mj_forward(self.model, d)
        mujoco.mj_subtreeVel(self.model, d)
        return self

    @property
    def mass(self):
        return float(self.model.body_subtreemass[1])

    def momentum(self):
        """(P, L) world frame: total linear momentum, angular momentum about the CoM."""
        return self.mass * self.data.subtree_linvel[1].copy(), self.data.subtree_angmom[1].copy()

    def link(self, l):
        """(rotation, origin) of link l, world frame."""
        b = 2 + l
        return self.data.xmat[b].reshape(3, 3).copy(), self.data.xpos[b].copy()


def _oracle(robot, servicer, _cache={}):
    key = (robot, tuple(float(x) for x in jax.tree_util.tree_leaves(servicer)))
    if key not in _cache:
        _cache[key] = Oracle(robot, servicer)
    return _cache[key]


def _random_rotation(rng):
    return Rotation.random(random_state=rng).as_matrix()


def _configurations(robot, seed):
    """Random q: uniform, near the joint limits (signs random), and zero."""
    rng = np.random.default_rng(seed)
    n = robot.n_q
    near = robot.q_max * (1 - 1e-3) * rng.choice([-1.0, 1.0], n)
    return [rng.uniform(-robot.q_max, robot.q_max, n), near, np.zeros(n)]


# the small robot costs its own compilations (seconds): slow
CASES = [pytest.param(ROBOT, DEFAULT, id="default"), pytest.param(ROBOT, OTHER, id="other"),
         pytest.param(SMALL, OTHER, id="small-robot", marks=pytest.mark.slow)]


@needs_mujoco
@pytest.mark.parametrize("robot", [ROBOT, pytest.param(SMALL, marks=pytest.mark.slow)],
                         ids=["default", "small-robot"])
def test_mujoco_model_matches_forward_kinematics(robot):
    """The oracle's chain is the package's: segment ends and key points, at random q and
    a random base pose, to 1e-12."""
    oracle = _oracle(robot, DEFAULT)
    rng = np.random.default_rng(1)
    n_links = len(robot.link_lengths)
    link_of, offset = robot.key_point_layout()
    qs = np.stack(_configurations(robot, 2))
    kin = kinematics.forward(robot, jnp.asarray(qs))  # one batched call
    for q, ends, key_points in zip(qs, _np(kin.segment_ends), _np(kin.key_points)):
        rot, pos = _random_rotation(rng), rng.normal(size=3)
        oracle.set(q, rotation=rot, position=pos)
        for j in range(robot.n_segments):
            r, o = oracle.link((j + 1) * n_links - 1)
            end = o + robot.link_lengths[-1] * r[:, 2]
            np.testing.assert_allclose(end, rot @ ends[j, :3, 3] + pos, rtol=0, atol=1e-12)
            np.testing.assert_allclose(r, rot @ ends[j, :3, :3], rtol=0, atol=1e-12)
        frames = [oracle.link(l) for l in link_of]
        points = np.stack([o + s * r[:, 2] for (r, o), s in zip(frames, offset)])
        np.testing.assert_allclose(points, key_points @ rot.T + pos, rtol=0, atol=1e-12)


@needs_mujoco
def test_mujoco_free_joint_and_momentum_conventions():
    """What the comparisons below assume of MuJoCo, checked in MuJoCo itself: a free
    joint's qvel[0:3] is the body frame origin's velocity in the world frame and
    qvel[3:6] its angular velocity in the body frame (``mj_objectVelocity`` of the body
    frame, and ``mj_integratePos``); ``subtree_angmom`` is about the subtree's CoM in
    world axes (the sum over bodies of ``m (x - c) x v + R I R^T w``)."""
    oracle = _oracle(ROBOT, OTHER)
    model, data = oracle.model, oracle.data
    rng = np.random.default_rng(3)
    q, qdot = rng.uniform(-1, 1, 8), rng.normal(size=8)
    rot, pos = _random_rotation(rng), rng.normal(size=3)
    v, w = rng.normal(size=3), rng.normal(size=3)
    oracle.set(q, qdot, rot, pos, v, w)
    res = np.zeros(6)
    mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_XBODY, 1, res, 0)
    np.testing.assert_allclose(res[3:], v, rtol=0, atol=1e-12)
    np.testing.assert_allclose(res[:3], rot @ w, rtol=0, atol=1e-12)
    qpos, dt = data.qpos.copy(), 1e-3
    mujoco.mj_integratePos(model, qpos, data.qvel, dt)
    np.testing.assert_allclose(qpos[:3], pos + dt * v, rtol=0, atol=1e-14)
    turned = np.zeros(9)
    mujoco.mju_quat2Mat(turned, qpos[3:7])
    np.testing.assert_allclose(turned.reshape(3, 3),
                               rot @ Rotation.from_rotvec(dt * w).as_matrix(), atol=1e-13)
    # angular momentum about the subtree CoM, world axes, from each body's velocity
    c = data.subtree_com[1]
    total = np.zeros(3)
    for b in range(1, model.nbody):
        mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_BODY, b, res, 0)
        r = data.ximat[b].reshape(3, 3)
        spin = r @ (model.body_inertia[b] * (r.T @ res[:3]))
        total += model.body_mass[b] * np.cross(data.xipos[b] - c, res[3:]) + spin
    np.testing.assert_allclose(data.subtree_angmom[1], total, rtol=1e-12,
                               atol=1e-12 * np.linalg.norm(total))


@needs_mujoco
@pytest.mark.parametrize("robot,servicer", CASES)
def test_mass_and_centre_of_mass_agree_with_mujoco(robot, servicer):
    oracle = _oracle(robot, servicer)
    arm = float(sv.arm_mass(robot, servicer))
    np.testing.assert_allclose(oracle.mass, arm * (1 + float(servicer.mass_ratio)), rtol=1e-13)
    np.testing.assert_allclose(oracle.model.body_mass[1], arm * float(servicer.mass_ratio),
                               rtol=1e-13)
    rng = np.random.default_rng(4)
    for q in _configurations(robot, 5):
        rot, pos = _random_rotation(rng), rng.normal(size=3)
        oracle.set(q, rotation=rot, position=pos)
        c = rot @ _np(_centre_of_mass(robot, servicer, jnp.asarray(q))) + pos
        np.testing.assert_allclose(oracle.data.subtree_com[1], c, rtol=0, atol=1e-13)


def _rel(a, b):
    """|a - b| / |b|."""
    return np.linalg.norm(np.asarray(a) - np.asarray(b)) / np.linalg.norm(b)


@needs_mujoco
@pytest.mark.parametrize("robot,servicer", CASES)
def test_momentum_agrees_with_mujoco_for_any_base_twist(robot, servicer):
    """``momentum`` for joint rates and an arbitrary base twist is MuJoCo's (mount-frame
    results turned into the world by the base's rotation), to 1e-9 relative; so are the
    joints' share (base still) and the base's (joints still)."""
    oracle = _oracle(robot, servicer)
    rng = np.random.default_rng(6)
    for q in _configurations(robot, 7):
        qdot = rng.normal(size=robot.n_q)
        v, w = rng.normal(size=3) * 0.1, rng.normal(size=3) * 0.3
        rot, pos = _random_rotation(rng), rng.normal(size=3)
        ours = _at(robot, servicer, q, qdot, v, w)
        for key, qd, vv, ww in [("given", qdot, v, w), ("still", qdot, 0 * v, 0 * w),
                                ("base", 0 * qdot, v, w)]:
            p_mj, ang_mj = oracle.set(q, qd, rot, pos, rot @ vv, ww).momentum()
            p, ang = ours[key]
            assert _rel(rot @ p, p_mj) < 1e-9, (key, rot @ p, p_mj)
            assert _rel(rot @ ang, ang_mj) < 1e-9, (key, rot @ ang, ang_mj)


@needs_mujoco
@pytest.mark.parametrize("robot,servicer", CASES)
def test_base_twist_zeroes_mujoco_momentum(robot, servicer):
    """MuJoCo, given ``base_twist``'s twist with the joint rates, finds zero linear and
    angular momentum, to 1e-9 of what the same rates give with the base held still."""
    oracle = _oracle(robot, servicer)
    rng = np.random.default_rng(8)
    for q in _configurations(robot, 9):
        qdot = rng.normal(size=robot.n_q)
        rot, pos = _random_rotation(rng), rng.normal(size=3)
        p_still, ang_still = oracle.set(q, qdot, rot, pos).momentum()
        v, w = _twist(robot, servicer, q, qdot)
        p, ang = oracle.set(q, qdot, rot, pos, rot @ v, w).momentum()
        assert np.linalg.norm(p) < 1e-9 * np.linalg.norm(p_still), (p, p_still)
        assert np.linalg.norm(ang) < 1e-9 * np.linalg.norm(ang_still), (ang, ang_still)
        # the base does move: the zeroing is not trivial
        assert np.linalg.norm(w) > 1e-3 and np.linalg.norm(v) > 1e-4


# ------------------------------------------------------------------------- advance


# one compilation per substep count (the substeps a scan; each compilation of the
# unrolled chain inside takes ~20 s on a loaded core): 4 in the fast tests
_advance = jax.jit(sv.advance, static_argnums=(0, 5))


def _pose(rng):
    return sv.Pose(jnp.asarray(_random_rotation(rng)), jnp.asarray(rng.normal(size=3)))


def _angle_between(a, b):
    """The angle (rad) of the rotation from a to b (scipy)."""
    return float(Rotation.from_matrix(np.asarray(a).T @ np.asarray(b)).magnitude())


def _midpoint(servicer, pose, q, q_next, n):
    """The documented scheme, written out here (scipy's exponential, the compiled
    ``base_twist``): ``R <- R exp(w(q_mid, dq) / n)``, then ``p = C - R c(q_next)``."""
    q, q_next = np.asarray(q), np.asarray(q_next)
    dq, rot = q_next - q, np.asarray(pose.rotation)
    for k in range(n):
        _, w = _twist(ROBOT, servicer, q + (k + 0.5) / n * dq, dq)
        rot = rot @ Rotation.from_rotvec(w / n).as_matrix()
    com = lambda x: np.asarray(_centre_of_mass(ROBOT, servicer, jnp.asarray(x)))  # noqa: E731
    fixed = np.asarray(pose.position) + np.asarray(pose.rotation) @ com(q)
    return rot, fixed - rot @ com(q_next)


@pytest.mark.parametrize("servicer", [DEFAULT, OTHER], ids=["default", "other"])
def test_advance_is_the_midpoint_rule_and_keeps_the_centre_of_mass_still(servicer):
    rng = np.random.default_rng(10)
    pose = _pose(rng)
    q = jnp.asarray(rng.uniform(-1, 1, 8))
    q_next = jnp.asarray(rng.uniform(-1, 1, 8))
    moved = _advance(ROBOT, servicer, pose, q, q_next, 4)
    c0 = sv.to_inertial(pose, _centre_of_mass(ROBOT, servicer, q))
    c1 = sv.to_inertial(moved, _centre_of_mass(ROBOT, servicer, q_next))
    np.testing.assert_allclose(c1, c0, rtol=0, atol=1e-12)
    np.testing.assert_allclose(moved.rotation.T @ moved.rotation, np.eye(3), atol=1e-13)
    rot, pos = _midpoint(servicer, pose, q, q_next, 4)
    np.testing.assert_allclose(moved.rotation, rot, rtol=0, atol=1e-12)
    np.testing.assert_allclose(moved.position, pos, rtol=0, atol=1e-12)
    # against a fine integration: the base turns, and 4 substeps are second order
    fine, _ = _midpoint(servicer, pose, q, q_next, 256)
    coarse, _ = _midpoint(servicer, pose, q, q_next, 1)
    assert _angle_between(pose.rotation, fine) > 1e-3
    err1, err4 = _angle_between(coarse, fine), _angle_between(moved.rotation, fine)
    assert err4 < err1 / 8, (err1, err4)


@pytest.mark.slow
def test_advance_converges_with_substeps():
    """``advance`` itself at 1, 4 and 64 substeps (two more compilations: slow)."""
    rng = np.random.default_rng(10)
    pose = _pose(rng)
    q = jnp.asarray(rng.uniform(-1, 1, 8))
    q_next = jnp.asarray(rng.uniform(-1, 1, 8))
    moved = {n: _advance(ROBOT, OTHER, pose, q, q_next, n) for n in (1, 4, 64)}
    c0 = sv.to_inertial(pose, _centre_of_mass(ROBOT, OTHER, q))
    for m in moved.values():
        c1 = sv.to_inertial(m, _centre_of_mass(ROBOT, OTHER, q_next))
        np.testing.assert_allclose(c1, c0, rtol=0, atol=1e-12)
    err1 = _angle_between(moved[1].rotation, moved[64].rotation)
    err4 = _angle_between(moved[4].rotation, moved[64].rotation)
    assert err4 < err1 / 8, (err1, err4)


def test_advance_zero_move_and_reversed_path_return_the_base():
    rng = np.random.default_rng(11)
    pose = _pose(rng)
    q = jnp.asarray(rng.uniform(-1, 1, 8))
    still = _advance(ROBOT, OTHER, pose, q, q, 4)
    np.testing.assert_array_equal(still.rotation, pose.rotation)
    np.testing.assert_allclose(still.position, pose.position, rtol=0, atol=1e-15)
    # the same straight line back: the midpoints are revisited in reverse with negated
    # rates, so the base comes back up to rounding
    q_next = jnp.asarray(rng.uniform(-1, 1, 8))
    there = _advance(ROBOT, OTHER, pose, q, q_next, 4)
    back = _advance(ROBOT, OTHER, there, q_next, q, 4)
    assert _angle_between(pose.rotation, there.rotation) > 1e-3
    assert _angle_between(pose.rotation, back.rotation) < 1e-12
    np.testing.assert_allclose(back.position, pose.position, rtol=0, atol=1e-12)


def test_advance_closed_loop_turns_the_base_to_second_order():
    """A closed joint loop (a triangle of size eps) leaves the base turned (the
    zero-momentum constraint is not integrable), by an angle ~ eps^2: halving eps quarters
    it."""
    rng = np.random.default_rng(12)
    q0 = rng.uniform(-0.8, 0.8, 8)
    a, b = rng.normal(size=8), rng.normal(size=8)
    angles = []
    for eps in (0.1, 0.05):
        corners = [q0, q0 + eps * a, q0 + eps * b, q0]
        pose = sv.Pose.identity()
        for x, y in zip(corners[:-1], corners[1:]):
            pose = _advance(ROBOT, DEFAULT, pose, jnp.asarray(x), jnp.asarray(y), 4)
        angles.append(_angle_between(np.eye(3), pose.rotation))
    assert angles[1] > 1e-6
    assert 3.5 < angles[0] / angles[1] < 4.5, angles


# ----------------------------------------------------------------- rotation helpers


def _rotvecs():
    """Rotation vectors with angles across [0, pi], including near 0 and near pi."""
    rng = np.random.default_rng(13)
    axes = rng.normal(size=(14, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    angles = np.array([0.0, 1e-12, 1e-8, 1e-4, 0.3, 1.0, 2.0, 3.0, np.pi - 1e-3,
                       np.pi - 1e-6, np.pi - 1e-9, np.pi, 2.5, 0.7])
    return axes * angles[:, None]


_quaternions = jax.jit(jax.vmap(sv.quaternion))


def test_quaternion_agrees_with_scipy():
    rotvecs = _rotvecs()
    extra = Rotation.random(20, random_state=14)
    rotations = np.concatenate([Rotation.from_rotvec(rotvecs).as_matrix(), extra.as_matrix(),
                                np.eye(3)[None], np.diag([1.0, -1, -1])[None],
                                np.diag([-1.0, 1, -1])[None], np.diag([-1.0, -1, 1])[None]])
    quat = np.asarray(_quaternions(jnp.asarray(rotations)))
    ref = Rotation.from_matrix(rotations).as_quat(canonical=True, scalar_first=True)
    assert np.all(quat[:, 0] >= 0)
    np.testing.assert_allclose(np.linalg.norm(quat, axis=1), 1.0, rtol=0, atol=1e-15)
    # the sign is fixed by w >= 0 except at w = 0 (a half turn): compare up to sign there
    sign = np.where(ref[:, 0] > 1e-9, 1.0, np.sign(np.sum(quat * ref, 1)))
    np.testing.assert_allclose(quat, sign[:, None] * ref, rtol=0, atol=1e-12)
    # one lane and a batch without vmap, as the planner calls it
    np.testing.assert_allclose(sv.quaternion(jnp.asarray(rotations[5])), quat[5], atol=1e-15)
    np.testing.assert_allclose(sv.quaternion(jnp.asarray(rotations)), quat, atol=1e-15)


_helpers = jax.jit(jax.vmap(lambda t: (sv.exp_so3(t), sv.log_angle(sv.exp_so3(t)),
                                       sv.attitude_vector(sv.exp_so3(t)))))


def test_exp_so3_log_angle_and_attitude_vector():
    theta = _rotvecs()
    rot, angle, back = map(np.asarray, _helpers(jnp.asarray(theta)))
    np.testing.assert_allclose(rot, Rotation.from_rotvec(theta).as_matrix(), rtol=0, atol=1e-14)
    norm = np.linalg.norm(theta, axis=1)
    far = norm < np.pi - 1e-3  # near a half turn the skew part (and the axis' sign) fades
    np.testing.assert_allclose(angle[far], norm[far], rtol=0, atol=1e-13)
    np.testing.assert_allclose(angle[~far], norm[~far], rtol=0, atol=1e-7)
    np.testing.assert_allclose(back[far], theta[far], rtol=0, atol=1e-12)
    np.testing.assert_array_equal(sv.exp_so3(jnp.zeros(3)), np.eye(3))
    assert float(sv.log_angle(jnp.eye(3))) == 0.0


# ----------------------------------------------------------------------------- view


def _norm(x):
    return np.linalg.norm(np.asarray(x), axis=-1)


def test_view_preserves_distances_to_the_target():
    """A point's distance to the target's centre, to its axis and to the cylinder is the
    same in the mount frame (``view``) as in the inertial frame (``to_inertial``)."""
    rng = np.random.default_rng(15)
    axis = rng.normal(size=3)
    target = tg.Target(jnp.asarray(rng.normal(size=3)), jnp.asarray(axis / np.linalg.norm(axis)),
                       jnp.asarray(0.12), jnp.asarray(0.5))
    points = jnp.asarray(rng.normal(size=(20, 3)))  # mount frame
    for _ in range(3):
        pose = _pose(rng)
        seen = sv.view(pose, target)
        world = sv.to_inertial(pose, points)
        np.testing.assert_allclose(_norm(points - seen.centre), _norm(world - target.centre),
                                   rtol=0, atol=1e-13)
        np.testing.assert_allclose(_norm(np.cross(points - seen.centre, seen.axis)),
                                   _norm(np.cross(world - target.centre, target.axis)),
                                   rtol=0, atol=1e-13)
        np.testing.assert_allclose(tg.cylinder_distance(seen, points)[0],
                                   tg.cylinder_distance(target, world)[0], rtol=0, atol=1e-13)
        np.testing.assert_allclose(np.linalg.norm(seen.axis), 1.0, atol=1e-15)
        assert float(seen.radius) == 0.12 and float(seen.length) == 0.5


angle = st.floats(-ROBOT.q_max, ROBOT.q_max)
rate = st.floats(-2.0, 2.0)


@settings(max_examples=40, deadline=None)
@given(st.lists(angle, min_size=8, max_size=8), st.lists(rate, min_size=8, max_size=8),
       st.floats(1.0, 50.0), st.floats(0.3, 2.0))
def test_base_twist_zeroes_momentum(q, qdot, mass_ratio, base_size):
    """``momentum`` at ``base_twist``'s twist is zero, to 1e-10 of the momenta that cancel
    (the joints' with the base still, and the base's own)."""
    servicer = sv.Servicer.make(mass_ratio=mass_ratio, base_size=base_size)
    q, qdot = np.asarray(q), np.asarray(qdot)
    v, w = _twist(ROBOT, servicer, q, qdot)
    out = _at(ROBOT, servicer, q, qdot, v, w)
    for k in range(2):  # linear, angular
        scale = np.linalg.norm(out["still"][k]) + np.linalg.norm(out["base"][k])
        assert np.linalg.norm(out["given"][k]) <= 1e-10 * scale, (k, out)
