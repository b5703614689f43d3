"""The paper's control law (Özkan & Özgören, section 7) as a controller of the testbed's contract.

Written from the paper's equations alone, for the actuation set L1-L2-R1 (T3L = T2R = T3R = 0):
it reads only the spec it is given once and the observation of each tick, and imports nothing
of the testbed (numpy and the standard library only). The testbed's built-in method "paper"
implements the same law; ``tests/test_paper_law_example.py`` shows that the two give the same
torques to 1e-9 at every tick of a run.

One tick (SI units; q = [θ1L θ2L θ3L θ1R θ2R θ3R xp yp θb], θ1 from the x axis, θ2, θ3
relative, gravity along -y):

1. PD command on the right arm's joints (section 8), with the plan of the spec:
   α = θ̈R* + kd (θ̇R* − θ̇R) + kp wrap(θR* − θR).
2. The closed chain's consistent state from the measured θR, θ̇R alone: the object from arm
   R's forward kinematics (θb = θ123R − π, P = D + b3 (cos θ123R, sin θ123R)), arm L by
   inverse kinematics (eqs. 4-6 with eq. 4 read θ2 = σ atan2(√(1 − c2²), c2), the elbow sign σ
   of the plan) and its wrist Jacobian for rates and accelerations.
3. Eq. 49: H0 = K1R α1 + K2R α2 + K3R α3 + K0 = a2 a3 F0 sin θ3R, built here as eq. 46 times
   a2 a3, H0 = a3 cos θ3R M2R − a2 (a3 F3), with M2R of Ek D (B2R = m2 a1 b2 θ̇1R² sin θ2R +
   G12 cos θ12R, the erratum) and a3 F3 = I3 θ̈b − b3 m3 sin θb ẍp + b3 cos θb (m3 ÿp + G3)
   (the erratum of F3: b3, not a3, multiplies the object's force); ẍp, ÿp, θ̈b are linear in
   θ̈R, which gives K1R, K2R, K3R (the coefficients) and K0 (the rest).
4. Outside the neighbourhood F0 = H0 / (a2 a3 sin θ3R) (eq. 57) and θ̈R = α. Inside it F0 =
   H0 z / (a2 a3 (z² + z0²)), z = sin θ3R, z0 = H0 / (2 a2 a3 F0*) (eq. 58), and θ̈R = α + α̂
   with α̂i = vi KiR E0 / Σ vk KkR² (eq. 56, the denominator's erratum: v1R K1R², not
   viR KiR²), vi = Π_{k≠i} wk, E0 = a2 a3 F0 z − H0 (eq. 51): eq. 49 holds with the bounded F0.
5. Torques by the paper's route: λR from eqs. 47-48 with F2R = M2R / a2, λL from eqs. 41-42
   (F1 = m3 ẍp, F2 = m3 ÿp + G3), then T1L, T2L, T1R from eqs. 34-36 (Φ of Ek C). No division
   by sin θ3R is left, so the torques are finite at the ASC.

The neighbourhood (the paper's "ETD komşuluğu", section 8: 2.84 s ≤ t ≤ 3.24 s for F0* = 50 N)
is decided here as the time intervals where |F0| of eq. 57 on the planned motion (α = θ̈R*)
exceeds F0*: found on the tick times of the spec's plan table, each edge refined by bisection
(on the spec's plan function) to 1e-9 s. [control.params]: kp (1/s², default 100), kd (1/s,
default 20), F0_max (N, default 50), weights (the diagonal of Ŵ_R, default [1, 1, 1]), window
(optional [t0, t1] in s instead of the threshold interval).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["PaperLaw"]

_SET = ("L1", "L2", "R1")
_RIGHT = ("R1", "R2", "R3")


def _wrap(a: float) -> float:
    """An angle wrapped to (−π, π], rad."""
    return math.atan2(math.sin(a), math.cos(a))


class PaperLaw:
    """The paper's law for L1-L2-R1 (module docstring), a controller of the contract.

    Args:
        spec: the run's ControllerSpec (joints, actuated, system, trajectory, params, plan).

    Raises:
        ValueError: the actuated set is not L1, L2, R1, a joint is not measured, or a
            parameter is not a positive number.
    """

    diagnostics = ("F0", "active")

    def __init__(self, spec):
        if set(spec.actuated) != set(_SET) or len(spec.actuated) != 3:
            raise ValueError(
                f"PaperLaw is the law of the set L1-L2-R1, not of {'-'.join(spec.actuated)}"
            )
        missing = [j for j in _RIGHT if j not in spec.joints]
        if missing:
            raise ValueError(f"PaperLaw needs the joints {', '.join(missing)} measured")
        self.iR = [spec.joints.index(j) for j in _RIGHT]
        self.out_index = [_SET.index(j) for j in spec.actuated]
        self.period = float(spec.period_s)
        s = spec.system
        self.a0, self.a1, self.a2, self.a3 = (float(s[k]) for k in ("a0", "a1", "a2", "a3"))
        self.b1, self.b2, self.b3 = (float(s[k]) for k in ("b1", "b2", "b3"))
        self.m1, self.m2, self.m3 = (float(s[k]) for k in ("m1", "m2", "m3"))
        self.g, self.I3 = float(s["g"]), float(s["I3"])
        p = spec.params
        self.kp = _positive(p, "kp", 100.0)
        self.kd = _positive(p, "kd", 20.0)
        self.F0_max = _positive(p, "F0_max", 50.0)
        w = [float(x) for x in p.get("weights", (1.0, 1.0, 1.0))]
        if len(w) != 3 or not all(x > 0.0 and math.isfinite(x) for x in w):
            raise ValueError(f"[control.params] weights = {w!r}: three positive numbers")
        self.v = (w[1] * w[2], w[0] * w[2], w[0] * w[1])  # eq. 56: v_i = Π_{k≠i} w_k
        self.sigma_L = 1.0 if float(spec.trajectory["elbows"][0]) >= 0.0 else -1.0
        self.plan = spec.plan
        cols = list(spec.plan_columns)
        table = spec.plan_table
        self.plan_rows = None
        if table is not None:  # (q*, q̇*, q̈*) of R1, R2, R3 at every tick
            ci = [cols.index(f"{k}_{j}") for k in ("q", "dq", "ddq") for j in _RIGHT]
            self.plan_rows = np.ascontiguousarray(table[:, ci]).tolist()
            self.plan_t = np.asarray(table[:, cols.index("t")], dtype=float)
        if "window" in p:
            t0, t1 = (float(x) for x in p["window"])
            self.windows = [(t0, t1)]
        else:
            self.windows = self.threshold_windows()

    # -- the contract -----------------------------------------------------------------------
    def reset(self, seed: int) -> None:
        """Nothing to clear: the law has no state between ticks."""

    def step(self, obs):
        """(T1L, T2L, T1R) in spec.actuated order, N m, and {"F0": N, "active": 0/1}."""
        t = float(obs.t)
        thR = [float(obs.q[i]) for i in self.iR]
        dthR = [float(obs.dq[i]) for i in self.iR]
        qs, dqs, ddqs = self._plan_at(int(obs.tick), t)
        kp, kd = self.kp, self.kd
        alpha = [ddqs[i] + kd * (dqs[i] - dthR[i]) + kp * _wrap(qs[i] - thR[i]) for i in range(3)]
        st = self._chain(thR, dthR)
        K, K0, z = self._h0_terms(st)
        H0 = K[0] * alpha[0] + K[1] * alpha[1] + K[2] * alpha[2] + K0
        den = self.a2 * self.a3 * z
        active = self.in_window(t)
        if not active:
            if den == 0.0:
                raise ValueError(
                    f"ASC at t = {t:.4f} s (sin θ3R = 0) outside the neighbourhood: F0 of "
                    "eq. 57 is unbounded"
                )
            F0 = H0 / den  # eq. 57
            acc = alpha
        else:
            z0 = H0 / (2.0 * self.a2 * self.a3 * self.F0_max)
            d58 = self.a2 * self.a3 * (z * z + z0 * z0)
            F0 = H0 * z / d58 if d58 > 0.0 else 0.0  # eq. 58
            E0 = self.a2 * self.a3 * F0 * z - H0  # eq. 51
            v = self.v
            s = v[0] * K[0] ** 2 + v[1] * K[1] ** 2 + v[2] * K[2] ** 2
            if not s > 0.0:
                raise ValueError(f"eq. 56 is degenerate at t = {t:.4f} s: K1R = K2R = K3R = 0")
            acc = [alpha[i] + v[i] * K[i] * E0 / s for i in range(3)]  # eqs. 50, 56
        tau = self._torques(st, acc, F0)
        return [tau[i] for i in self.out_index], {"F0": F0, "active": 1.0 if active else 0.0}

    # -- the neighbourhood ------------------------------------------------------------------
    def in_window(self, t: float) -> bool:
        """True if t (s) lies in a neighbourhood (closed intervals)."""
        return any(a <= t <= b for a, b in self.windows)

    def planned_F0(self, t: float, row=None) -> float:
        """F0 of eq. 57 on the planned motion (α = θ̈R*) at time t, N (row: the plan's
        (θR*, θ̇R*, θ̈R*) at t if known)."""
        if row is None:
            p = self.plan(t)
            row = [*p["q"][3:6], *p["dq"][3:6], *p["ddq"][3:6]]
        st = self._chain(row[0:3], row[3:6])
        K, K0, z = self._h0_terms(st)
        H0 = K[0] * row[6] + K[1] * row[7] + K[2] * row[8] + K0
        den = self.a2 * self.a3 * z
        return H0 / den if den != 0.0 else math.copysign(math.inf, H0)

    def threshold_windows(self) -> list[tuple[float, float]]:
        """Intervals [t0, t1] (s) where |F0| of eq. 57 on the planned motion exceeds F0*:
        found on the plan table's tick times, each inner edge bisected to 1e-9 s."""
        if self.plan_rows is None:
            raise ValueError("PaperLaw needs the spec's plan table for its neighbourhood")
        t = self.plan_t
        over = [abs(self.planned_F0(float(ti), row)) > self.F0_max
                for ti, row in zip(t, self.plan_rows, strict=True)]  # fmt: skip

        def edge(lo: float, hi: float, rising: bool) -> float:
            while hi - lo > 1e-9:
                mid = 0.5 * (lo + hi)
                if (abs(self.planned_F0(mid)) > self.F0_max) == rising:
                    hi = mid
                else:
                    lo = mid
            return 0.5 * (lo + hi)

        out, i, n = [], 0, len(t)
        while i < n:
            if not over[i]:
                i += 1
                continue
            j = i
            while j + 1 < n and over[j + 1]:
                j += 1
            t0 = float(t[0]) if i == 0 else edge(float(t[i - 1]), float(t[i]), True)
            t1 = float(t[-1]) if j == n - 1 else edge(float(t[j]), float(t[j + 1]), False)
            out.append((t0, t1))
            i = j + 1
        return out

    # -- kinematics and dynamics ------------------------------------------------------------
    def _plan_at(self, tick: int, t: float):
        """(θR*, θ̇R*, θ̈R*) of the plan at tick (its row of the table) or at time t."""
        rows = self.plan_rows
        if rows is not None and 0 <= tick < len(rows):
            r = rows[tick]
            return r[0:3], r[3:6], r[6:9]
        p = self.plan(t)
        return ([float(x) for x in p["q"][3:6]], [float(x) for x in p["dq"][3:6]],
                [float(x) for x in p["ddq"][3:6]])  # fmt: skip

    def _chain(self, thR, dthR) -> dict:
        """Positions and rates of the consistent chain from θR, θ̇R, and the terms that make
        its accelerations linear in θ̈R."""
        a1, a2, b3 = self.a1, self.a2, self.b3
        t1, t2, t3 = thR
        d1, d2, d3 = dthR
        t12, t123 = t1 + t2, t1 + t2 + t3
        d12, d123 = d1 + d2, d1 + d2 + d3
        c1, s1, c12, s12 = math.cos(t1), math.sin(t1), math.cos(t12), math.sin(t12)
        c123, s123 = math.cos(t123), math.sin(t123)
        # P = (a0, 0) + a1 e(θ1R) + a2 e(θ12R) + b3 e(θ123R); P̈ = Σ Ji θ̈iR + cP
        xp = self.a0 + a1 * c1 + a2 * c12 + b3 * c123
        yp = a1 * s1 + a2 * s12 + b3 * s123
        J3 = (-b3 * s123, b3 * c123)
        J2 = (-a2 * s12 + J3[0], a2 * c12 + J3[1])
        J1 = (-a1 * s1 + J2[0], a1 * c1 + J2[1])
        vxp = J1[0] * d1 + J2[0] * d2 + J3[0] * d3
        vyp = J1[1] * d1 + J2[1] * d2 + J3[1] * d3
        cP = (-a1 * c1 * d1 * d1 - a2 * c12 * d12 * d12 - b3 * c123 * d123 * d123,
              -a1 * s1 * d1 * d1 - a2 * s12 * d12 * d12 - b3 * s123 * d123 * d123)  # fmt: skip
        tb = t123 - math.pi
        # arm L: its wrist B = P − b3 e(θb) = P + b3 e(θ123R), from its base at the origin
        xB, yB = xp + b3 * c123, yp + b3 * s123
        vxB, vyB = vxp - b3 * s123 * d123, vyp + b3 * c123 * d123
        # B̈ = P̈ + b3 (θ̈123R n123 − θ̇123R² e123): linear in θ̈R with JB = J + b3 n123
        JB3 = (2.0 * J3[0], 2.0 * J3[1])
        JB2 = (J2[0] + J3[0], J2[1] + J3[1])
        JB1 = (J1[0] + J3[0], J1[1] + J3[1])
        cB = (cP[0] - b3 * c123 * d123 * d123, cP[1] - b3 * s123 * d123 * d123)
        c2 = (xB * xB + yB * yB - a1 * a1 - a2 * a2) / (2.0 * a1 * a2)
        s2sq = 1.0 - c2 * c2
        if not s2sq > 0.0:
            raise ValueError(
                f"arm L cannot close the chain: its wrist ({xB:.4f}, {yB:.4f}) m is "
                f"{'out of reach' if s2sq < 0.0 else 'singular'} (eq. 4)"
            )
        s2 = self.sigma_L * math.sqrt(s2sq)
        L2 = math.atan2(s2, c2)  # eq. 4
        A = (a1 + a2 * c2) * xB + a2 * s2 * yB
        B = (a1 + a2 * c2) * yB - a2 * s2 * xB
        L1 = math.atan2(B, A)  # eq. 5
        cl1, sl1, cl12, sl12 = math.cos(L1), math.sin(L1), math.cos(L1 + L2), math.sin(L1 + L2)
        # wrist Jacobian of arm L: [[j11, j12], [j21, j22]] (θ̇1L, θ̇2L) = Ḃ
        j11, j12 = -a1 * sl1 - a2 * sl12, -a2 * sl12
        j21, j22 = a1 * cl1 + a2 * cl12, a2 * cl12
        det = j11 * j22 - j12 * j21
        dL1 = (j22 * vxB - j12 * vyB) / det
        dL2 = (-j21 * vxB + j11 * vyB) / det
        dL12 = dL1 + dL2
        return {
            "R": (t1, t2, t3, d1, d2, d3), "L": (L1, L2, dL1, dL2),
            "c1": c1, "s1": s1, "c12": c12, "s12": s12, "tb": tb,
            "J": (J1, J2, J3), "cP": cP, "JB": (JB1, JB2, JB3),
            # J θ̈L = B̈ + a1 θ̇1L² e(θ1L) + a2 θ̇12L² e(θ12L)
            "cL": (cB[0] + a1 * cl1 * dL1 * dL1 + a2 * cl12 * dL12 * dL12,
                   cB[1] + a1 * sl1 * dL1 * dL1 + a2 * sl12 * dL12 * dL12),
            "JL": (j11, j12, j21, j22, det),
            "cl1": cl1, "sl1": sl1, "cl12": cl12, "sl12": sl12,
        }  # fmt: skip

    def _arm_terms(self, th2: float, d1: float, d2: float, c1: float, c12: float):
        """(I1, I12, I2, B1, B2) of Ek B and Ek D for one arm (B2 corrected: θ̇1², no 2)."""
        m1, m2, a1, b1, b2, g = self.m1, self.m2, self.a1, self.b1, self.b2, self.g
        c2, s2 = math.cos(th2), math.sin(th2)
        I1 = m1 * b1 * b1 + m2 * (a1 * a1 + 2.0 * a1 * b2 * c2 + b2 * b2)
        I12 = m2 * b2 * (a1 * c2 + b2)
        I2 = m2 * b2 * b2
        G1, G12 = g * (m1 * b1 + m2 * a1), m2 * g * b2
        B1 = -m2 * a1 * b2 * d2 * (2.0 * d1 + d2) * s2 + G1 * c1 + G12 * c12
        B2 = m2 * a1 * b2 * d1 * d1 * s2 + G12 * c12
        return I1, I12, I2, B1, B2

    def _h0_terms(self, st: dict):
        """((K1R, K2R, K3R), K0, z = sin θ3R) of eq. 49, from eq. 46 times a2 a3."""
        t1, t2, t3, d1, d2, _ = st["R"]
        _, I12, I2, _, B2 = self._arm_terms(t2, d1, d2, st["c1"], st["c12"])
        a2, a3, b3, m3 = self.a2, self.a3, self.b3, self.m3
        tb = st["tb"]
        nb = (-math.sin(tb), math.cos(tb))  # a3 F3 = I3 θ̈b + b3 m3 nb · (P̈ + g ŷ)
        c3 = math.cos(t3)
        J, cP = st["J"], st["cP"]
        KM = (I12, I2, 0.0)  # M2R = I12R θ̈1R + I2R θ̈2R + B2R
        K = tuple(a3 * c3 * KM[i] - a2 * (self.I3 + b3 * m3 * (nb[0] * J[i][0] + nb[1] * J[i][1]))
                  for i in range(3))  # fmt: skip
        K0 = a3 * c3 * B2 - a2 * b3 * m3 * (nb[0] * cP[0] + nb[1] * (cP[1] + self.g))
        return K, K0, math.sin(t3)

    def _torques(self, st: dict, acc, F0: float):
        """(T1L, T2L, T1R), N m, by eqs. 47-48, 41-42, 34-36 for θ̈R = acc and the force F0."""
        a1, a2, m3 = self.a1, self.a2, self.m3
        t1, t2, _, d1, d2, _ = st["R"]
        e1, e2, e3 = acc
        J, cP = st["J"], st["cP"]
        axp = J[0][0] * e1 + J[1][0] * e2 + J[2][0] * e3 + cP[0]
        ayp = J[0][1] * e1 + J[1][1] * e2 + J[2][1] * e3 + cP[1]
        JB, cL = st["JB"], st["cL"]
        bx = JB[0][0] * e1 + JB[1][0] * e2 + JB[2][0] * e3 + cL[0]
        by = JB[0][1] * e1 + JB[1][1] * e2 + JB[2][1] * e3 + cL[1]
        j11, j12, j21, j22, det = st["JL"]
        eL1 = (j22 * bx - j12 * by) / det
        eL2 = (-j21 * bx + j11 * by) / det
        L1, L2, dL1, dL2 = st["L"]
        c1, s1, c12, s12 = st["c1"], st["s1"], st["c12"], st["s12"]
        I1, I12, I2, B1, B2 = self._arm_terms(t2, d1, d2, c1, c12)
        M1R = I1 * e1 + I12 * e2 + B1
        M2R = I12 * e1 + I2 * e2 + B2
        I1, I12, I2, B1, B2 = self._arm_terms(L2, dL1, dL2, st["cl1"], st["cl12"])
        M1L = I1 * eL1 + I12 * eL2 + B1
        M2L = I12 * eL1 + I2 * eL2 + B2
        F2R = M2R / a2
        lam1R = -F2R * s12 + F0 * c12  # eq. 47
        lam2R = F2R * c12 + F0 * s12  # eq. 48
        lam1L = -(lam1R + m3 * axp)  # eq. 41, F1 = m3 ẍp
        lam2L = -(lam2R + m3 * ayp + m3 * self.g)  # eq. 42, F2 = m3 ÿp + G3
        sl1, cl1, sl12, cl12 = st["sl1"], st["cl1"], st["sl12"], st["cl12"]
        T1L = M1L + (a1 * sl1 + a2 * sl12) * lam1L - (a1 * cl1 + a2 * cl12) * lam2L  # eq. 34
        T2L = M2L + a2 * sl12 * lam1L - a2 * cl12 * lam2L  # eq. 35
        T1R = M1R + (a1 * s1 + a2 * s12) * lam1R - (a1 * c1 + a2 * c12) * lam2R  # eq. 36
        return T1L, T2L, T1R


def _positive(params, key: str, default: float) -> float:
    """params[key] (default if absent) as a positive finite float, or ValueError naming it."""
    v = params.get(key, default)
    try:
        x = float(v)
    except (TypeError, ValueError):
        raise ValueError(f"[control.params] {key} = {v!r} is not a number") from None
    if not (x > 0.0 and math.isfinite(x)):
        raise ValueError(f"[control.params] {key} = {v!r} must be a positive number")
    return x
