"""The numerical route: kinematics and ASCs of a closed chain with MuJoCo as the model.

With q the joint coordinates (qpos = qvel coordinates: hinge and slide joints only):

- **Closure** Φ(q) = 0: the rows of MuJoCo's active equality constraints (``efc_pos``, the
  violation; ``efc_J``, its Jacobian Φ_q, dense), without the rows that are zero for every
  pose of a planar chain (z, and the rotations about x and y): :func:`constraint_rows`.
- **Task** x(q): the task site's position (x, y) and, for three motors, its angle θ about z
  (``mj_jacSite`` gives its Jacobian).
- **Inverse kinematics** along the plan x*(t) = x0 + ẋ t: Newton on [Φ; x − x*] = 0 from the
  previous solution (the square system [Φ_q; x_q] dq = −[Φ; x − x*], least squares where it is
  not square), to |residual| < 1e-13: :func:`solve_ik`.
- **ASC of the actuated set**: the passive joints' block Φ_P of Φ_q (the columns of the joints
  without a motor) loses rank; with Φ_P square its measure is the Hadamard ratio
  det Φ_P / Π‖columns‖ ∈ [-1, 1] (zero exactly at the ASC, sign change when the plan crosses
  it): :func:`asc_measure`; crossing times by bisection to 1e-12 s: :func:`crossings`.

For the paper's pair this is the same ASC as controller.asc's closed form (the three passive
arm joints in line, eq. 40): tests/test_mechanism.py checks the times to 1e-9 s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from controller.errors import KinematicsError

__all__ = ["Plan", "mechanism_plan", "constraint_rows", "task", "solve_ik", "asc_measure",
           "along_plan", "crossings"]  # fmt: skip

ROW_TOL = 1e-9
"""A constraint row whose Jacobian norm is below ROW_TOL times the largest is a planar
chain's zero row (z, rotations about x and y) and is left out."""

IK_TOL = 1e-13
IK_ITERATIONS = 50


@dataclass(frozen=True)
class Plan:
    """The task site's planned motion: x*(t) = start + velocity t, t in [0, duration]
    (coordinates x, y [, θ]: m, m [, rad])."""

    start: tuple[float, ...]
    velocity: tuple[float, ...]
    duration: float

    def target(self, t: float) -> np.ndarray:
        return np.asarray(self.start, float) + np.asarray(self.velocity, float) * t


def _equality_rows(model: mujoco.MjModel, data: mujoco.MjData) -> slice:
    """The rows of MuJoCo's constraints that are equality rows, after its position stage at
    data.qpos: the first data.ne (MuJoCo orders the constraint rows equality, friction,
    limits, contacts; tests/test_mechanism.py checks it against efc_type)."""
    mujoco.mj_fwdPosition(model, data)
    return slice(0, data.ne)


