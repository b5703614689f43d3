"""Actuator energy over a motion (paper, section 8: "toplam enerji tüketimi").

The paper does not define its energy. Reported here:

* energy  E = ∫ Σ_i |τ_i ω_i| dt  over the actuated joints (no regeneration), J;
* net work W = ∫ Σ_i τ_i ω_i dt, which equals ΔK + ΔU for an exact motion, J;
* mechanical energy variation V = ∫ |Σ_i τ_i ω_i| dt, J: the definition that reproduces the
  paper's 15.579 J / 13.296 J (``experiments/calibrate.py``, README "Energy calibration").

Both by the trapezoidal rule on the sample grid.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

__all__ = ["actuator_energy", "net_work", "mechanical_energy_variation", "power"]


def power(tau: npt.ArrayLike, omega: npt.ArrayLike) -> np.ndarray:
    """Mechanical power per joint τ_i ω_i, (N, n), W."""
    return np.asarray(tau, dtype=float) * np.asarray(omega, dtype=float)


def actuator_energy(t: npt.ArrayLike, tau: npt.ArrayLike, omega: npt.ArrayLike) -> float:
    """∫ Σ |τ_i ω_i| dt, J."""
    t = np.asarray(t, dtype=float)
    if t.size < 2:
        return 0.0
    return float(np.trapezoid(np.abs(power(tau, omega)).sum(axis=-1), t))


def net_work(t: npt.ArrayLike, tau: npt.ArrayLike, omega: npt.ArrayLike) -> float:
    """∫ Σ τ_i ω_i dt, J."""
    t = np.asarray(t, dtype=float)
    if t.size < 2:
        return 0.0
    return float(np.trapezoid(power(tau, omega).sum(axis=-1), t))


def mechanical_energy_variation(
    t: npt.ArrayLike, tau: npt.ArrayLike, omega: npt.ArrayLike
) -> float:
    """∫ |Σ_i τ_i ω_i| dt over the actuated joints, J.

    The absolute value of the total actuator power, integrated. With ideal (workless)
    constraints Σ_i τ_i ω_i = d(K + U)/dt, so this is the total variation of the mechanical
    energy K + U (eqs. 13-14): every increase and every decrease counted as positive. Unlike
    :func:`actuator_energy`, power that one joint absorbs while another delivers it cancels.
    """
    t = np.asarray(t, dtype=float)
    if t.size < 2:
        return 0.0
    return float(np.trapezoid(np.abs(power(tau, omega).sum(axis=-1)), t))
