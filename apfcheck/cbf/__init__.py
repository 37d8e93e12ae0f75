"""Control-barrier-function safety filters (§2.6): barriers, QPs, the Robotarium certificate.

Other tools call :func:`safety_filter`:

>>> import numpy as np
>>> from apfcheck.cbf import safety_filter
>>> r = safety_filter(np.array([[0.0, 0.0], [0.5, 0.0]]), np.zeros((2, 2)), d_min=0.2,
...                   alpha=1.0, max_speed=0.1)
>>> r.status, r.u.tolist()
('optimal', [[0.0, 0.0], [0.0, 0.0]])
"""

from apfcheck.cbf.barriers import (
    BarrierRows,
    boundary_barriers,
    class_k,
    obstacle_barriers,
    pair_barriers,
    split_pairs,
)
from apfcheck.cbf.closed_loop import ClosedLoopResult, closed_loop
from apfcheck.cbf.filter import (
    ACCEPT_TOL,
    ROBOTARIUM_GAMMA,
    ROBOTARIUM_MAGNITUDE_LIMIT,
    ROBOTARIUM_SAFETY_RADIUS,
    FilterEvent,
    SafetyFilterResult,
    clip_norm,
    constraint_violation,
    safety_filter,
)
from apfcheck.cbf.robotarium import robotarium_certificate

__all__ = [
    "ACCEPT_TOL",
    "ROBOTARIUM_GAMMA",
    "ROBOTARIUM_MAGNITUDE_LIMIT",
    "ROBOTARIUM_SAFETY_RADIUS",
    "BarrierRows",
    "ClosedLoopResult",
    "FilterEvent",
    "SafetyFilterResult",
    "boundary_barriers",
    "class_k",
    "clip_norm",
    "closed_loop",
    "constraint_violation",
    "obstacle_barriers",
    "pair_barriers",
    "robotarium_certificate",
    "safety_filter",
    "split_pairs",
]
