"""Method "consistent": a planned passage through the ASC that satisfies eq. 49 (remedy iii).

For L1-L2-R1 the object's moment balance reads (eq. 49, :mod:`controller.f0`)

    H0 := K1 θ̈1R + K2 θ̈2R + K3 θ̈3R + K0 = a2 a3 F0 sin θ3R,

so at the ASC sin θ3R = 0 a finite F0 exists only if H0 = 0 there: the *dynamic consistency
condition* (as for parallel robots, Briot & Arakelian, IJRR 2008; Ider, MMT 2005). On the
planned motion H0(t_c) ≠ 0 (gravity: K0 ≈ -a2 m3 b3 g cos θb), which is why F0 = H0/(a2 a3 z)
blows up. The paper bounds F0 instant by instant (eq. 58) and lets the chain sag; here the plan
itself is corrected, before the run, so that it meets the condition.

Correction (one per ASC crossing t_c of the plan, in the chain's coordinates θR):

    θR(t) = θR*(t) + β (d1, d2, 0) b(s),   s = (t - t_c) / W,   b(s) = (1 - s²)³ (|s| < 1), 0 else.

* b, b', b'' vanish at s = ±1: the corrected plan is C2 and equals the plan outside the window
  [t_c - W, t_c + W]; its accelerations are continuous.
* θ3R is not corrected, so z = sin θ3R is exactly the planned one: the crossing stays at t_c with
  the planned rate ż, and no new zero of z appears in the window (a correction that moved θ3R
  could create crossings with H0 ≠ 0).
* d = (K1/w1, K2/w2)/‖·‖ at t_c (weights Ŵ_R of eq. 52): the direction in which a given change
  of H0 costs the least weighted acceleration Σ w_i δ̈_i², as eq. 56 chooses α̂.
* b'(0) = 0 and b''(0) = -6/W² (in t), so at t_c the velocity is the planned one and
      H0_c(t_c) = K(q_c)·(θ̈R*(t_c) - 6 β d / W²) + K0(q_c, q̇*) = 0,      q_c = q(θR* + β d),
  one scalar equation for β: Newton from the linear estimate β0 = H0*(t_c) W² / (6 K·d).

Why this shape (estimate with H0* ≈ H and K·d ≈ κ constant over the window, z ≈ ż (t - t_c)):
H0_c(t) ≈ H + κ β d-part b''(s)/W² = H r(s) with r(s) = 1 - b''(s)/b''(0) = 6 s² - 5 s⁴, hence

    F0_c(t) ≈ H (6 s - 5 s³) / (a2 a3 ż W),   max |F0_c| ≈ 2.53 |H| / (a2 a3 |ż| W) at s² = 2/5,

finite through the ASC (F0_c(t_c) = 0) and bounded in the window by about 2.5 times the F0 of
the uncorrected plan at a distance W from the ASC. The planned deviation is largest at t_c,
|β|, and grows like W²: the window trades the deviation (∝ W²) against the peak F0 and torques
(∝ 1/W). W is found so that the planned peak |P - P*| equals ``control.consistent_deviation``
(secant on log W; each step solves β anew).

Robustness: under feedback the actual crossing differs slightly from t_c and the commanded H0
contains the PD terms, so H0 at the actual zero of z is small but not exactly 0, and F0 of
eq. 57 has a narrow spike of height ~ H0_residual / (a2 a3 |z|) there. Guard (not in the paper):
inside each window F0 is clipped to ±F0* with F0* = GUARD_FACTOR × (planned peak |F0_c|), and
the clipped F0 enters eq. 49 through the deviations of eq. 56, as in the paper's method. The
clip leaves F0 unchanged wherever |F0| ≤ F0* (so α̂ = 0 there), i.e. everywhere on a motion
that tracks the plan. Decision: not eq. 58 itself, because eq. 58 changes F0 everywhere in the
window (by (F0/2F0*)², 6 % at F0* = 2 × the peak), and the accumulated α̂ moved the actual
crossing by ~1 ms and produced exactly the spike the guard is meant to prevent (measured:
|F0| 290 N one sample before the crossing with eq. 58 at 4 × the peak as the guard).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from controller.asc import all_crossings
from controller.compiled import scalar
from controller.errors import KinematicsError, ScenarioError
from controller.f0 import h0_coefficients
from controller.kinematics import right_arm_to_chain
from controller.law import PAPER_SET, ASCLaw
from controller.params import Scenario
from controller.trajectory import PlannedMotion

__all__ = ["GUARD_FACTOR", "Correction", "CorrectedPlan", "plan_corrections", "ConsistentLaw"]

GUARD_FACTOR = 2.0
"""F0* of the guard (a clip of F0) in units of the planned peak |F0| in the window (not in the
paper)."""

_N_WINDOW = 1000
"""Samples per window for the planned peak deviation and F0 (odd offsets: t_c is not one)."""


def bump(s: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """b(s) = (1 - s²)³ on |s| < 1, else 0, and its first two derivatives in s."""
    s = np.asarray(s, dtype=float)
    inside = np.abs(s) < 1.0
    u = np.where(inside, 1.0 - s * s, 0.0)
    return u**3, -6.0 * s * u * u, u * (30.0 * s * s - 6.0)


@dataclass(frozen=True)
class Correction:
    """One planned correction δθR(t) = amplitude · b((t - t_c)/W), amplitude = β (d1, d2, 0)."""

    t_c: float
    """ASC crossing of the plan (sin θ3R* = 0), s."""
    W: float
    """Half-width of the window, s."""
    amplitude: tuple[float, float, float]
    """δθR at t_c, rad (third component 0)."""

    def offsets(self, t: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(δ, δ̇, δ̈) of θR at t, each (..., 3), rad, rad/s, rad/s²."""
        b, b1, b2 = bump((np.asarray(t, dtype=float) - self.t_c) / self.W)
        a = np.asarray(self.amplitude)
        return b[..., None] * a, (b1 / self.W)[..., None] * a, (b2 / self.W**2)[..., None] * a

    def scalar_offsets(self, t: float) -> tuple[list[float], list[float], list[float]] | None:
        """The same for one time as floats, or None outside the window (fast path)."""
        s = (t - self.t_c) / self.W
        if not -1.0 < s < 1.0:
            return None
        u = 1.0 - s * s
        b, b1, b2 = u**3, -6.0 * s * u * u / self.W, u * (30.0 * s * s - 6.0) / self.W**2
        a = self.amplitude
        return [b * x for x in a], [b1 * x for x in a], [b2 * x for x in a]


