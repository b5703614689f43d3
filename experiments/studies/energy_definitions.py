"""Candidate definitions of the paper's "toplam enerji tüketimi" (total energy consumption).

The paper (section 8) reports 15.579 J and 13.296 J "hareket boyunca" (over the motion) but
never defines the quantity. These are the candidates that the calibration
(``experiments/calibrate.py``) evaluates on every run. Each is an integral over the sample grid
by the trapezoidal rule of a per-sample integrand, either over the whole motion or over the
run's ASC neighbourhood only (integrand multiplied by the neighbourhood indicator).

With p_i = τ_i ω_i the mechanical power of actuated joint i (W):

| name | integrand | units |
|---|---|---|
| ``abs_work`` | Σ_i abs(p_i) (no regeneration; the testbed's ``energy_J``) | J |
| ``net_work`` | Σ_i p_i (= d(K+U)/dt for ideal constraints) | J |
| ``positive_work`` | Σ_i max(p_i, 0) (braking is free, nothing recovered) | J |
| ``abs_net_power`` | abs(Σ_i p_i) (joints exchange power; = abs(d(K+U)/dt)) | J |
| ``positive_net_power`` | max(Σ_i p_i, 0) (common supply, no regeneration to it) | J |
| ``torque_squared`` | Σ_i τ_i² ("torque energy", ∝ copper loss; not joules) | N² m² s |
| ``torque_impulse`` | Σ_i abs(τ_i) (not an energy) | N m s |

plus ``mech_energy_range`` = max(K+U) − min(K+U) over the samples (J), and the suffix
``_in_window`` for the integral over the neighbourhood only.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

__all__ = ["Integrand", "INTEGRANDS", "integrate", "definition_names", "units_of"]


@dataclass(frozen=True)
class Integrand:
    """One per-sample integrand f(τ, ω) → (N,) and the units of its time integral."""

    name: str
    units: str
    fn: Callable[[np.ndarray, np.ndarray], np.ndarray]


def _p(tau: np.ndarray, omega: np.ndarray) -> np.ndarray:
    return tau * omega


INTEGRANDS: tuple[Integrand, ...] = (
    Integrand("abs_work", "J", lambda tau, om: np.abs(_p(tau, om)).sum(axis=1)),
    Integrand("net_work", "J", lambda tau, om: _p(tau, om).sum(axis=1)),
    Integrand("positive_work", "J", lambda tau, om: np.clip(_p(tau, om), 0.0, None).sum(axis=1)),
    Integrand("abs_net_power", "J", lambda tau, om: np.abs(_p(tau, om).sum(axis=1))),
    Integrand(
        "positive_net_power", "J", lambda tau, om: np.clip(_p(tau, om).sum(axis=1), 0.0, None)
    ),
    Integrand("torque_squared", "N^2 m^2 s", lambda tau, om: (tau**2).sum(axis=1)),
    Integrand("torque_impulse", "N m s", lambda tau, om: np.abs(tau).sum(axis=1)),
)
"""The integrands of the table in the module docstring."""


def integrate(
    t: npt.ArrayLike,
    tau: npt.ArrayLike,
    omega: npt.ArrayLike,
    integrand: Integrand,
    mask: npt.ArrayLike | None = None,
) -> float:
    """∫ f(τ, ω) · 1_mask dt by the trapezoidal rule on the samples t (s).

    Args:
        t: (N,) sample times, s.
        tau: (N, n) actuator torques, N m.
        omega: (N, n) joint rates, rad/s.
        integrand: one of :data:`INTEGRANDS`.
        mask: (N,) bool, the samples that count (None: all); the integrand is zeroed outside.

    Returns:
        The integral in ``integrand.units`` (0.0 for fewer than two samples).
    """
    t = np.asarray(t, dtype=float)
    if t.size < 2:
        return 0.0
    f = integrand.fn(np.asarray(tau, dtype=float), np.asarray(omega, dtype=float))
    if mask is not None:
        f = np.where(np.asarray(mask, dtype=bool), f, 0.0)
    return float(np.trapezoid(f, t))


def definition_names() -> list[str]:
    """All candidate names: each integrand whole and ``_in_window``, then the others."""
    names = [i.name for i in INTEGRANDS] + [f"{i.name}_in_window" for i in INTEGRANDS]
    return names + ["abs_work_excess", "positive_work_excess", "mech_energy_range"]


def units_of(name: str) -> str:
    """Units of a candidate definition's value."""
    base = name.removesuffix("_in_window").removesuffix("_excess")
    for i in INTEGRANDS:
        if i.name == base:
            return i.units
    return "J"
