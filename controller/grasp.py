"""The frictional grasp's formulas: capacity, used fraction (margin), slip, and the F0* rule.

A gripper (docs/grasp.md; the MuJoCo model: experiments/sim/gripper.py) squeezes the object
between two fingers with the force F_g each, normal to the plane of motion; each finger has
two point pads at ±a (a = s/2) along the gripper's x axis about its centre G. The two pads
at +a (top and bottom) share the normal force N₊, those at -a share N₋; with Coulomb friction
μ the tangential (in-plane) force of the pads at ±a is bounded by c± = μ N±. In the nominal
grasp N₊ = N₋ = N/2 with N = 2 F_g the gripper's whole normal force.

**Capacity** (pure loads): force F_max = μ N = 2 μ F_g; moment about G M_max = μ N a = μ F_g s.

**Used fraction** u of an in-plane wrench (F_x, F_y, M) at G, in the gripper's axes: the
smallest α such that pad forces f₊, f₋ exist with f₊ + f₋ = F, a (f₊ʸ - f₋ʸ) = M and
|f±| ≤ α c (c = μ N / 2 each): the rigid-body limit of the grasp, an SOCP whose solution is
closed form. The y components are fixed, f₊ʸ = (F_y + M/a)/2, f₋ʸ = (F_y - M/a)/2; with
A = max(|f₊ʸ|, |f₋ʸ|), B = min(...) the x force goes first to the pad with the smaller y:
    F_x² ≤ A² - B²:  max |f| = A                       (all of F_x on the other pad)
    else:            max |f|² = A² + ((F_x - (A² - B²)/F_x) / 2)²   (equal |f₊| = |f₋|)
and u = max |f| / c. Pure force: u = |F| / (μ N); pure moment: u = |M| / (μ N a). The
**margin** is 1 - u (1: unloaded, 0: at the limit, < 0: the wrench cannot be held without
slip). tests/test_grasp.py checks it against a numerical SOCP (scipy).

**Slip**: the displacement, over the object, of the gripper's pads since the start; a pad at
x = ±a of gripper frame (G, φ) sits at R(-θb)(G + a (cos φ, sin φ) - P) in the object frame
(P, θb), and the slip of the gripper is the larger of its two pads' displacements (rotation
and translation in one length).

**F0* from the grasp** (control.F0_max = "grasp"): the bounded internal force F0 acts along
the passive joints' line at the ASC (for L12-R1 the object's axis, through both grippers'
centres); beside it each gripper carries its share W of the object's weight, so
    F0* = sqrt((μ N)² - W²) / k,    W = m_o g / 2,
with m_o the object's mass between the grippers (m3/3 of the model's split) and k the safety
factor ([grasp] safety_factor) that covers what the rule leaves out: the inertial loads, the
moment at G, and the feedback's share of the internal force.

Units: N, N m, m, rad. Plain arithmetic on floats: numba compiles these functions into the
per-step monitor (experiments/sim/gripper.py) unchanged.
"""

from __future__ import annotations

import math

from controller.errors import ScenarioError
from controller.params import GraspParams, SystemParams

__all__ = [
    "TABLE_KEYS",
    "grasp_problem",
    "force_capacity",
    "moment_capacity",
    "used_fraction",
    "pad_slip",
    "grasp_F0_bound",
    "object_mass",
]


TABLE_KEYS: tuple[str, ...] = ("max_slip_m", "min_grasp_margin", "slip_onset_s", "dropped")
"""The grasp's summary keys the study tables show (compare, sweep, robustness): peak slip
(m), least margin, first slip (s), object dropped."""

USED_MAX = 1000.0
"""The largest used fraction returned (margin -999): a gripper without normal force needs an
unbounded fraction (the per-step judge reports no margin for such a state)."""


