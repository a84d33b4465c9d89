"""the Pinocchio closed-loop model: the reference side of the cross-check.

The only modules of pkm-dyn that import ``pinocchio``. A description (URDF + sidecar) becomes a
``pin.Model`` with ``PointAnchorConstraintModel`` / ``FrameAnchorConstraintModel`` loop closures
(:mod:`.model`); along a task trajectory the closed-loop kinematics (:mod:`.kinematics`) and the
inverse dynamics ``[S J^T] [F_a; lambda] = rnea(q, v, a)`` (:mod:`.dynamics`) give the actuator
forces F_a and the constraint intensities F_c (:mod:`.solver`, :mod:`.result`).
"""
from .kinematics import (
    ACCELERATION_FLOOR, CONDITION_NUMBER_BOUND, NEWTON_TOLERANCE, POSITION_FLOOR, VELOCITY_FLOOR, rate_floors,
)
from .model import (
    HOME_CLOSED_TOL, ClosedLoopModel, ClosureSpec, VirtualJointSpec, build_closed_loop_model, closure_jacobian_rank,
)
from .result import PinocchioResult, Residuals
from .solver import INDETERMINATE_TOL, STAGES, solve, solve_model

__all__ = [
    "ClosedLoopModel", "ClosureSpec", "VirtualJointSpec", "build_closed_loop_model", "closure_jacobian_rank",
    "solve", "solve_model", "PinocchioResult", "Residuals",
    "CONDITION_NUMBER_BOUND", "POSITION_FLOOR", "VELOCITY_FLOOR", "ACCELERATION_FLOOR", "NEWTON_TOLERANCE",
    "INDETERMINATE_TOL", "HOME_CLOSED_TOL", "rate_floors", "STAGES",
]
