"""Named readings of the paper: each preset is a set of ``Options`` (and ``Params``)
overrides. ``literal`` takes every equation as printed; ``paper_best`` is the reading
that best reproduces the paper's Table 3 (chosen by the sweep in docs/MODEL.md);
``physical`` is our collision-aware variant, not a reading of the paper.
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
}


def preset(name: str) -> dict[str, dict[str, Any]]:
    """The overrides of preset ``name`` (``ValueError`` naming the known ones)."""
    if name not in PRESETS:
        raise ValueError(f"preset: unknown {name!r}; expected one of {sorted(PRESETS)}")
    return {k: dict(v) for k, v in PRESETS[name].items()}
