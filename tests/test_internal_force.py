"""The paper's method for every 3-joint set (controller/internal_force.py, issue 15).

References, none of them the module's algorithm (reduced 6x6 system, QR null vector w, s, H):
* L1-L2-R1: the paper's own route (ASCLaw.evaluate: eqs. 47-58 in closed form), 1e-9;
* other sets: an independent KKT solve of the bounded problem on the full 9x9 system,
  min ½ α̂ᵀ W α̂ subject to [B_S | Φ_qᵀ][τ; λ] = M q̈(α + α̂) + h and gᵀλ = f_b, with
  f_b = f / (1 + (f / 2F*)²) from the plain 9x9 solve, ∂q̈/∂α by differences of the vectorised
  kinematics (q̈ is affine in α);
* the self-stress: the SVD null vector of the 9x9 matrix at a crossing of the plan;
* MuJoCo: runs through ASCs of other sets, on the paper motion and beyond it.
"""

from __future__ import annotations

import zlib

import numpy as np
import pytest

from controller.actuation import NONREDUNDANT_SETS, ActuationSet, system_matrix
from controller.asc import all_crossings
from controller.dynamics import bias, mass_matrix
from controller.errors import TestbedError
from controller.internal_force import bounded_force, force_direction, force_pair
from controller.kinematics import joint_positions, right_arm_to_chain
from controller.law import ASCLaw, threshold_windows
from controller.scenario import load_scenario
from experiments.sim.simulate import run_mujoco

BEYOND = ["trajectory.velocity=[0.03, 0.025, 0.04]", "trajectory.duration=8.0", "system.m3=0.9",
          "system.I3=0.01", "system.m1=0.7"]  # fmt: skip
"""Another motion (slower, other direction), other masses and object inertia."""


def _scenario(S: str, *extra: str):
    act = '["' + '","'.join(S.split("-")) + '"]'
    return load_scenario("", f"test {S}", [f"control.actuated={act}", *extra])


def _states(law: ASCLaw, rng, n_out: int = 6, n_in: int = 12):
    """(t, θR, θ̇R) near the plan: outside and inside the neighbourhoods."""
    T = law.scenario.trajectory.duration
    ts = list(rng.uniform(0.0, T, n_out))
    for a, b in law.windows or threshold_windows(law.scenario):  # the state window: near ASCs
        ts += list(rng.uniform(a, b, n_in))
    for t in ts:
        qs, dqs, _ = law.plan.joints(np.asarray(t))
        yield float(t), qs[3:6] + rng.normal(0.0, 0.01, 3), dqs[3:6] + rng.normal(0.0, 0.1, 3)


def _rel(a, b) -> float:
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.abs(a - b).max() / max(np.abs(b).max(), 1e-12))


@pytest.mark.parametrize("extra", [[], BEYOND, ['control.window="state"'],
                                   ["control.window=[2.7, 3.3]", "control.weights=[2, 0.5, 1]",
                                    "control.F0_max=30"]], ids=["paper", "beyond", "state",
                                                                "explicit_weights"])  # fmt: skip
def test_general_route_reproduces_the_paper_law_on_L1_L2_R1(extra):
    law = ASCLaw(_scenario("L1-L2-R1", *extra))
    rng = np.random.default_rng(zlib.crc32(repr(extra).encode()))
    n_in = n = 0
    for t, thR, dthR in _states(law, rng):
        law.reset()
        try:
            a = law.evaluate(t, thR, dthR)
        except TestbedError:
            continue
        law.reset()
        b = law.evaluate_general(t, thR, dthR)
        assert a.in_window == b.in_window
        for k in ("tau", "lam", "alpha_hat", "ddq"):
            assert _rel(getattr(b, k), getattr(a, k)) <= 1e-9, k
        assert b.F0 == pytest.approx(a.F0, rel=1e-9, abs=1e-9)
        assert b.F0_raw == pytest.approx(a.F0_raw, rel=1e-9, abs=1e-9)
        n += 1
        n_in += a.in_window
    assert n >= 15 and n_in >= 5, (n, n_in)


