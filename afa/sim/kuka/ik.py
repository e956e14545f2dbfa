"""Inverse kinematics of the pusher's tip: damped least squares on MuJoCo's site Jacobian (``mj_jacSite``).

Five task rows: the tip's position (3) and the pusher's axis pointing straight down (2: the rotation that
would turn the axis onto -z, with the spin about the axis left free). The iiwa's seven joints leave two
redundant directions (the elbow's swivel and the flange's spin); a null-space term pulls them towards a rest
posture, so the solution is a function of (target, start joints) and does not drift from step to step.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["tip_error", "solve_ik"]

DOWN = np.array([0.0, 0.0, -1.0])


def tip_error(model: Any, data: Any, site: int, target: np.ndarray) -> np.ndarray:
    """(6,) position error (m) and the axis's rotation error (rad, a vector normal to the axis) in ``data``."""
    axis = data.site_xmat[site].reshape(3, 3)[:, 2]
    return np.concatenate([np.asarray(target) - data.site_xpos[site], np.cross(axis, DOWN)])


def solve_ik(model: Any, scratch: Any, qadr: np.ndarray, dadr: np.ndarray, q0: np.ndarray, target: np.ndarray,
             rest: np.ndarray, iters: int = 30, damping: float = 1e-3, null_gain: float = 0.3,
             tol: float = 1e-5) -> np.ndarray:
    """Joint angles (rad, 7) that put site ``tip`` at ``target`` with the pusher pointing down.

    ``scratch`` is an ``MjData`` of ``model`` (its qpos is overwritten); ``q0`` the start (the measured
    joints), ``rest`` the posture the null space leans towards. Joint limits are respected by clipping.
    """
    import mujoco

    site = model.site("tip").id
    lo, hi = model.jnt_range[[model.dof_jntid[d] for d in dadr]].T
    q = np.clip(np.asarray(q0, np.float64), lo, hi)
    jacp, jacr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
    for _ in range(iters):
        scratch.qpos[qadr] = q
        mujoco.mj_kinematics(model, scratch)
        mujoco.mj_comPos(model, scratch)
        e = tip_error(model, scratch, site, target)
        if np.linalg.norm(e) < tol:
            break
        mujoco.mj_jacSite(model, scratch, jacp, jacr, site)
        axis = scratch.site_xmat[site].reshape(3, 3)[:, 2]
        P = np.eye(3) - np.outer(axis, axis)  # spin about the axis is free
        J = np.vstack([jacp[:, dadr], P @ jacr[:, dadr]])  # (6, 7), rank 5
        JJt = J @ J.T + damping * np.eye(6)
        J_pinv = J.T @ np.linalg.solve(JJt, np.eye(6))
        dq = J_pinv @ e + (np.eye(len(q)) - J_pinv @ J) @ (null_gain * (rest - q))
        q = np.clip(q + dq, lo, hi)
    scratch.qpos[qadr] = q
    mujoco.mj_kinematics(model, scratch)
    return q
