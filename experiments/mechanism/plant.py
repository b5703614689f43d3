"""The MuJoCo plant and judge of a mechanism of system.mjcf, driven by a controller of the
contract (experiments.sim.contract_run.drive): the built-in numerical law
(experiments.mechanism.contract.NumericalLaw, what run_mechanism runs) or a user's.

Per simulator step k (h the file's timestep, D steps per tick, L steps of delay), as the
pair's contract loop (experiments/sim/contract_run.py):

1. at a tick k = i D: the observation (controller/contract.py's layout): every joint through
   ``[sensors]`` (:func:`controller.realtime.sensors.measure_joints`), the wrench slots with
   the closure's constraint forces of the current state (experiments/mechanism/contract.py),
   the torques applied in the step before; the controller's torques (length and finiteness
   checked by the supplier) clipped to ``[plant] torque_limit`` and queued for step i D + L;
2. the command of tick max(0, (k − L) // D) held over the step (ctrl of every motor), a
   sample every ``record_every`` steps (the state at the step's start), ``mj_step``;
3. the verdict of the new state: finite; no MuJoCo warning; one forward pass of a judge's
   MjData at the new state (with the torques of the step) for the ASC measure of the
   actuated set (route.asc_measure's Hadamard ratio) and its sign changes, the task
   deviation |x − x*| of the position (x* at MuJoCo's time), the closure residual max |Φ|,
   and the judge's F0 = vᵀ λ: MuJoCo's closure forces λ (efc_force) along v, the smallest
   right singular vector of the passive block Φ_Pᵀ = U Σ Vᵀ (the law's F0 is λ's component
   along the same direction; its sign is fixed by v's largest component being positive).

A crossing fails the run only when ``stop_at_crossing`` (the built-in law with method
"none", whose torques are unbounded there); for a user controller it is reported, as on the
pair. The F0 column is the law's own F0 (its diagnostic) with ``law_F0``, else the judge's;
``F0_judge`` is always the judge's. Everything else comes from MuJoCo's state.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from controller.errors import KinematicsError
from controller.realtime.clock import Clock, applied_tick, motor_limits
from controller.realtime.sensors import S_SIZE, joint_noise_table, measure_joints, sensor_params
from experiments.mechanism.contract import (
    N_WRENCH,
    check_mechanism_keys,
    mechanism_spec,
    plant_mechanism,
)
from experiments.mechanism.route import mechanism_plan
from experiments.sim.contract_run import TickedPlant, clock_ring

__all__ = ["MechanismPlant", "closure_state"]


def closure_state(mech, d: mujoco.MjData) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(Φ, Φ_q, λ) of the closure rows (route.constraint_rows' rows) from d's last forward
    pass: efc_pos, the dense efc_J and efc_force (the equality rows are MuJoCo's first
    d.ne: route._equality_rows)."""
    nv = mech.model.nv
    keep = mech._rows
    J = d.efc_J[: d.nefc * nv].reshape(d.nefc, nv)[keep]
    return d.efc_pos[keep].copy(), J, d.efc_force[keep].copy()


