"""Wrist forces from MuJoCo in the paper's convention, λ = [λ1L λ2L λ3L λ1R λ2R λ3R].

λ1j, λ2j are the world x, y components of the force that the object side (link 3 + object)
exerts on link 2 of arm j at its wrist (B for L, D for R), and λ3j the z moment there; the
same λ as in M q̈ + h = B τ + Φ_qᵀ λ of :mod:`controller.dynamics`.

MuJoCo semantics used here (checked in tests/test_model.py and mjcf/README.md for 4.0.1):
the ``force``/``torque`` sensors at the wrist sites B, D (on the link3 bodies) report the
interaction wrench that the parent (link 2) exerts on the child (link 3), in the site frame,
torque about the site. They come from ``cfrc_int`` of mj_rnePostConstraint, whose
``cfrc_ext`` includes the weld (equality) forces, so the weld loads are accounted for.
λ is minus that wrench (Newton's third law), rotated to the world frame.

The sensors belong to the last forward pass: after mj_step they describe the state at the
start of the step (like data.qacc and data.efc_force), not data.qpos.
"""

from __future__ import annotations

import mujoco
import numpy as np

__all__ = ["WRIST_SITES", "wrist_lambda", "wrist_lambda_cfrc"]

WRIST_SITES: tuple[str, str] = ("B", "D")
"""Wrist sites of arms L and R, on the link3 bodies at joint 3."""


def _world(data: mujoco.MjData, site: str, v_site: np.ndarray) -> np.ndarray:
    return data.site(site).xmat.reshape(3, 3) @ v_site


def wrist_lambda(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """λ (6,) in N, N, N m from the wrist force/torque sensors of the last forward pass.

    Requires the sensors "B_force", "B_torque", "D_force", "D_torque" of
    :func:`experiments.sim.model.to_xml`.
    """
    out = np.empty(6)
    for j, site in enumerate(WRIST_SITES):
        f = _world(data, site, data.sensor(f"{site}_force").data)
        t = _world(data, site, data.sensor(f"{site}_torque").data)
        out[3 * j : 3 * j + 3] = (-f[0], -f[1], -t[2])
    return out


def wrist_lambda_cfrc(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """λ (6,) from data.cfrc_int directly (a second path to the same numbers, no sensors).

    Runs mj_rnePostConstraint, so data.qacc and data.efc_force must belong to the current
    state (call mj_forward first). cfrc_int[b] is the wrench [torque; force] of the parent on
    body b, with the torque about data.subtree_com of b's root body.
    """
    mujoco.mj_rnePostConstraint(model, data)
    out = np.empty(6)
    for j, site in enumerate(WRIST_SITES):
        sid = model.site(site).id
        b = model.site_bodyid[sid]
        ref = data.subtree_com[model.body_rootid[b]]
        torque, force = data.cfrc_int[b, :3], data.cfrc_int[b, 3:]
        torque_site = torque - np.cross(data.site_xpos[sid] - ref, force)
        out[3 * j : 3 * j + 3] = (-force[0], -force[1], -torque_site[2])
    return out
