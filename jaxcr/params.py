"""Planner parameters (numeric pytree leaves) and structural options (static).

``Params`` holds every number of the IAPF planner: a sweep over any of them is one
more ``jax.vmap``. ``Options`` holds the readings of the paper that change the
program (which equation form, which distance): they are hashable and static under
``jit``. Defaults are the paper's values where it gives one; the others are
documented in docs/MODEL.md.
"""

from __future__ import annotations

import dataclasses
import math
import typing
from typing import Literal

import jax.numpy as jnp
import numpy as np

from jaxcr import struct

PostureForm = Literal["printed", "negated", "torque", "potential", "hinge"]
PostureNormals = Literal["grasping", "printed"]
PostureJoints = Literal["all", "grasping"]
AttractionForm = Literal["boundary", "printed"]
RepulsionDistance = Literal["centre", "axis", "surface", "cylinder", "sphere", "capsule"]
AttractionPoint = Literal["centre", "circle"]
StepControl = Literal["cap", "backtrack", "slide"]
StopTest = Literal["gap", "encircled"]
Objective = Literal["none", "hinge", "lm"]
CagingFields = Literal["off", "on"]
GapPoints = Literal["backbone", "inner"]
JointLimits = Literal["clip", "none"]
Base = Literal["fixed", "free"]
Reaction = Literal["ignore", "aware"]
TargetAxis = Literal["as_given", "flipped"]