def grasp_problem(grasp: GraspParams, b3: float, timestep: float) -> str | None:
    """What makes a frictional grasp unbuildable, in words, or None: the pads must sit on the
    hand (0 < s < b3: at b3/2 ± s/2 from the wrist), and the pads' solref timeconst must be at
    least 2 timesteps (below it MuJoCo raises it silently, refsafe). One rule for the scenario
    loader and the MJCF generator (experiments/sim/gripper.py)."""
    if not 0.0 < grasp.pad_separation_m < b3:
        return (f"[grasp] pad_separation_m = {grasp.pad_separation_m:g} must lie in (0, b3 = "
                f"{b3:g}) m (the pads sit at b3/2 ± s/2 from the wrist, on the hand)")
    if grasp.pad_solref[0] < 2 * timestep:
        return (f"[grasp] pad_solref[0] = {grasp.pad_solref[0]:g} s is below 2 timesteps "
                f"({2 * timestep:g} s), where MuJoCo would silently raise it (refsafe)")
    return None


def force_capacity(grip_force: float, mu: float) -> float:
    """F_max = 2 μ F_g, N: the in-plane force a gripper holds without slip (no moment)."""
    return 2.0 * mu * grip_force


def moment_capacity(grip_force: float, mu: float, separation: float) -> float:
    """M_max = μ F_g s, N m: the moment about G a gripper holds without slip (no force)."""
    return mu * grip_force * separation


def used_fraction(fx: float, fy: float, m: float, normal: float, mu: float, a: float) -> float:
    """u: the fraction of the grasp's friction capacity that the wrench (fx, fy, m) at G, in
    the gripper's axes, needs at the least (module text; the margin is 1 - u).

    Args:
        fx, fy: in-plane force the gripper transmits, N (along and across its x axis).
        m: moment about G, N m.
        normal: the gripper's whole normal force N (both fingers, four pads), N.
        mu: friction coefficient.
        a: half the pad separation, m.
    """
    c = 0.5 * mu * normal
    if c <= 0.0:  # no contact: nothing can be held
        return USED_MAX
    yp = 0.5 * (fy + m / a)
    ym = 0.5 * (fy - m / a)
    big = max(abs(yp), abs(ym))
    small = min(abs(yp), abs(ym))
    gap = big * big - small * small
    if fx * fx <= gap:
        return min(big / c, USED_MAX)
    xb = 0.5 * (fx - gap / fx)
    return min(math.sqrt(big * big + xb * xb) / c, USED_MAX)


def pad_slip(g0x: float, g0y: float, phi0: float, p0x: float, p0y: float, th0: float,
             gx: float, gy: float, phi: float, px: float, py: float, th: float,
             a: float) -> float:  # fmt: skip
    """The slip of one gripper, m: the larger displacement of its two pads (at ±a along its x
    axis) in the object's frame between the start (G0, φ0; P0, θ0) and now (G, φ; P, θ)."""
    worst = 0.0
    for sgn in (1.0, -1.0):
        # pad in the object frame, at the start and now
        x0 = g0x + sgn * a * math.cos(phi0) - p0x
        y0 = g0y + sgn * a * math.sin(phi0) - p0y
        u0 = math.cos(th0) * x0 + math.sin(th0) * y0
        v0 = -math.sin(th0) * x0 + math.cos(th0) * y0
        x1 = gx + sgn * a * math.cos(phi) - px
        y1 = gy + sgn * a * math.sin(phi) - py
        u1 = math.cos(th) * x1 + math.sin(th) * y1
        v1 = -math.sin(th) * x1 + math.cos(th) * y1
        worst = max(worst, math.hypot(u1 - u0, v1 - v0))
    return worst


def object_mass(system: SystemParams) -> float:
    """m_o: the mass between the two grippers, kg (m3/3: the model splits m3 equally between
    the object and the two hands, experiments/sim/model.py)."""
    return system.m3 / 3.0


def grasp_F0_bound(system: SystemParams, grasp: GraspParams) -> float:
    """F0* = sqrt((2 μ F_g)² - W²) / k, N (module text), from the law's model ([system]).

    Raises:
        ScenarioError: the grasp cannot even carry the object's weight.
    """
    cap = force_capacity(grasp.grip_force_N, grasp.friction)
    w = 0.5 * object_mass(system) * system.g
    if cap <= w:
        raise ScenarioError(
            f'control.F0_max = "grasp": the grasp\'s force capacity 2 μ F_g = {cap:.4g} N does '
            f"not carry the object's weight share {w:.4g} N per gripper; raise [grasp] "
            "grip_force_N or friction"
        )
    return math.sqrt(cap * cap - w * w) / grasp.safety_factor
