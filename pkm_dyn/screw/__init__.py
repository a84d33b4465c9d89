"""The screw-theory / virtual-work solver of the paper (Eqs. 1-10, ``docs/method.md``).

Pure numpy; no module of this package imports ``pinocchio`` or :mod:`pkm_dyn.pinocchio_model`
(a test enforces it). Submodules: :mod:`.algebra` (screw algebra), :mod:`.chains` (the
description compiled into limb chains and bodies), :mod:`.position` (position analysis),
:mod:`.kinematics` (``J_i``, ``W``, ``A``, ``P_i``, Hessians, partial screws, velocity and
acceleration analysis), :mod:`.dynamics` (Eqs. 6-10), :mod:`.solver` (the entry points).
"""
from .chains import ScrewModel, compile_description
from .dynamics import PaperAssumptions
from .kinematics import MAX_CONDITION_NUMBER
from .solver import ScrewResult, solve, solve_joint_state

__all__ = [
    "PaperAssumptions", "ScrewResult", "ScrewModel", "MAX_CONDITION_NUMBER", "compile_description", "solve",
    "solve_joint_state",
]