@dataclass(frozen=True)
class CorrectedPlan:
    """The plan with the corrections applied (same interface as PlannedMotion.joints/times)."""

    base: PlannedMotion
    corrections: tuple[Correction, ...]
    sigma_L: int

    @property
    def system(self):
        return self.base.system

    @property
    def trajectory(self):
        return self.base.trajectory

    def times(self, timestep: float) -> np.ndarray:
        return self.base.times(timestep)

    def joints(self, t: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q, q̇, q̈), each (..., 9): the plan, with θR corrected inside the windows and the
        rest of the chain rebuilt from θR; exactly the plan outside the windows."""
        t = np.asarray(t, dtype=float)
        q, dq, ddq = self.base.joints(t)
        off = [np.zeros(t.shape + (3,)) for _ in range(3)]
        for c in self.corrections:
            for acc, x in zip(off, c.offsets(t), strict=True):
                acc += x
        if not np.any(off[0] != 0.0) and not np.any(off[2] != 0.0):
            return q, dq, ddq
        qc, dqc, ddqc = right_arm_to_chain(
            self.base.system, q[..., 3:6] + off[0], dq[..., 3:6] + off[1], ddq[..., 3:6] + off[2],
            self.sigma_L, t=t,
        )  # fmt: skip
        inside = np.any(off[0] != 0.0, axis=-1) | np.any(off[2] != 0.0, axis=-1)
        sel = inside[..., None]
        return np.where(sel, qc, q), np.where(sel, dqc, dq), np.where(sel, ddqc, ddq)


def _h0_z(plan, t: npt.ArrayLike):
    q, dq, ddq = plan.joints(t)
    K, K0, z = h0_coefficients(plan.system, q, dq)
    return np.einsum("...i,...i->...", K, ddq[..., 3:6]) + K0, z, q


def _solve_beta(base: PlannedMotion, sigma_L: int, t_c: float, W: float, d: np.ndarray) -> float:
    """β with H0 of the corrected plan = 0 at t_c (Newton, numerical derivative)."""
    K, K0, _ = h0_coefficients(base.system, *base.joints(np.array(t_c))[:2])
    H, _, _ = _h0_z(base, np.array(t_c))
    kd = float(K[:2] @ d[:2])
    beta = float(H) * W * W / (6.0 * kd)

    def g(b: float) -> float:
        plan = CorrectedPlan(base, (Correction(t_c, W, tuple(b * d)),), sigma_L)
        return float(_h0_z(plan, np.array(t_c))[0])

    scale = abs(float(H)) + 1e-300
    for _ in range(50):
        r = g(beta)
        if abs(r) <= 1e-12 * scale:
            return beta
        h = 1e-7 * max(abs(beta), 1e-9)
        slope = (g(beta + h) - r) / h
        beta -= r / slope
    raise ScenarioError(
        f"consistent correction at t = {t_c:.4f} s: H0 = 0 not reached (|H0| = {abs(r):.3g})"
    )


def _deviation(base: PlannedMotion, plan: CorrectedPlan, c: Correction):
    """Planned peak |P - P*| (m), |θb - θb*| (rad) and |F0| (N) over the window of c."""
    n = _N_WINDOW
    t = c.t_c + c.W * (2.0 * (np.arange(n) + 0.5) / n - 1.0)
    H0, z, q = _h0_z(plan, t)
    pose = base.pose(t)[0]
    dP = np.hypot(*(q[..., 6:8] - pose[..., :2]).T)
    dth = np.abs(np.angle(np.exp(1j * (q[..., 8] - pose[..., 2]))))
    sys = base.system
    return float(dP.max()), float(dth.max()), float(np.max(np.abs(H0 / (sys.a2 * sys.a3 * z))))


def _one(base, sigma_L, weights, t_c: float, W: float):
    K, _, _ = h0_coefficients(base.system, *base.joints(np.array(t_c))[:2])
    d = np.array([K[0] / weights[0], K[1] / weights[1], 0.0])
    d /= np.linalg.norm(d)
    beta = _solve_beta(base, sigma_L, t_c, W, d)
    c = Correction(float(t_c), float(W), tuple(float(x) for x in beta * d))
    plan = CorrectedPlan(base, (c,), sigma_L)
    return c, _deviation(base, plan, c)


def _fit_window(base, sigma_L, weights, t_c: float, room: float, target: float):
    """The correction whose planned peak |P - P*| is target (m), with W < room (s).

    Iterates W ← W (target/dev)^(1/p), p the measured exponent of dev ~ W^p (2 at first),
    from W = room/50; a W whose correction leaves an arm's workspace is halved towards the
    last feasible one.
    """
    W, ok, hist = 0.02 * room, 0.0, []
    for _ in range(40):
        try:
            c, r = _one(base, sigma_L, weights, t_c, W)
        except KinematicsError as exc:
            if W - ok < 1e-6 * room:
                raise ScenarioError(
                    f"consistent correction at the ASC t = {t_c:.4f} s is not feasible "
                    f"({exc}); reduce control.consistent_deviation"
                ) from None
            W = 0.5 * (W + ok)
            continue
        ok = W
        if abs(r[0] / target - 1.0) < 1e-6:
            return c, r
        hist.append((W, r[0]))
        p = 2.0
        if len(hist) > 1 and hist[-1][0] != hist[-2][0] and hist[-1][1] != hist[-2][1]:
            (w1, d1), (w2, d2) = hist[-2], hist[-1]
            p = float(np.clip(np.log(d2 / d1) / np.log(w2 / w1), 0.5, 4.0))
        W_new = W * (target / r[0]) ** (1.0 / p)
        if W_new >= room:
            if W >= 0.999 * room:
                break
            W_new = 0.999 * room
        W = W_new
    raise ScenarioError(
        f"consistent correction at the ASC t = {t_c:.4f} s: a planned deviation of {target} m "
        f"is not reached with a window of at most ±{room:.4f} s (last {r[0]:.4g} m at "
        f"W = {W:.4f} s); change control.consistent_deviation"
    )


def plan_corrections(scenario: Scenario) -> tuple[list[Correction], list[dict[str, float]]]:
    """The corrections of every L1-L2-R1 ASC of the plan, and what each plans (summary rows).

    Raises:
        ScenarioError: a window does not fit in the motion or overlaps the next one, the
            correction makes an arm unreachable, or the root solve fails.
    """
    sys, tr, ctrl = scenario.system, scenario.trajectory, scenario.control
    base = PlannedMotion(sys, tr)
    sigma_L = int(tr.elbows[0])
    t_grid = base.times(min(scenario.sim.plan_timestep, 0.01))
    t_asc = all_crossings(sys, t_grid, lambda tt: base.joints(tt)[0], (PAPER_SET,))[PAPER_SET.name]
    target = float(ctrl.consistent_deviation)
    out, info = [], []
    for k, t_c in enumerate(t_asc):
        room = min(t_c, tr.duration - t_c)
        if k > 0:
            room = min(room, t_c - out[-1].t_c - out[-1].W)
        if k + 1 < len(t_asc):
            room = min(room, 0.5 * (t_asc[k + 1] - t_c))
        c, r = _fit_window(base, sigma_L, ctrl.weights, t_c, room, target)
        out.append(c)
        plan = CorrectedPlan(base, (c,), sigma_L)
        H_unc = float(_h0_z(base, np.array(t_c))[0])
        info.append(
            {
                "t_asc_s": float(t_c),
                "halfwidth_s": c.W,
                "window_s": [c.t_c - c.W, c.t_c + c.W],
                "amplitude_rad": list(c.amplitude),
                "H0_planned_at_asc": float(_h0_z(plan, np.array(t_c))[0]),
                "H0_uncorrected_at_asc": H_unc,
                "planned_max_path_deviation_m": r[0],
                "planned_max_orientation_deviation_rad": r[1],
                "planned_max_abs_F0_N": r[2],
                "guard_F0_N": GUARD_FACTOR * r[2],
            }
        )
    return out, info


class ConsistentLaw(ASCLaw):
    """The PD law on the corrected plan, with the eq. 58 guard inside the windows."""

    def __init__(self, scenario: Scenario):
        super().__init__(scenario)
        if self.S != PAPER_SET:
            raise ScenarioError(f"method 'consistent' is derived for L1-L2-R1, not {self.S.name}")
        corrections, self.info = plan_corrections(scenario)
        self.corrections = tuple(corrections)
        self.windows = [(c.t_c - c.W, c.t_c + c.W) for c in self.corrections]
        self.plan = CorrectedPlan(self.plan, self.corrections, self.sigma_L)
        self.guarded = bool(self.corrections)
        self.F0_bound = max([i["guard_F0_N"] for i in self.info], default=self.F0_bound)

    def _default_windows(self) -> list[tuple[float, float]]:
        return []  # set in __init__ from the corrections

    def bounded_F0(self, H0: float, z: float) -> float:
        """The guard: F0 of eq. 57 clipped to ±F0_bound, N (finite also at z = 0)."""
        den = self.sys.a2 * self.sys.a3 * z
        if den == 0.0:
            return math.copysign(self.F0_bound, H0) if H0 != 0.0 else 0.0
        return max(-self.F0_bound, min(self.F0_bound, H0 / den))

    def planned_joints(self, t: float):
        """(q, q̇, q̈) of the corrected plan at t, as 9-lists (fast path)."""
        qs, dqs, ddqs = super().planned_joints(t)
        for c in self.corrections:
            off = c.scalar_offsets(t)
            if off is None:
                continue
            th = [qs[3 + i] + off[0][i] for i in range(3)]
            dth = [dqs[3 + i] + off[1][i] for i in range(3)]
            ddth = [ddqs[3 + i] + off[2][i] for i in range(3)]
            return scalar.chain_from_right(self.sys, th, dth, ddth, self.sigma_L, t)
        return qs, dqs, ddqs

    def extra_summary(self) -> dict[str, object]:
        return {"consistent_corrections": self.info, "guard_F0_N": self.F0_bound}

    def kernel_mirrored(self) -> bool:
        """The kernel mirrors exactly this class (a subclass runs its Python law)."""
        return type(self) is ConsistentLaw

    def kernel_pack(self, p: np.ndarray, put) -> None:
        """Rule "clip" (the guard) and the corrections, COR_SIZE floats each: t_c, W, the
        amplitude (3) (controller/compiled/reference.py correction_offsets)."""
        from controller.compiled.chain import _NCOR, _OCOR, _RULE
        from controller.compiled.reference import COR_SIZE, RULE_CLIP

        p[_RULE] = RULE_CLIP
        rows = [(c.t_c, c.W, *c.amplitude) for c in self.corrections]
        p[_NCOR] = len(rows)
        p[_OCOR] = put(np.array(rows, dtype=float).reshape(-1, COR_SIZE))
