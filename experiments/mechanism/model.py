"""A mechanism from a user's MJCF file, checked part by part (docs/mechanisms.md).

What the file must contain:

- hinge and slide joints only (every joint one degree of freedom; no free or ball joint), so
  qpos and qvel have the same coordinates;
- at least one active equality constraint of type ``weld`` or ``connect`` that closes a loop
  (its rows of the constraint Jacobian are not all zero);
- motors (actuators with a joint transmission) on the actuated joints, one per joint: one
  per degree of freedom of the closed chain, or more (a redundantly actuated chain, method
  ``redundant`` only: experiments.mechanism.law.evaluate_redundant);
- a site that names the task point (default ``task``), whose planned motion the
  ``[trajectory]`` gives: position (x, y) for a chain of two degrees of freedom, position and
  orientation (x, y, θ) for three;
- optionally a keyframe ``home`` close to the assembled start (else qpos0); the numerical
  inverse kinematics closes the chain from there.

Each missing part is one :class:`controller.errors.ScenarioError` naming the file and what is
missing.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from controller.errors import ScenarioError

__all__ = ["Mechanism", "load_mechanism", "check_method", "check_scenario", "TASK_SITE"]

TASK_SITE = "task"
"""The default name of the task site."""

_CLOSING = (mujoco.mjtEq.mjEQ_WELD, mujoco.mjtEq.mjEQ_CONNECT)


@dataclass
class Mechanism:
    """A checked mechanism: its model, the joints, which are actuated, the task site."""

    path: Path
    model: mujoco.MjModel
    joints: tuple[str, ...]
    """Every joint, in qpos order."""
    actuated: tuple[str, ...]
    """The joints with a motor, in actuator order."""
    passive: tuple[str, ...]
    """The other joints, in qpos order."""
    task_site: str
    home: np.ndarray
    """The start guess of qpos (keyframe "home", else qpos0)."""
    dof: int | None = None
    """The closed chain's degrees of freedom (None: one per motor); fewer than the motors for
    a redundantly actuated chain."""

    @property
    def n_task(self) -> int:
        """Task coordinates: 2 (x, y) for a chain of two degrees of freedom, 3 (x, y, θ) for
        three."""
        return len(self.actuated) if self.dof is None else self.dof

    @property
    def redundant(self) -> bool:
        """More motors than degrees of freedom (method "redundant" only)."""
        return len(self.actuated) > self.n_task

    def dofs(self, names) -> np.ndarray:
        """The dof addresses of the joints names, read-only (looked up once per tuple of
        names: the laws ask at every step)."""
        key = tuple(names)
        cache = self.__dict__.setdefault("_dofs", {})
        out = cache.get(key)
        if out is None:
            out = np.array([int(self.model.joint(n).dofadr[0]) for n in key], dtype=np.int64)
            out.setflags(write=False)
            cache[key] = out
        return out

    @property
    def task_site_id(self) -> int:
        """The task site's id in model (looked up once)."""
        sid = self.__dict__.get("_task_site_id")
        if sid is None:
            sid = self.__dict__["_task_site_id"] = int(self.model.site(self.task_site).id)
        return sid


def _sides(model: mujoco.MjModel, i: int) -> tuple[int, int]:
    """The bodies of equality constraint i's two sides (its sites' bodies for site-based
    constraints)."""
    ids = (int(model.eq_obj1id[i]), int(model.eq_obj2id[i]))
    if mujoco.mjtObj(int(model.eq_objtype[i])) == mujoco.mjtObj.mjOBJ_SITE:
        return tuple(int(model.site_bodyid[k]) for k in ids)  # type: ignore[return-value]
    return ids