class MechanismPlant(TickedPlant):
    """The MuJoCo plant of a mechanism's scenario, advanced tick by tick (module text).

    Args:
        scenario: the resolved scenario (system.mjcf, [trajectory], [control] clock and
            params, [plant], [sensors]).
        mech: the nominal mechanism (the law's model; the spec is built from it).
        record_every: sample every this many steps.
        law_F0: the F0 column from the controller's diagnostic "F0" (the built-in law).
        stop_at_crossing: a crossing of the ASC ends the run as an error.
        table: build the spec's plan table (False: plan(t) on demand; the built-in law).
    """

    simulator = "MuJoCo"

    def __init__(self, scenario, mech, record_every: int = 4, law_F0: bool = False,
                 stop_at_crossing: bool = False, table: bool = True):  # fmt: skip
        self.scenario = scenario = check_mechanism_keys(scenario, mech)
        self.mech, self.pm = mech, plant_mechanism(scenario, mech)
        self.model = model = self.pm.model
        self.data = mujoco.MjData(model)
        self.meas = mujoco.MjData(model)
        self.plan = mechanism_plan(mech, scenario.trajectory)
        h = float(model.opt.timestep)
        self.n_steps = int(round(self.plan.duration / h))
        clock = Clock.of(scenario, h)
        self.D, self.L = clock.decimation, clock.delay_steps
        self.n_ticks = self.n_steps // self.D + 1
        self.spec = spec = mechanism_spec(mech, scenario, self.n_ticks, self.D * h, self.L * h,
                                          table=table)  # fmt: skip
        self.nj, self.na = spec.n_joints, spec.n_actuated
        self.lim = motor_limits(scenario, spec.actuated)
        self.every = max(1, int(record_every))
        self.law_F0, self.stop_at_crossing = law_F0, stop_at_crossing
        self.sp = sensor_params(scenario.sensors, 1.0 / spec.period_s)
        self.jnoise = joint_noise_table(scenario.sensors, self.n_ticks, self.nj)
        self.slc = spec.obs_slices
        self.sid = model.site(mech.task_site).id
        self.P = self.pm.dofs(self.pm.passive)
        self.h = h
        self.motor_dofs = mech.dofs(mech.actuated)
        self.gear = model.actuator_gear[: self.na, 0].copy()
        self.active_index: int | None = None
        self.f0_index: int | None = None
        """With law_F0: the index of the controller's diagnostic "F0" (set by the caller)."""

    @property
    def done(self) -> bool:
        """True after the motion's last step (the law is not asked at the final state, as in
        run_mechanism) or once the run failed."""
        return self.error is not None or self.k >= self.n_steps

    @property
    def time(self) -> float:
        return float(self.data.time)

    # -- the judge ---------------------------------------------------------------------------
    def _judge(self) -> float:
        """Forward the judge's MjData at data's state and ctrl: the ASC measure (returned),
        and self.dev, self.phi_max, self.lam, self.f0_judge of that state."""
        d, m = self.data, self.meas
        m.qpos[:], m.qvel[:], m.ctrl[:], m.time = d.qpos, d.qvel, d.ctrl, d.time
        mujoco.mj_forward(self.model, m)
        phi, J, lam = closure_state(self.pm, m)
        x = m.site_xpos[self.sid, :2]
        self.dev = float(np.linalg.norm(self.plan.target(d.time)[:2] - x))
        self.phi_max = float(np.max(np.abs(phi))) if phi.size else 0.0
        self.lam = lam
        Pb = J[:, self.P]
        if Pb.shape[0] != Pb.shape[1] or Pb.size == 0:  # (more motors than dof: no ASC)
            self.f0_judge = math.nan
            return math.nan
        _, _, Vt = np.linalg.svd(Pb.T)
        v = Vt[-1]
        v = v if v[int(np.argmax(np.abs(v)))] >= 0 else -v
        self.f0_judge = float(v @ lam)
        norms = np.linalg.norm(Pb, axis=0)
        return float(np.linalg.det(Pb) / max(float(np.prod(norms)), 1e-300))

    def _peaks(self) -> None:
        self.peak_dev = max(self.peak_dev, self.dev)
        self.peak_phi = max(self.peak_phi, self.phi_max)
        if math.isfinite(self.f0_judge):
            self.peak_f0_judge = max(self.peak_f0_judge, abs(self.f0_judge))

    # -- the loop ----------------------------------------------------------------------------
    def reset(self, n_diag: int = 0) -> None:
        """The start state (the plant's closed chain at x*(0), moving with ẋ*(0)), empty
        buffers, the sensors' state. A plan out of the plant's reach fails the run here."""
        from experiments.mechanism.law import start_state

        model, data = self.model, self.data
        mujoco.mj_resetData(model, data)
        self.k, self.error = 0, None
        self.rows: list[tuple] = []
        self.crossings: list[float] = []
        self.peak_cmd = np.zeros(self.na)
        self.peak_app = np.zeros(self.na)
        self.saturated = np.zeros(self.na)
        self.calls = 0
        self.peak_dev = self.peak_phi = self.peak_f0_judge = self.peak_F0 = 0.0
        self.energy = self.net_work = 0.0
        self.ring = np.zeros((clock_ring(self.D, self.L), self.na))
        self.tick_cmd = np.zeros((self.n_ticks, self.na))
        self.tick_diag = np.full((self.n_ticks, n_diag), np.nan)
        self.sst = np.zeros(max(S_SIZE, 3 * self.nj + 1))
        self.obs = np.zeros(self.spec.n_obs)
        self.q_meas, self.dq_meas = np.zeros(self.nj), np.zeros(self.nj)
        self.wrench = np.zeros(N_WRENCH)
        self.sample_s = 0.0
        self.lam = np.zeros(0)
        try:
            q0, qd0 = start_state(self.pm, self.plan)
        except KinematicsError as exc:
            self.error = str(exc)
            return
        data.qpos[:], data.qvel[:] = q0, qd0
        mujoco.mj_forward(model, data)
        self.m_prev = self._judge()
        self._peaks()

    def observe(self) -> np.ndarray:
        """The flat observation of the current tick (a view, valid until the next call)."""
        d, slc, obs = self.data, self.slc, self.obs
        i = min(self.k // self.D, self.n_ticks - 1)
        measure_joints(i, d.qpos.copy(), d.qvel.copy(), self.sp, self.sst, self.jnoise,
                       self.q_meas, self.dq_meas)  # fmt: skip
        n = min(N_WRENCH, self.lam.size)
        self.wrench[:] = 0.0
        self.wrench[:n] = self.lam[:n]
        obs[0], obs[1] = float(i), i * self.spec.period_s
        obs[slc["q"]] = self.q_meas
        obs[slc["dq"]] = self.dq_meas
        obs[slc["wrench"]] = self.wrench
        obs[slc["tau_applied"]] = d.ctrl[: self.na] if self.k else 0.0
        if self.spec.privileged:
            obs[slc["q_true"]] = d.qpos
            obs[slc["dq_true"]] = d.qvel
        return obs

    def advance(self, tau_cmd: np.ndarray, diag: np.ndarray | None = None) -> None:
        """Queue the tick's command (clipped to the motors) and step MuJoCo to the next tick,
        judging every step."""
        i = self.k // self.D
        tau_app = np.clip(tau_cmd, -self.lim, self.lim)
        self.saturated += np.abs(tau_cmd) > self.lim
        self.peak_cmd = np.maximum(self.peak_cmd, np.abs(tau_cmd))
        self.peak_app = np.maximum(self.peak_app, np.abs(tau_app))
        self.calls += 1
        R = self.ring.shape[0]
        self.ring[i % R] = tau_app
        self.tick_cmd[i] = tau_cmd
        if diag is not None and diag.size:
            self.tick_diag[i] = diag
        f0_law = math.nan
        if self.law_F0 and diag is not None and self.f0_index is not None:
            f0_law = float(diag[self.f0_index])
            self.peak_F0 = max(self.peak_F0, abs(f0_law))
        model, data = self.model, self.data
        warn = data.warning.number  # (a view: MuJoCo's warning counters)
        stop = min((i + 1) * self.D, self.n_steps)
        k = self.k
        while k < stop:
            data.ctrl[: self.na] = self.ring[applied_tick(k, self.L, self.D) % R]
            if k % self.every == 0:
                f0 = f0_law if self.law_F0 else self.f0_judge
                self.rows.append((data.time, data.qpos.copy(), data.ctrl[: self.na].copy(),
                                  f0, self.f0_judge, self.dev, self.phi_max, i))  # fmt: skip
            t0 = data.time
            mujoco.mj_step(model, data)
            k += 1
            # ∫ Σ |τ q̇| dt and ∫ Σ τ q̇ dt of the motors over the step (q̇ at its end)
            w = data.ctrl[: self.na] * self.gear * data.qvel[self.motor_dofs]
            self.energy += float(np.sum(np.abs(w))) * self.h
            self.net_work += float(np.sum(w)) * self.h
            if not (np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel))):
                self.error = f"MuJoCo state is not finite at t = {data.time:.4f} s"
                break
            if np.any(warn > 0):
                warned = np.flatnonzero(warn > 0)
                # (MuJoCo resets the state of an unstable step: the time is the step's own)
                self.error = (f"MuJoCo warning {mujoco.mjtWarning(int(warned[0])).name} in the "
                              f"step from t = {t0:.4f} s (the simulation is unstable)")  # fmt: skip
                break
            m = self._judge()
            self._peaks()
            if self.m_prev * m < 0:
                self.crossings.append(float(data.time))
                if self.stop_at_crossing:
                    mech = self.mech
                    self.error = (
                        f"the mechanism crossed the ASC of {'-'.join(mech.actuated)} at "
                        f"t = {data.time:.4f} s with method 'none', which has no bound: its "
                        f"torques grow without limit as the chain nears the ASC, and the run "
                        f"stops there (peak |tau| in the steps before: "
                        f"{self.peak_cmd.max():.4g})"
                    )
                    break
            self.m_prev = m
        self.k = k

    def result(self, name: str, diagnostics: tuple[str, ...]):
        """The run as a MechanismRun (experiments.mechanism.run)."""
        from experiments.mechanism.result import MechanismRun

        rows, na, nq = self.rows, self.na, self.model.nq
        ticks = np.array([r[7] for r in rows], dtype=np.int64)
        col = lambda j: np.array([r[j] for r in rows])  # noqa: E731
        diag = {f"diag_{dn}": self.tick_diag[ticks, m] for m, dn in enumerate(diagnostics)}
        diag.update({f"tau_cmd_{j}": self.tick_cmd[ticks, m]
                     for m, j in enumerate(self.spec.actuated)})  # fmt: skip
        return MechanismRun(
            col(0), col(1).reshape(len(rows), nq), col(2).reshape(len(rows), na), col(3),
            col(5), col(6), self.error is None, self.error, self.crossings,
            float(self.peak_app.max(initial=0.0)),
            self.peak_F0 if self.law_F0 else self.peak_f0_judge, self.peak_dev,
            F0_judge=col(4), max_abs_F0_judge=self.peak_f0_judge,
            max_closure=self.peak_phi, controller=name, controller_ticks=self.calls,
            control_period_s=self.spec.period_s, extra=diag,
            max_abs_torque_joint=dict(zip(self.spec.actuated, map(float, self.peak_app),
                                          strict=True)),
            max_abs_commanded_joint=dict(zip(self.spec.actuated, map(float, self.peak_cmd),
                                             strict=True)),
            saturated_fraction=dict(zip(self.spec.actuated,
                                        map(float, self.saturated / max(1, self.calls)),
                                        strict=True)),
            plant=self.scenario.plant, mech=self.mech, scenario=self.scenario,
            energy_J=self.energy, net_work_J=self.net_work,
        )