@struct.dataclass
class Params:
    """Numeric parameters of the IAPF planner (Section 3.4, Section 4 settings).

    Attributes (SI units):
      k_rot: ``K_rot`` of eq. (28) (paper: 2).
      k_attp: ``K_attp`` of eq. (30) (paper: 2).
      k_atto: ``K_atto`` of eq. (32) (paper: 2; 0 switches the posture field off).
      k_rep: ``K_rep`` of eq. (33) (paper: 0.5).
      rho_att: ``rho_att`` of eq. (30), m (paper: 0.05).
      rho_rep: ``rho_rep`` of eq. (33), m (paper: 0.045).
      dt: step length ``delta t`` of eq. (35) (not given; docs/MODEL.md).
      rep_min_distance: distance floor in eq. (33) so the force stays finite inside
        the target, m (not in the paper).
      max_joint_step: cap on ``max |delta q|`` per step, rad; ``inf`` = no cap (paper).

    Caging terms (ours, not the paper's; docs/MODEL.md "Beyond the paper"; every gain
    0 = off). The *wrap circle* is the circle of radius ``R = wrap_scale r_grasp``
    (eq. 24-26, exact root) about the target axis in its mid-plane; the *grasping key
    points* are the M key points from P_A to P_E.

      k_wrap: radial wrap field on each grasping key point P_j,
        F_j = (k_wrap / M) (R - rho_j) u_rho,j (rho_j, u_rho,j: distance from and unit
        vector away from the axis), mapped by J_j^T.
      k_wrap_axial: axial wrap field on each grasping key point,
        F_j = -(k_wrap_axial / M) a_j n_tar (a_j: axial coordinate from O_tar).
      wrap_scale: wrap circle radius as a multiple of ``r_grasp``.
      k_offset: plane-offset field, the gradient of k_offset/2 abar^2 (abar: mean axial
        coordinate of the grasping key points, ``metrics.plane_offset``):
        F_j = -(k_offset / M) abar n_tar on each.
      k_gap: gap-closing field on the end, F_E = -k_gap (a_E - a_A) n_tar.
      k_anchor: anchor field on P_A, F_A = k_anchor (c(P_A) - P_A), c = nearest point
        of the wrap circle.
      k_cgap, k_cenv, k_cerr, k_coff, k_cclr, k_canchor: weights of the caging
        objective's hinge residuals (``caging.residuals``): the eq. (24) gap above
        ``gap_goal``, the enveloping angle below ``env_goal``, the eq. (36) axis error
        above ``err_goal``, ``|plane_offset|`` above ``off_goal``, each key point's
        clearance below ``clr_goal``, and P_A off the wrap circle by more than
        ``anchor_radial_tol`` radially or ``anchor_axial_tol`` axially.
      gap_goal, off_goal, clr_goal, anchor_radial_tol, anchor_axial_tol: m;
        env_goal: rad; err_goal: dimensionless. Set a little inside the tests they serve.
      stop_axis_error: axis-error (eq. 36) bound of ``stop_test="encircled"`` (10 = none).
      hold_margin: with a hold (``Options.hold_steps > 0``) and ``stop_test="encircled"``,
        the stop test also asks for a sideways opening this much narrower than the
        target's diameter (m; ours; 0 = none): a cage that would let the target go by a
        hair is not taken as the start of the hold. The hold's own test is unchanged.
      k_attitude: with a free base and ``Options.reaction = "aware"``, the weight of the
        base-attitude residual rows ``sqrt(k_attitude) (phi + w(d))`` in the caging
        objective's LM step (``phi``: the base's attitude change so far, ``w(d)``: the
        increment's reaction, to first order; ours; 0 = off): the planner spends its
        spare freedom on keeping the servicer's attitude still.
      max_cable_speed: the largest driving-cable speed (m/s; eq. 4-6 lengths over the
        period ``T``) a step may ask for; a step that would exceed it is scaled down
        (``stepping.cable_limit``; ours; ``inf`` = no limit).
      relax_step, relax_rate: from planning step ``relax_step`` on, the stop test's
        axis-error bound grows by ``relax_rate`` per step (and ``err_goal`` to at least
        0.8 times it): a lane that has not met the bound may finish with a looser one
        (1e9 = never).
      slide_margin: ``step_control="slide"`` acts on key points within this distance
        of the expanded target (m).
      lm_damping: ``objective="lm"`` damping, lambda = lm_damping trace(J^T J) / 2S.
      gd_step: from this planning step on, ``objective="lm"`` takes the plain gradient
        of the residuals instead of the Gauss-Newton step (1e9 = never).
    """

    k_rot: float = 2.0
    k_attp: float = 2.0
    k_atto: float = 2.0
    k_rep: float = 0.5
    rho_att: float = 0.05
    rho_rep: float = 0.045
    dt: float = 5e-4
    rep_min_distance: float = 1e-3
    max_joint_step: float = math.inf
    k_wrap: float = 0.0
    k_wrap_axial: float = 0.0
    wrap_scale: float = 1.0
    k_offset: float = 0.0
    k_gap: float = 0.0
    k_anchor: float = 0.0
    k_cgap: float = 0.0
    k_cenv: float = 0.0
    k_cerr: float = 0.0
    k_coff: float = 0.0
    k_cclr: float = 0.0
    k_canchor: float = 0.0
    gap_goal: float = 0.2
    env_goal: float = 3.6
    err_goal: float = 0.04
    off_goal: float = 0.03
    clr_goal: float = 0.01
    anchor_radial_tol: float = 0.03
    anchor_axial_tol: float = 0.15
    stop_axis_error: float = 10.0
    hold_margin: float = 0.0
    k_attitude: float = 0.0
    max_cable_speed: float = math.inf
    relax_step: float = 1e9
    relax_rate: float = 10.0
    slide_margin: float = 0.02
    lm_damping: float = 0.1
    gd_step: float = 1e9

    def astype(self, dtype) -> "Params":
        """Every leaf as a ``dtype`` array (so a batch of params stacks cleanly)."""
        return Params(**{f.name: jnp.asarray(getattr(self, f.name), dtype)
                         for f in dataclasses.fields(self)})

    @staticmethod
    def stack(params: "typing.Sequence[Params]", repeat: int = 1, dtype=np.float64) -> "Params":
        """One ``Params`` whose leaves are host arrays ``(len(params) * repeat,)``:
        each set repeated ``repeat`` times, in order (set-major)."""
        return Params(**{
            f.name: np.repeat(np.array([getattr(p, f.name) for p in params], dtype), repeat)
            for f in dataclasses.fields(Params)
        })

    def broadcast(self, n: int, dtype=np.float64) -> "Params":
        """Every leaf as a host array ``(n,)``: scalars repeated, ``(n,)`` leaves kept
        (``ValueError`` naming a leaf of any other shape)."""
        out = {}
        for f in dataclasses.fields(self):
            leaf = np.asarray(getattr(self, f.name), dtype)
            if leaf.shape not in ((), (n,)):
                raise ValueError(f"params.{f.name}: expected a scalar or shape ({n},), "
                                 f"got shape {leaf.shape}")
            out[f.name] = np.broadcast_to(leaf, (n,))
        return Params(**out)