def load_mechanism(path: str | Path, task_site: str = TASK_SITE) -> Mechanism:
    """Read and check a mechanism file (module text).

    Raises:
        ScenarioError: the file is missing, not valid MJCF, or lacks a part.
    """
    path = Path(path)
    if not path.is_file():
        raise ScenarioError(f"{path}: no such mechanism file")
    try:
        spec = mujoco.MjSpec.from_file(str(path))
        spec.option.jacobian = mujoco.mjtJacobian.mjJAC_DENSE
        model = spec.compile()
    except (ValueError, mujoco.FatalError) as exc:
        raise ScenarioError(f"{path}: not a valid MJCF model: {str(exc).strip()}") from None
    names = tuple(model.joint(i).name for i in range(model.njnt))
    if not names:
        raise ScenarioError(f"{path}: no joints")
    for i, n in enumerate(names):
        kind = mujoco.mjtJoint(model.jnt_type[i])
        if kind not in (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE):
            raise ScenarioError(
                f"{path}: joint {n!r} is a {kind.name[6:].lower()} joint; a mechanism has "
                "hinge and slide joints only"
            )
        if not n:
            raise ScenarioError(f"{path}: joint {i} has no name; every joint needs one")
    closing = [i for i in range(model.neq)
               if mujoco.mjtEq(int(model.eq_type[i])) in _CLOSING and model.eq_active0[i]]
    if not closing:
        raise ScenarioError(
            f"{path}: no equality constraint closes a loop (an active <weld> or <connect> "
            "in <equality>)"
        )
    for i in closing:
        b1, b2 = _sides(model, i)
        if b1 == b2:
            raise ScenarioError(
                f"{path}: equality constraint {model.eq(i).name or i!r} does not close a "
                f"chain: both its sides are on body {model.body(b1).name!r}"
            )
    motors = []
    for a in range(model.nu):
        if mujoco.mjtTrn(int(model.actuator_trntype[a])) != mujoco.mjtTrn.mjTRN_JOINT:
            raise ScenarioError(
                f"{path}: actuator {model.actuator(a).name or a!r} does not act on a joint; "
                "a mechanism's motors are joint actuators"
            )
        motors.append(names[int(model.actuator_trnid[a, 0])])
    if not motors:
        raise ScenarioError(f"{path}: no motor (an <actuator> <motor joint=...> per actuated "
                            "joint)")  # fmt: skip
    if len(set(motors)) != len(motors):
        raise ScenarioError(f"{path}: two motors on one joint ({motors})")
    try:
        model.site(task_site)
    except KeyError:
        raise ScenarioError(
            f"{path}: no site named {task_site!r} (the task point; system.task_site names "
            "another)"
        ) from None
    home = model.qpos0.copy()
    for k in range(model.nkey):
        if model.key(k).name == "home":
            home = model.key_qpos[k].copy()
    mech = Mechanism(path, model, names, tuple(motors),
                     tuple(n for n in names if n not in motors), task_site, home)  # fmt: skip
    from experiments.mechanism.route import ROW_TOL, _equality_rows, constraint_rows

    # the rows that are not a planar chain's zero rows: nonzero at the start guess or at one
    # of three seeded poses near it (a start guess with straight links zeroes real rows too)
    data = mujoco.MjData(model)
    rng = np.random.default_rng(0)
    poses = [home] + [home + rng.normal(0.0, 0.3, model.nq) for _ in range(3)]
    norms = None
    for qk in poses:
        data.qpos[:] = qk
        eq = _equality_rows(model, data)
        Jk = data.efc_J[: data.nefc * model.nv].reshape(data.nefc, model.nv)[eq]
        nk = np.linalg.norm(Jk, axis=1)
        norms = nk if norms is None else np.maximum(norms, nk)
    mech._rows = np.flatnonzero(norms > ROW_TOL * max(float(norms.max(initial=0.0)), 1e-300))
    data.qpos[:] = home
    _, J = constraint_rows(mech, data)
    if J.shape[0] == 0:
        raise ScenarioError(
            f"{path}: the equality constraints do not close a chain (their rows of the "
            "constraint Jacobian are all zero at the start pose)"
        )
    # the chain's degrees of freedom: nv - the generic rank of Φ_q (the largest at the start
    # pose and three seeded poses near it: the start guess may itself be a singular pose)
    rank = 0
    for qk in poses:
        data.qpos[:] = qk
        _, Jk = constraint_rows(mech, data)
        sv = np.linalg.svd(Jk, compute_uv=False)
        rank = max(rank, int(np.sum(sv > 1e-9 * sv[0])) if sv.size else 0)
    dof = model.nv - rank
    if dof not in (2, 3):
        raise ScenarioError(
            f"{path}: the closed chain has {dof} degree{'s' if dof != 1 else ''} of freedom; "
            "the numerical route takes a chain of 2 or 3 (task x, y or x, y, θ)"
        )
    if len(motors) < dof:
        raise ScenarioError(
            f"{path}: {len(motors)} motor{'s' if len(motors) != 1 else ''} but the closed "
            f"chain has {dof} degrees of freedom: an under-actuated chain is not taken (at "
            "least one motor per degree of freedom)"
        )
    mech.dof = dof
    return mech


def check_method(mech: Mechanism, method: str) -> None:
    """A redundantly actuated chain (more motors than degrees of freedom) takes method
    "redundant" only: "none" and "paper" solve one torque per degree of freedom.

    Raises:
        ScenarioError: one line naming the fix.
    """
    if mech.redundant and method != "redundant":
        raise ScenarioError(
            f"{mech.path}: {len(mech.actuated)} motors ({'-'.join(mech.actuated)}) on a chain "
            f"of {mech.n_task} degrees of freedom: method {method!r} takes one motor per "
            'degree of freedom; use control.method = "redundant" (weighted minimum-norm '
            "torques) or remove a motor"
        )


def check_scenario(scenario) -> Mechanism:
    """The mechanism of a scenario's system.mjcf, checked, with its plan in reach at 21
    instants (experiments.mechanism.route.solve_ik by continuation).

    Raises:
        ScenarioError: a part is missing, or the plan is out of reach (naming the time).
    """
    from controller.errors import KinematicsError
    from experiments.mechanism.route import mechanism_plan, solve_ik

    mech = load_mechanism(scenario.system.mjcf, scenario.system.task_site)
    if getattr(scenario.control, "controller", None) is None:
        check_method(mech, scenario.control.method)
    plan = mechanism_plan(mech, scenario.trajectory)
    data = mujoco.MjData(mech.model)
    q = mech.home
    try:
        for t in np.linspace(0.0, plan.duration, 21):
            q = solve_ik(mech, data, plan.target(float(t)), q, float(t))
    except KinematicsError as exc:
        raise ScenarioError(f"the planned motion is not feasible: {exc}") from None
    return mech
