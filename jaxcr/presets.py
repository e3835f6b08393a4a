"""Named readings of the paper: each preset is a set of ``Options`` (and ``Params``)
overrides. ``literal`` takes every equation as printed; ``paper_best`` is the reading
that best reproduces the paper's Table 3 (chosen by the sweep in docs/MODEL.md).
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
    # the reading that best matches Table 3 (see the variant sweep in docs/MODEL.md)
    "paper_best": {
        "options": {
            "target_axis": "flipped",
            "posture_form": "printed",
            "posture_normals": "grasping",
            "posture_joints": "all",
            "attraction_form": "boundary",
            "repulsion_distance": "cylinder",
            "gap_points": "backbone",
            "joint_limits": "clip",
        },
        "params": {},
    },
}


def preset(name: str) -> dict[str, dict[str, Any]]:
    """The overrides of preset ``name`` (``ValueError`` naming the known ones)."""
    if name not in PRESETS:
        raise ValueError(f"preset: unknown {name!r}; expected one of {sorted(PRESETS)}")
    return {k: dict(v) for k, v in PRESETS[name].items()}