def _kkt(law: ASCLaw, t, thR, dthR):
    """(α̂, τ, λ, f_b) of the bounded problem by a KKT solve on the 9x9 system."""
    sys, S = law.sys, law.S
    alpha = law.command(t, thR, dthR)

    def chain(a):
        return right_arm_to_chain(sys, thR, dthR, a, law.sigma_L, t=t)

    q, dq, dd0 = chain(alpha)
    J = np.stack([chain(alpha + e)[2] - dd0 for e in np.eye(3)], axis=-1)  # ∂q̈/∂α (9, 3)
    M = mass_matrix(sys, q)
    b = M @ dd0 + bias(sys, q, dq)
    A9 = system_matrix(sys, S, q)
    g = force_direction(sys, S, q)
    f = float(g @ np.linalg.solve(A9, b)[3:])
    F = law.F0_bound
    fb = f / (1.0 + (f / (2.0 * F)) ** 2)
    Aeq = np.zeros((10, 12))
    Aeq[:9, :3] = -M @ J
    Aeq[:9, 3:] = A9
    Aeq[9, 6:] = g
    Q = np.zeros((12, 12))
    Q[:3, :3] = np.diag(law.ctrl.weights)
    kkt = np.block([[Q, Aeq.T], [Aeq, np.zeros((10, 10))]])
    x = np.linalg.solve(kkt, np.r_[np.zeros(12), b, fb])
    return x[:3], x[3:6], x[6:12], fb


CASES = [("L1-R1-R2", []), ("L3-R2-R3", []), ("L2-L3-R1", ["control.weights=[1, 3, 0.5]"]),
         ("L1-L3-R1", []), ("L3-R1-R3", BEYOND), ("L1-R2-R3", ["control.F0_max=20"])]  # fmt: skip


@pytest.mark.parametrize(("S", "extra"), CASES, ids=[f"{s}-{i}" for i, (s, _) in enumerate(CASES)])
def test_bounded_force_and_deviation_match_an_independent_kkt_solve(S, extra):
    law = ASCLaw(_scenario(S, *extra))
    assert law.windows, "the plan of this case crosses an ASC of the set"
    rng = np.random.default_rng(zlib.crc32(S.encode()))
    n = 0
    for t, thR, dthR in _states(law, rng, n_out=0, n_in=15):
        law.reset()
        try:
            out = law.evaluate(t, thR, dthR)
        except TestbedError:
            continue
        assert out.in_window
        ahat, tau, lam, fb = _kkt(law, t, thR, dthR)
        assert out.F0 == pytest.approx(fb, rel=1e-8, abs=1e-9)
        assert abs(out.F0) <= law.F0_bound * (1 + 1e-12)
        assert _rel(out.alpha_hat, ahat) <= 1e-7
        assert _rel(out.tau, tau) <= 1e-7
        assert _rel(out.lam, lam) <= 1e-7
        n += 1
    assert n >= 8, n


