"""Kinematics (eq. 1-19) against roboticstoolbox-python, an independent implementation of
the same chain of elementary transforms (the ``oracles`` extra: ``pip install -e
'.[test,oracles]'``; skipped without it, except under ``CI``, where a missing oracle fails)."""

import os
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
from test_kinematics import H, J, ROBOT, S, end_jac, fwd, random_q  # noqa: E402  (shared)

if os.environ.get("CI"):
    import roboticstoolbox as rtb  # CI installs the oracles: a missing one is a failure
else:
    rtb = pytest.importorskip("roboticstoolbox", reason="the oracles extra is not installed")
ET, ETS = rtb.ET, rtb.ETS


# ------------------------------------------------------------------ the rtb oracle
def _ets_list():
    """Per segment: tz(h0) Rx Ry tz(h1) Rx Ry tz(h2) Rx Ry tz(h3) (eq. 1-2), 24 joints."""
    ets = []
    for _ in range(S):
        for i in range(J):
            ets += [ET.tz(H[i]), ET.Rx(), ET.Ry()]
        ets.append(ET.tz(H[J]))
    return ets


ETS_LIST = _ets_list()
CHAIN = ETS(ETS_LIST)


def q24(q):
    """Each segment's (qx, qy) repeated for its J joints."""
    q = np.asarray(q).reshape(S, 2)
    return np.repeat(q[:, None, :], J, axis=1).reshape(-1)


def partial_fkine(n_elements, q):
    """Pose after the first ``n_elements`` ETs of the chain."""
    sub = ETS(ETS_LIST[:n_elements])
    return sub.fkine(list(q24(q)[: sub.n])).A


def joint_element_index(seg, i):
    """Index (in ETS_LIST) of the tz just before joint i of segment seg."""
    return seg * (3 * J + 1) + 3 * i


def test_rtb_chain_has_24_joints():
    assert CHAIN.n == 2 * ROBOT.n_joints == 24


@pytest.mark.parametrize("seed", range(20))
def test_end_pose_and_jacobian_match_rtb(seed):
    q = np.asarray(random_q(seed))
    ours = fwd(q)
    np.testing.assert_allclose(np.asarray(ours.end), CHAIN.fkine(q24(q)).A, atol=1e-10)
    j24 = CHAIN.jacob0(q24(q))  # rtb: rows [v; w] in the base frame
    assert j24.shape == (6, 24)
    cols = j24.reshape(6, S, J, 2).sum(axis=2).reshape(6, 2 * S)  # eq. (13)-(19)
    np.testing.assert_allclose(np.asarray(end_jac(q)), cols, atol=1e-10)


@pytest.mark.parametrize("seed", range(3))
def test_joint_centres_axes_and_segment_ends_match_rtb(seed):
    q = np.asarray(random_q(100 + seed))
    ours = fwd(q)
    for seg in range(S):
        for i in range(J):
            n = seg * J + i
            k = joint_element_index(seg, i)
            t_centre = partial_fkine(k + 1, q)  # after tz(h_i): the joint centre
            np.testing.assert_allclose(ours.joints[n], t_centre[:3, 3], atol=1e-10)
            np.testing.assert_allclose(ours.x_axes[n], t_centre[:3, 0], atol=1e-10)  # eq. (11)
            t_after_rx = partial_fkine(k + 2, q)
            np.testing.assert_allclose(ours.y_axes[n], t_after_rx[:3, 1], atol=1e-10)  # (12)
        t_end = partial_fkine((seg + 1) * (3 * J + 1), q)
        np.testing.assert_allclose(ours.segment_ends[seg], t_end, atol=1e-10)
