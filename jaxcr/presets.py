"""Named readings of the paper: each preset is a set of ``Options`` (and ``Params``)
overrides. ``literal`` takes every equation as printed; ``paper_best`` is the reading
that best reproduces the paper's Table 3 (chosen by the sweep in docs/MODEL.md);
``physical`` is our collision-aware variant, not a reading of the paper; ``enveloping``
is our planner that cages the target (docs/MODEL.md, "Beyond the paper").
"""

from __future__ import annotations

from typing import Any

PRESETS: dict[str, dict[str, dict[str, Any]]] = {
    # every open choice read as printed (docs/MODEL.md, "literal")
    "literal": {
        "options": {
            "target_axis": "as_given",
            "posture_form": "printed",
            "posture_normals": "printed",
            "posture_joints": "all",
            "attraction_form": "printed",
            "repulsion_distance": "centre",
            "gap_points": "inner",
            "joint_limits": "clip",
        },
        "params": {},
    },
    # the reading that best matches Table 3 by the match score of docs/MODEL.md
    # (chosen from the variant sweep, configs/sweep.yaml)
    "paper_best": {
        "options": {
            "target_axis": "flipped",
            "posture_form": "negated",
            "posture_normals": "grasping",
            "posture_joints": "grasping",
            "attraction_form": "boundary",
            "repulsion_distance": "centre",
            "gap_points": "inner",
            "joint_limits": "clip",
        },
        "params": {},
    },
    # not a reading of the paper: what a careful implementer would run on hardware --
    # repulsion from the expanded finite cylinder, the posture term as a torque that
    # turns the grasping plane's normal onto the axis, and a 0.02 rad cap per step
    # so the stiff repulsion cannot throw the arm across the joint range in one step
    "physical": {
        "options": {
            "target_axis": "flipped",
            "posture_form": "torque",
            "posture_normals": "grasping",
            "posture_joints": "all",
            "attraction_form": "boundary",
            "repulsion_distance": "cylinder",
            "gap_points": "backbone",
            "joint_limits": "clip",
        },
        "params": {"max_joint_step": 0.02},
    },
    # not a reading of the paper: a planner of ours that cages the target. Its potential
    # is the caging objective itself (jaxcr.caging: hinge residuals on the eq. 24 gap,
    # the enveloping angle, the eq. 36 axis error -- the posture term, weighted by
    # K_atto / 2 so K_atto = 0 switches it off as in Table 3 --, the plane offset, every
    # key point's clearance and P_A's distance from the wrap circle), descended by
    # damped Gauss-Newton steps (plain gradient steps after step 100), capped at
    # 0.03 rad, slid along the solid target and backtracked until the swept path is
    # certified clear; the plan stops when the configuration encircles the target
    # (metrics.encircled) AND axis error <= 0.035 (that bound loosened by 0.002 per
    # step after step 200).
    # The paper's fields are off (K_rot = K_attp = K_rep = 0).
    "enveloping": {
        "options": {
            "target_axis": "flipped",
            "posture_form": "hinge",
            "posture_normals": "grasping",
            "posture_joints": "grasping",
            "attraction_form": "boundary",
            "repulsion_distance": "capsule",
            "gap_points": "inner",
            "joint_limits": "clip",
            "step_control": "slide",
            "stop_test": "encircled",
            "objective": "lm",
        },
        "params": {
            "k_rot": 0.0, "k_attp": 0.0, "k_rep": 0.0,
            "dt": 0.1, "max_joint_step": 0.03,
            "k_cgap": 200.0, "k_cenv": 2.0, "k_cerr": 1000.0, "k_coff": 1000.0,
            "k_cclr": 20000.0, "k_canchor": 1000.0,
            "gap_goal": 0.2, "env_goal": 3.6, "err_goal": 0.025, "off_goal": 0.03,
            "clr_goal": 0.01, "anchor_radial_tol": 0.03, "anchor_axial_tol": 0.1,
            "lm_damping": 0.03, "slide_margin": 0.02,
            "stop_axis_error": 0.035,
            "relax_step": 200.0, "relax_rate": 0.002, "gd_step": 100.0,
        },
    },
}


def preset(name: str) -> dict[str, dict[str, Any]]:
    """The overrides of preset ``name`` (``ValueError`` naming the known ones)."""
    if name not in PRESETS:
        raise ValueError(f"preset: unknown {name!r}; expected one of {sorted(PRESETS)}")
    return {k: dict(v) for k, v in PRESETS[name].items()}


#: One line per preset: what it is and what it is for (``--help``, ``jaxcr.plan``, the
#: README's "Which preset?").
DESCRIPTIONS: dict[str, str] = {
    "enveloping": "ours: the planner that pre-grasps -- the grasping segments encircle the "
                  "target without touching it (use this one)",
    "paper_best": "the paper's IAPF, read to best reproduce Table 3; its plans pass through "
                  "the target (collision_free is false in nearly every round)",
    "literal": "the paper's IAPF with every equation as printed",
    "physical": "ours: the paper's fields made collision-aware (repulsion from the finite "
                "cylinder, a 0.02 rad step cap); not a reading of the paper",
}
