"""Method "switch": actuation-set switching near an ASC (paper section 7, remedy ii).

The chain is driven by its nominal non-redundant set (``control.actuated``) with the plain PD
law (no deviation). Near an ASC of the active set the torques grow like 1/c, where c is the
inverse condition number of the scaled 9x9 matrix [B_S | Φ_qᵀ] (:mod:`controller.conditioning`).
The law therefore hands over to another non-redundant set, with hysteresis (c_off < c_on from
``control.switch_thresholds``), evaluated at every call of the law:

* active = nominal and c_nominal < c_off: switch to the candidate with the largest c;
* active = another set: back to the nominal set as soon as c_nominal > c_on; if instead the
  active set's own c falls below c_off, switch to the best other candidate;
* a set is taken only if its c ≥ c_on; if no candidate qualifies the run stops with an
  ActuationError (the method cannot cover this ASC with these candidates).

So the active set always has c ≥ c_off at the states where it is solved, and a set left at
c < c_off is re-entered only at c > c_on: no chattering on a slowly varying c. The motion is
the same for every set (the same q̈ from the PD command); only the torques and the wrist
forces λ differ. At a switch the torques therefore jump: each event records the jump
τ_new - τ_old per joint, both solved at the same state.

Candidates are ``control.switch_sets`` ("all": the other 19 non-redundant sets). The torques
are laid out on the union of the nominal and candidate joints (zero on the joints passive at a
sample), which is also the set of MuJoCo motors of the run. Decisions not in the paper: the
measure c, the thresholds, "largest c" as the choice (the paper: "an optimisation may choose
the new set").
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from controller.actuation import NONREDUNDANT_SETS, ActuationSet, selection_matrix
from controller.asc import all_crossings
from controller.compiled import scalar
from controller.conditioning import inverse_condition
from controller.dynamics import bias, constraint_jacobian, mass_matrix
from controller.errors import ActuationError, ScenarioError, SimulationError
from controller.law import PAPER_SET, ASCLaw, LawOutput, _axial_force
from controller.params import Scenario

__all__ = ["SwitchOutput", "SwitchLaw", "candidate_sets"]


@dataclass(frozen=True)
class SwitchOutput(LawOutput):
    """A law output with the set that produced it."""

    active: str
    """Name of the active set, e.g. "L1-L2-R3"."""
    conditioning: float
    """c of the active set at this state (dimensionless)."""


def candidate_sets(scenario: Scenario) -> tuple[ActuationSet, ...]:
    """The candidate sets of ``control.switch_sets`` without the nominal set."""
    nominal = ActuationSet(tuple(scenario.control.actuated))
    spec = scenario.control.switch_sets
    sets = NONREDUNDANT_SETS if spec == "all" else tuple(ActuationSet.parse(s) for s in spec)
    out = tuple(S for S in sets if S != nominal)
    if not out:
        raise ScenarioError(f"control.switch_sets has no set other than the nominal {nominal}")
    return out


class SwitchLaw(ASCLaw):
    """The PD law on the nominal set, handing over to a better-conditioned set near its ASCs.

    Stateful: construct one per run (the active set and the switch events live here).
    """

    full_jacobi: bool = False
    """The compiled kernel's measure (controller/compiled/switching.py): False, the certified
    one (the same decisions, c to 1e-13); True, the full Jacobi of every set at every call
    (the kernel before issue 28), the reference of tests/test_switch_conditioning.py."""

    def __init__(self, scenario: Scenario):
        super().__init__(scenario)
        self.nominal = self.S
        if self.nominal.redundant:
            raise ScenarioError(f"method 'switch' needs a 3-joint nominal set, got {self.S.name}")
        self.candidates = candidate_sets(scenario)
        union = set(self.nominal.joints).union(*(S.joints for S in self.candidates))
        self.S = ActuationSet(tuple(union))
        """The union of all candidate joints: the torque layout and MuJoCo's motors."""
        self.c_off, self.c_on = (float(x) for x in scenario.control.switch_thresholds)
        self._col = {j: i for i, j in enumerate(self.S.joints)}
        self._sets = (self.nominal, *self.candidates)
        """The sets in the compiled kernel's order (their index in buf[BUF_SET])."""
        self.monitored = self.nominal  # its crossings are reported; switching handles them
        self.asc_verdict = False
        plan_dt = min(scenario.sim.plan_timestep, 0.01)
        self.t_asc_nominal = all_crossings(
            self.sys, self.plan.times(plan_dt), lambda tt: self.plan.joints(tt)[0], (self.nominal,)
        )[self.nominal.name]
        self.reset()

    def reset(self) -> None:
        """Back to the nominal set with no events (the state at t = 0)."""
        self.active = self.nominal
        self.events: list[dict[str, object]] = []

    # --- one evaluation ---------------------------------------------------------------
    def evaluate(self, t: float, thR, dthR) -> SwitchOutput:
        """Torques (union layout) and diagnostics at (t, θR, θ̇R); may switch the active set.

        Raises:
            KinematicsError: the left arm cannot close the chain.
            ActuationError: no candidate set is well-conditioned (c ≥ c_on) when one is needed.
        """
        thR = [float(v) for v in thR]
        dthR = [float(v) for v in dthR]
        if not all(math.isfinite(v) for v in (*thR, *dthR)):
            raise SimulationError(f"the state θR, θ̇R is not finite at t = {t:.4f} s")
        alpha = self.command(t, thR, dthR)
        q, dq, ddq = scalar.chain_from_right(self.sys, thR, dthR, alpha, self.sigma_L, t)
        self._phi = constraint_jacobian(self.sys, np.array(q))  # Φ_q of this state, shared
        c = self._select(t, q, dq, ddq)
        tau, lam = self._solve(self.active, t, q, dq, ddq)
        F0 = _axial_force(q, lam)
        return SwitchOutput(
            tau, lam, F0, F0, False, alpha, np.zeros(3),
            np.array(q), np.array(dq), np.array(ddq), active=self.active.name, conditioning=c,
        )  # fmt: skip

    def conditioning(self, S: ActuationSet, q) -> float:
        """c_S(q), dimensionless (Φ_q of the state being evaluated)."""
        return float(inverse_condition(self.sys, S, np.asarray(q, dtype=float), self._phi))

    def _select(self, t, q, dq, ddq) -> float:
        c_act = self.conditioning(self.active, q)
        if self.active == self.nominal:
            if c_act >= self.c_off:
                return c_act
            return self._switch(t, q, dq, ddq, c_act, self.candidates)
        c_nom = self.conditioning(self.nominal, q)
        if c_nom > self.c_on:
            self._record(t, self.nominal, c_act, c_nom, q, dq, ddq)
            return c_nom
        if c_act < self.c_off:
            others = tuple(S for S in self.candidates if S != self.active)
            return self._switch(t, q, dq, ddq, c_act, others)
        return c_act

    def _switch(self, t, q, dq, ddq, c_act: float, options) -> float:
        scores = [(self.conditioning(S, q), i) for i, S in enumerate(options)]
        c_best, i = max(scores) if scores else (0.0, -1)
        if c_best < self.c_on:
            raise ActuationError(
                f"{self.active.name} is near an ASC at t = {t:.4f} s (c = {c_act:.3g} < "
                f"c_off = {self.c_off:g}) and no candidate set has c >= c_on = {self.c_on:g} "
                f"(best {c_best:.3g})"
            )
        self._record(t, options[i], c_act, c_best, q, dq, ddq)
        return c_best

    def _record(self, t, new: ActuationSet, c_old: float, c_new: float, q, dq, ddq) -> None:
        tau_old, _ = self._solve(self.active, t, q, dq, ddq)
        tau_new, _ = self._solve(new, t, q, dq, ddq)
        self.events.append(
            {
                "t_s": float(t),
                "from": self.active.name,
                "to": new.name,
                "c_from": float(c_old),
                "c_to": float(c_new),
                "torque_jump_Nm": {
                    j: float(tau_new[k] - tau_old[k]) for j, k in self._col.items()
                },
            }
        )
        self.active = new

    def _solve(self, S: ActuationSet, t, q, dq, ddq) -> tuple[np.ndarray, np.ndarray]:
        """Torques of S in the union layout and λ, at a state and consistent acceleration."""
        if S == PAPER_SET:  # the paper's route with F0 of eq. 57 (as method "none")
            K1, K2, K3, K0, z = scalar.h0_terms(self.sys, q, dq)
            H0 = K1 * ddq[3] + K2 * ddq[4] + K3 * ddq[5] + K0
            if z == 0.0:
                raise ActuationError(f"ASC of {S.name} at t = {t:.4f} s: sin θ3R = 0")
            F0 = H0 / (self.sys.a2 * self.sys.a3 * z)
            tau_S, lam = scalar.paper_route(self.sys, q, dq, ddq, F0)
            tau_S, lam = np.array(tau_S), np.array(lam)
        else:  # (*) of controller.actuation, square: one solve with the state's Φ_q
            qa = np.asarray(q)
            b = mass_matrix(self.sys, qa) @ np.asarray(ddq) + bias(self.sys, qa, np.asarray(dq))
            try:
                x = np.linalg.solve(np.hstack([selection_matrix(S), self._phi.T]), b)
            except np.linalg.LinAlgError:
                raise ActuationError(
                    f"torque solve of {S.name} is singular at t = {t:.4f} s"
                ) from None
            tau_S, lam = x[:3], x[3:]
        if not np.all(np.isfinite(tau_S)):
            raise ActuationError(f"torques of {S.name} are not finite at t = {t:.4f} s")
        tau = np.zeros(len(self.S.joints))
        tau[[self._col[j] for j in S.joints]] = tau_S
        return tau, np.asarray(lam, dtype=float)

    # --- the compiled kernel (controller/compiled/switching.py) ---------------------------
    def kernel_mirrored(self) -> bool:
        """Exactly this class (a subclass runs its Python law), with the union of its sets
        in the kernel's N_TAU_MAX motors and its sets in its MAX_SETS."""
        from controller.compiled.chain import MAX_SETS, N_TAU_MAX

        return (type(self) is SwitchLaw and len(self.S.joints) <= N_TAU_MAX
                and len(self._sets) <= MAX_SETS)  # fmt: skip

    def kernel_pack(self, p: np.ndarray, put) -> None:
        """Kind "switch" and its table: the number of sets (the nominal first), c_off, c_on,
        the measure (1.0: :attr:`full_jacobi`), then per set its rows of q (3), its columns in
        the union (3), 1.0 for L1-L2-R1."""
        from controller.compiled.chain import _KIND, _OMETH
        from controller.compiled.reference import KIND_SWITCH

        p[_KIND] = KIND_SWITCH
        rows = [(*S.indices, *(self._col[j] for j in S.joints), 1.0 if S == PAPER_SET else 0.0)
                for S in self._sets]  # fmt: skip
        measure = 1.0 if self.full_jacobi else 0.0
        p[_OMETH] = put(np.r_[len(rows), self.c_off, self.c_on, measure, np.ravel(rows)])

    def kernel_output(self, out: LawOutput, row: np.ndarray) -> SwitchOutput:
        """The row's SwitchOutput: the active set of buf[BUF_SET], c of buf[BUF_COND]."""
        from controller.compiled.chain import BUF_COND, BUF_SET

        return SwitchOutput(**vars(out), active=self._sets[int(row[BUF_SET])].name,
                            conditioning=float(row[BUF_COND]))  # fmt: skip

    def kernel_sync(self, buf: np.ndarray) -> None:
        """The kernel's active set and events (its event rows: t, from, to, c_from, c_to, the
        torque jump per motor) into :attr:`active` and :attr:`events`."""
        from controller.compiled.chain import BUF_EVENTS, BUF_SET, EVENT_SIZE

        super().kernel_sync(buf)
        self.active = self._sets[int(buf[BUF_SET])]
        cols = list(self._col.items())
        events = []
        for m in range(int(buf[BUF_EVENTS])):
            e = buf[BUF_EVENTS + 1 + EVENT_SIZE * m: BUF_EVENTS + 1 + EVENT_SIZE * (m + 1)]
            events.append({"t_s": float(e[0]), "from": self._sets[int(e[1])].name,
                           "to": self._sets[int(e[2])].name, "c_from": float(e[3]),
                           "c_to": float(e[4]),
                           "torque_jump_Nm": {j: float(e[5 + k]) for j, k in cols}})  # fmt: skip
        self.events = events

    # --- results ------------------------------------------------------------------------
    def extra_columns(self, outputs: list[LawOutput]) -> dict[str, np.ndarray]:
        """active_set (name per sample) and conditioning (c of the active set)."""
        if not outputs or not all(isinstance(o, SwitchOutput) for o in outputs):
            return {}
        return {
            "active_set": np.array([o.active for o in outputs]),
            "conditioning": np.array([o.conditioning for o in outputs]),
        }

    def kernel_columns(self, rows: np.ndarray) -> dict[str, np.ndarray]:
        """extra_columns of kernel rows: the set of buf[BUF_SET] and c of buf[BUF_COND] of
        each row, as :meth:`kernel_output` reads them (the same arrays, dtype included)."""
        from controller.compiled.chain import BUF_COND, BUF_SET

        if len(rows) == 0:
            return {}
        names = [S.name for S in self._sets]
        return {
            "active_set": np.array([names[int(i)] for i in rows[:, BUF_SET]]),
            "conditioning": rows[:, BUF_COND].astype(float),
        }

    def extra_summary(self) -> dict[str, object]:
        jumps = [abs(v) for e in self.events for v in e["torque_jump_Nm"].values()]
        used = [self.nominal.name]
        for e in self.events:
            if e["to"] not in used:
                used.append(str(e["to"]))
        return {
            "nominal_set": self.nominal.name,
            "t_asc_nominal_s": [round(x, 9) for x in self.t_asc_nominal],
            "switch_thresholds": [self.c_off, self.c_on],
            "switch_candidates": [S.name for S in self.candidates],
            "sets_used": used,
            "switch_times_s": [e["t_s"] for e in self.events],
            "switch_events": list(self.events),
            "max_abs_torque_jump_Nm": max(jumps) if jumps else 0.0,
        }

