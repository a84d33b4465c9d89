"""External loads on the platform for the screw solver (``pkm_dyn.description.loads``).

The payload is one more platform body (compiled in :mod:`.chains`); the process wrench enters
Eq. (8) as an applied wrench on the platform: ``F -= T_p^T w_ext`` with ``T_p = W^-T A`` in K'
(:func:`external_wrench_A_K` gives ``w_ext`` about A in K')."""
from __future__ import annotations

import numpy as np

from .chains import ScrewModel
from .kinematics import Configuration


def external_wrench_A_K(model: ScrewModel, config: Configuration, time_s: np.ndarray) -> np.ndarray:
    """The process wrench on the platform about A in K' (N, 6) [N, N m] at ``time_s`` (N,) [s]:
    force ``f_K`` (rotated from the tool frame when ``expressed_in: tool``) and moment
    ``m_K + (p_tool - A) x f_K``; zeros without a process wrench."""
    n = config.W.shape[0]
    process = model.description.loads.process_wrench
    if process is None:
        return np.zeros((n, 6))
    wrench = process.sample(np.broadcast_to(np.asarray(time_s, dtype=float), (n,)))
    tool = model.link_index(process.frame)
    force, moment = wrench[:, :3], wrench[:, 3:]
    if process.expressed_in == "tool":
        R = config.link_R[:, tool]
        force, moment = np.einsum("nij,nj->ni", R, force), np.einsum("nij,nj->ni", R, moment)
    lever = config.link_p[:, tool] - config.reference_K
    return np.concatenate([force, moment + np.cross(lever, force)], axis=-1)


__all__ = ["external_wrench_A_K"]