def constraint_rows(mech, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
    """(Φ, Φ_q) at data.qpos: the equality rows of MuJoCo's constraints without a planar
    chain's zero rows (chosen at the first call, kept for the mechanism)."""
    model = mech.model
    eq = _equality_rows(model, data)
    J = data.efc_J[: data.nefc * model.nv].reshape(data.nefc, model.nv)[eq]
    res = data.efc_pos[eq].copy()
    keep = getattr(mech, "_rows", None)
    if keep is None:
        norms = np.linalg.norm(J, axis=1)
        keep = np.flatnonzero(norms > ROW_TOL * max(float(norms.max(initial=0.0)), 1e-300))
        mech._rows = keep
    return res[keep], J[keep].copy()


def task(mech, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
    """(x, x_q): the task site's coordinates (x, y [, θ]) and their Jacobian at data.qpos
    (after constraint_rows' forward)."""
    model = mech.model
    sid = mech.task_site_id
    jacp, jacr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
    mujoco.mj_jacSite(model, data, jacp, jacr, sid)
    pos = data.site_xpos[sid]
    if mech.n_task == 2:
        return pos[:2].copy(), jacp[:2]
    R = data.site_xmat[sid]
    return np.array([pos[0], pos[1], math.atan2(R[3], R[0])]), np.vstack([jacp[:2], jacr[2]])


def solve_ik(mech, data: mujoco.MjData, target: np.ndarray, q0: np.ndarray,
             t: float | None = None) -> np.ndarray:  # fmt: skip
    """q with Φ(q) = 0 and x(q) = target, by Newton from q0 (data.qpos is left at q).

    Raises:
        KinematicsError: no convergence (the plan is out of reach, or the start guess is far
            from an assembly).
    """
    q, residual = newton_ik(mech, data, target, q0, IK_ITERATIONS)
    if q is not None:
        return q
    when = "" if t is None else f" at t = {t:.4f} s"
    if t == 0.0:  # the start guess: the keyframe "home", else qpos0
        when += (' (the start guess is the keyframe "home", else qpos0: is it near an '
                 "assembled pose at the plan's start?)")
    raise KinematicsError(
        f"{mech.path}: the closed chain cannot reach the planned task pose {np.round(target, 6)}"
        f"{when} (inverse kinematics did not converge: residual {residual:.3g})"
    )


def newton_ik(mech, data: mujoco.MjData, target: np.ndarray, q0: np.ndarray,
              iterations: int) -> tuple[np.ndarray | None, float]:  # fmt: skip
    """Newton on F(q) = [Φ(q); x(q) − target] = 0 from q0 (the orientation error wrapped to
    (−π, π]), q ← q − A⁺ F with A = [Φ_q; J_x] (least squares), at most iterations steps:
    (q, residual) with max |F| < IK_TOL, else (None, the last max |F|). data.qpos is left at
    the last iterate."""
    data.qpos[:] = q0
    residual = math.inf
    for _ in range(iterations):
        phi, J = constraint_rows(mech, data)
        x, Jx = task(mech, data)
        e = x - target
        if e.size == 3:
            e[2] = math.atan2(math.sin(e[2]), math.cos(e[2]))
        F = np.concatenate([phi, e])
        residual = float(np.max(np.abs(F)))
        if residual < IK_TOL:
            return data.qpos.copy(), residual
        data.qpos[:] += np.linalg.lstsq(np.vstack([J, Jx]), -F, rcond=None)[0]
    return None, residual


def asc_measure(mech, data: mujoco.MjData, q: np.ndarray) -> float:
    """The Hadamard ratio det Φ_P / Π‖Φ_P columns‖ of the passive joints' block at q (module
    text); NaN when the block is not square."""
    data.qpos[:] = q
    _, J = constraint_rows(mech, data)
    P = J[:, mech.dofs(mech.passive)]
    if P.shape[0] != P.shape[1]:
        return math.nan
    norms = np.linalg.norm(P, axis=0)
    return float(np.linalg.det(P) / max(float(np.prod(norms)), 1e-300))


def along_plan(mech, plan: Plan, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(t, q, measure) on a grid of step dt over the plan, by continuation from the start."""
    data = mujoco.MjData(mech.model)
    n = int(round(plan.duration / dt))
    ts = np.linspace(0.0, plan.duration, n + 1)
    qs = np.zeros((n + 1, mech.model.nq))
    ms = np.zeros(n + 1)
    q = mech.home
    for k, t in enumerate(ts):
        q = solve_ik(mech, data, plan.target(t), q, t)
        qs[k] = q
        ms[k] = asc_measure(mech, data, q)
    return ts, qs, ms


def crossings(mech, plan: Plan, dt: float = 0.01, tol: float = 1e-12) -> list[float]:
    """The times the plan crosses an ASC of the mechanism's actuated set: sign changes of
    :func:`asc_measure` on the grid, each refined by bisection to tol s (inverse kinematics
    from the grid solution at the bracket's start)."""
    ts, qs, ms = along_plan(mech, plan, dt)
    data = mujoco.MjData(mech.model)
    out = []
    for k in np.flatnonzero(np.sign(ms[:-1]) * np.sign(ms[1:]) < 0):
        a, b, fa, qa = ts[k], ts[k + 1], ms[k], qs[k]
        while b - a > tol:
            c = 0.5 * (a + b)
            qc = solve_ik(mech, data, plan.target(c), qa, c)
            fc = asc_measure(mech, data, qc)
            if np.sign(fc) == np.sign(fa):
                a, fa, qa = c, fc, qc
            else:
                b = c
        out.append(0.5 * (a + b))
    return out


def mechanism_plan(mech, trajectory) -> Plan:
    """The task site's plan from a scenario's [trajectory]: its first n_task components of
    start and velocity (x, y [, θ]) and its duration."""
    n = mech.n_task
    return Plan(tuple(trajectory.start[:n]), tuple(trajectory.velocity[:n]),
                float(trajectory.duration))