@struct.dataclass
class Options:
    """Structural choices of the planner; each is one reading of the paper (docs/MODEL.md).

    The defaults are the ``paper_best`` preset (jaxcr.presets).

    Attributes:
      n_grasp: grasping segments (eq. 23; 3 for the paper's targets).
      max_steps: planning-step limit (paper: 500).
      hold_steps: ``H``, the periods the plan goes on after the stop test first holds,
        keeping the (moving) target encircled (``planner.step``; ours). 0: it stops there,
        as in the paper. Computed from the config's ``world.hold / world.period``.
      target_axis: ``as_given`` uses the scenario's axis (the y axis turned about z);
        ``flipped`` negates it so eq. (29) turns the end the way C0 curls.
      posture_form: ``printed`` F = K sum(xi_g - xi_tar) (eq. 32), ``negated``
        F = K sum(xi_tar - xi_g), ``torque`` F = K sum(xi_g x xi_tar); each mapped by
        ``J_end^(w)`` as in eq. (34).
      posture_normals: ``grasping`` normals at the n_grasp - 1 inner segment ends of
        the grasping segments (the stated size 3 x (n_grasp - 1), as eq. 36);
        ``printed`` starts one index earlier as eq. (31) is printed (n_grasp normals,
        the first using the delivery segment).
      posture_joints: ``all`` joints (eq. 34) or only the ``grasping`` segments' columns.
      attraction_form: ``boundary`` F = K (|d| - rho_att) d/|d| (proportional, zero on
        the boundary, as the text says); ``printed`` F = K (d - rho_att) as printed.
      repulsion_distance: what ``|P_CR,i - O_tar|`` of eq. (33) measures: ``centre``
        (printed), ``axis`` (the axis line), ``surface`` (the expanded infinite
        cylinder's surface) or ``cylinder`` (the expanded finite cylinder).
      gap_points: ``backbone`` takes P_A, P_E on the backbone; ``inner`` moves them
        r_CR towards the target axis (Figure 8).
      joint_limits: ``clip`` to ``[-q_max, q_max]`` after each step, or ``none``.
      base: ``fixed`` (the paper: the arm's base is the inertial frame) or ``free``: a
        free-floating servicer with zero momentum (``jaxcr.servicer``): each move turns
        and shifts the base, the target is seen from the moved base. Computed from the
        config's ``world.base`` (ours).
      reaction: with a free base, ``ignore`` plans as if the base were fixed (and
        suffers the reaction); ``aware`` differentiates the caging objective through
        the one-period reaction (the generalized Jacobian; ``caging.joint_increment``)
        (ours).
      base_substeps: midpoint steps per period integrating the base attitude
        (``servicer.advance``; ours).

    Forms of ours (not the paper's; docs/MODEL.md "Beyond the paper"):

      posture_form ``potential``: dQ += -K_atto dU/dq with the misalignment potential
        U = 1/2 sum_k |xi_g,k - xi_tar|^2 of the eq. (31) normals (``fields.posture_gradient``,
        forward mode through the segment-end chain) instead of a force through J_w;
        ``hinge`` (with ``objective``): the posture term is the caging objective's
        axis-error residual, its weight ``k_cerr K_atto / 2`` (K_atto = 2 gives k_cerr).
      repulsion_distance ``sphere``/``capsule``: eq. (33) measured to the expanded
        sphere about O_tar / the expanded capsule around the axis segment
        (``target.sphere_distance``, ``target.capsule_distance``).
      caging_fields: ``on`` adds ``fields.caging_point_forces`` (the ``k_wrap``,
        ``k_wrap_axial``, ``k_offset``, ``k_gap``, ``k_anchor`` fields on the key points)
        to the repulsion mapped by J_i^T; ``off`` compiles the paper's program.
      attraction_point: what eq. (30) pulls the end to, ``centre`` O_tar (paper) or
        ``circle``, the nearest point of the wrap circle (``Params``).
      step_control: ``cap`` (only ``max_joint_step``, paper + cap); ``backtrack``: the
        capped step is halved up to ``backtracks`` times until no key point enters
        the expanded target, or, from inside it, none goes deeper
        (``stepping.backtrack``); ``slide``: first project out of dQ the part that
        pushes near key points into the target (``stepping.slide``), then backtrack,
        trying the escape direction last.
      backtracks: number of halvings ``backtrack``/``slide`` try.
      stop_test: ``gap`` (eq. 24, paper) or ``encircled``: the observed configuration
        encircles the target (``metrics.encircled``) AND axis error <=
        ``stop_axis_error`` (``caging.stop``).
      objective: ``none``; ``hinge`` adds -dU/dq of the caging objective
        U = 1/2 |r(q)|^2 (``caging.residuals``); ``lm`` adds its damped Gauss-Newton
        (Levenberg-Marquardt) step -(J^T J + lambda I)^-1 J^T r / dt.
    """

    n_grasp: int = struct.static_field(default=3)
    max_steps: int = struct.static_field(default=500)
    hold_steps: int = struct.static_field(default=0)
    target_axis: TargetAxis = struct.static_field(default="flipped")
    posture_form: PostureForm = struct.static_field(default="negated")
    posture_normals: PostureNormals = struct.static_field(default="grasping")
    posture_joints: PostureJoints = struct.static_field(default="grasping")
    attraction_form: AttractionForm = struct.static_field(default="boundary")
    repulsion_distance: RepulsionDistance = struct.static_field(default="centre")
    attraction_point: AttractionPoint = struct.static_field(default="centre")
    caging_fields: CagingFields = struct.static_field(default="off")
    step_control: StepControl = struct.static_field(default="cap")
    backtracks: int = struct.static_field(default=4)
    stop_test: StopTest = struct.static_field(default="gap")
    objective: Objective = struct.static_field(default="none")
    gap_points: GapPoints = struct.static_field(default="inner")
    joint_limits: JointLimits = struct.static_field(default="clip")
    base: Base = struct.static_field(default="fixed")
    reaction: Reaction = struct.static_field(default="ignore")
    base_substeps: int = struct.static_field(default=4)

    def __post_init__(self) -> None:
        for name, allowed in CHOICES.items():
            value = getattr(self, name)
            if value not in allowed:
                raise ValueError(f"{name}: expected one of {', '.join(map(repr, allowed))}, "
                                 f"got {value!r}")
        for name in ("n_grasp", "max_steps", "base_substeps"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
                raise ValueError(f"{name}: expected an integer >= 1, got {value!r}")
        h = self.hold_steps
        if isinstance(h, bool) or not isinstance(h, (int, np.integer)) or h < 0:
            raise ValueError(f"hold_steps: expected an integer >= 0, got {h!r}")
        b = self.backtracks
        if isinstance(b, bool) or not isinstance(b, (int, np.integer)) or not 0 <= b <= 16:
            raise ValueError(f"backtracks: expected an integer in [0, 16], got {b!r}")


def _choices(cls: type) -> dict[str, tuple[str, ...]]:
    """The allowed values of every ``Literal``-typed field of ``cls``, in field order."""
    hints = typing.get_type_hints(cls)
    return {f.name: typing.get_args(hints[f.name]) for f in dataclasses.fields(cls)
            if typing.get_origin(hints[f.name]) is Literal}


#: Every structural choice of ``Options`` and its allowed values (from the ``Literal`` types).
CHOICES: dict[str, tuple[str, ...]] = _choices(Options)

#: The choices and values that are ours, not readings of the paper (docs/MODEL.md,
#: "Beyond the paper"): a whole field (``None``) or some of its values.
OURS: dict[str, tuple[str, ...] | None] = {
    "posture_form": ("potential", "hinge"),
    "repulsion_distance": ("sphere", "capsule"),
    "attraction_point": None, "caging_fields": None, "step_control": None,
    "stop_test": None, "objective": None, "base": None, "reaction": None,
}

#: The paper's open choices alone (``CHOICES`` without ``OURS``): the variant sweep's axes.
PAPER_CHOICES: dict[str, tuple[str, ...]] = {
    name: tuple(v for v in values if v not in (OURS.get(name) or ()))
    for name, values in CHOICES.items() if not (name in OURS and OURS[name] is None)
}
