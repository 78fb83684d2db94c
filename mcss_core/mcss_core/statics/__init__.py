"""Cable statics of the suspended object (spec §2.3–§2.5, Eqs. 2–6; §10.6 Fig. 20 team sizes): tensions
for a given geometry (lumped model, rigid body) and the least-variance robot-end placement of §2.5 / §8.3
with its batched solver. Batch functions are vectorised over leading axes and do not modify their inputs."""
from .anchor_problem import DEFAULT_LEVEL_WEIGHT, AnchorProblem, anchor_problem_from_rig, make_anchor_problem
from .anchor_solver import DEFAULT_START_WEIGHT
from .loads import (DEFAULT_GRAVITY_MPS2, cable_directions, cylinder_inertia, load_vector, lumped_attachment,
                    rotation_zyx, tension_limits)
from .lumped import solve_tensions, tensions, tensions_from_directions
from .placement import (place_anchors, place_anchors_along, place_anchors_along_problem, place_anchors_along_rig,
                        place_anchors_problem, place_anchors_rig)
from .results import (ANCHOR_REASONS, NEGATIVE, OK, OUT_OF_PLANE, OVER_LIMIT, REASON_NAMES, RESIDUAL_TOL_N,
                      SINGULAR, SLACK, TENSION_TOL_N, AnchorPlacement, ForwardStaticsResult, TensionResult)
from .rigid_body import forward_statics, rigid_body_tensions, tensions_rig, virtual_apex_ends, wrench_matrix

__all__ = [
    "REASON_NAMES", "OK", "SINGULAR", "OUT_OF_PLANE", "NEGATIVE", "SLACK", "OVER_LIMIT", "RESIDUAL_TOL_N",
    "TENSION_TOL_N", "TensionResult", "ForwardStaticsResult", "ANCHOR_REASONS", "AnchorPlacement",
    "DEFAULT_GRAVITY_MPS2", "tension_limits", "load_vector", "rotation_zyx", "cable_directions",
    "lumped_attachment", "cylinder_inertia",
    "tensions", "solve_tensions", "tensions_from_directions",
    "wrench_matrix", "rigid_body_tensions", "virtual_apex_ends", "forward_statics", "tensions_rig",
    "AnchorProblem", "make_anchor_problem", "anchor_problem_from_rig", "DEFAULT_LEVEL_WEIGHT",
    "DEFAULT_START_WEIGHT", "place_anchors_problem", "place_anchors", "place_anchors_along_problem",
    "place_anchors_along", "place_anchors_rig", "place_anchors_along_rig",
]