@pytest.mark.parametrize("S", ["L1-R1-R2", "L3-R2-R3", "L1-L3-R2"])
def test_the_unbounded_part_near_an_asc_is_the_internal_force(S):
    """Approaching a crossing of the plan, λ = (f / gᵀλ_v) λ_v + (a bounded rest): f grows like
    1/distance, the rest does not, λ_v the 9x9 matrix's null vector at the crossing (SVD)."""
    scn = _scenario(S, 'control.method="none"')
    law = ASCLaw(scn)
    sys, Sset = scn.system, ActuationSet.parse(S)
    grid = np.arange(0.0, scn.trajectory.duration, 0.01)
    tc = all_crossings(sys, grid, lambda tt: law.plan.joints(tt)[0], (Sset,))[S][0]
    qc = law.plan.joints(np.asarray(tc))[0]
    lam_v = np.linalg.svd(system_matrix(sys, Sset, qc))[2][-1, 3:]
    gv = float(force_direction(sys, Sset, qc) @ lam_v)
    assert abs(gv) > 0.1 * np.linalg.norm(lam_v), "f sees the self-stress"
    fs, rests = [], []
    for d in (1e-2, 1e-3, 1e-4):
        q, dq, ddq = law.plan.joints(np.asarray(tc + d))
        A9 = system_matrix(sys, Sset, q)
        lam = np.linalg.solve(A9, mass_matrix(sys, q) @ ddq + bias(sys, q, dq))[3:]
        f = float(force_direction(sys, Sset, q) @ lam)
        fs.append(abs(f))
        rests.append(np.linalg.norm(lam - f / gv * lam_v))
    assert fs[2] / fs[0] == pytest.approx(100.0, rel=0.05)  # |f| ∝ 1 / distance
    assert rests[2] <= 2.0 * rests[0] + 1.0, rests  # N: the rest stays bounded


def test_force_pair_lies_on_the_line_of_the_passive_joints_at_the_asc():
    scn = _scenario("L1-R1-R2", 'control.method="none"')
    law = ASCLaw(scn)
    S = ActuationSet.parse("L1-R1-R2")
    grid = np.arange(0.0, 10.0, 0.01)
    tc = all_crossings(scn.system, grid, lambda tt: law.plan.joints(tt)[0], (S,))[S.name][0]
    pos = joint_positions(scn.system, law.plan.joints(np.asarray(tc))[0])
    to, frm = force_pair(S)
    assert {to, frm} <= set(S.unactuated)
    u = pos[to] - pos[frm]
    for j in S.unactuated:  # all three passive joints on the line through the pair
        v = pos[j] - pos[frm]
        assert abs(u[0] * v[1] - u[1] * v[0]) <= 1e-9 * np.linalg.norm(u) ** 2


def test_bounded_force_is_below_the_bound_and_tends_to_f_far_from_the_asc():
    rng = np.random.default_rng(7)
    H, s = rng.normal(0, 100, 2000), rng.normal(0, 1, 2000)
    fb = np.array([bounded_force(h, z, 30.0) for h, z in zip(H, s, strict=True)])
    assert np.all(np.abs(fb) <= 30.0 * (1 + 1e-12))
    f = H / s
    small = np.abs(f) < 1.0  # f_b = f / (1 + (f / 60)²) → f (relative 3e-4)
    np.testing.assert_allclose(fb[small], f[small], rtol=3e-4)
    assert bounded_force(0.0, 0.0, 30.0) == 0.0
    assert bounded_force(5.0, 0.0, 30.0) == 0.0  # exactly at the ASC: f_b = 0


@pytest.mark.parametrize(("S", "extra"), [("L1-R1-R2", []), ("L3-R2-R3", []),
                                          ("L3-R1-R3", BEYOND)])  # fmt: skip
def test_mujoco_passes_the_asc_of_another_set_with_bounded_torques(S, extra):
    paper = run_mujoco(_scenario(S, *extra)).summary()
    assert paper["completed"], paper["error"]
    assert paper["asc_crossings"] and all(c["covered"] for c in paper["asc_crossings"])
    assert max(paper["max_abs_torque_Nm"].values()) < 30.0  # N m (the plain law: > 1e3)
    assert paper["max_abs_F0_N"] <= 50.0 * (1 + 1e-6)  # |f_b| ≤ F* = 50 N
    none = run_mujoco(_scenario(S, 'control.method="none"', *extra)).summary()
    assert not none["completed"]
    assert f"ASC of {S}" in none["error"]


def test_every_set_accepts_the_paper_method():
    for S in NONREDUNDANT_SETS:
        law = ASCLaw(_scenario(S.name))
        assert law.guarded and law.S == S
