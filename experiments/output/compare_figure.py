"""The figure of ``asc-testbed compare``: torque, path deviation and |F0| against time.

Three rows (largest |τ| over the joints, N m, log scale; |P - P*|, mm; |F0|, N, log scale),
two columns (the whole motion; a zoom of ±0.8 s around the first ASC of the nominal set).
Dashed grey: the ASC; dotted: the switches of method "switch".
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from controller.result import RunResult  # noqa: E402

__all__ = ["write_figure", "COLOURS"]

COLOURS = {
    "paper": "tab:blue",
    "none": "tab:red",
    "redundant": "tab:green",
    "switch": "tab:purple",
    "consistent": "tab:orange",
    "optimal": "tab:brown",
    "lqr": "tab:cyan",
    "pd": "tab:gray",
}
OTHERS = ("tab:pink", "tab:olive", "black", "gold", "navy", "teal")
"""Colours of user controllers' rows (compare --controller), in order; none is a method's."""
STYLES = {"lqr": "--"}
"""Line styles: lqr tracks optimal's passage and would hide it."""
ZOOM_S = 0.8
"""Half-width of the zoom column around the first ASC, s."""


def _asc(results: dict[str, RunResult]) -> list[float]:
    for r in results.values():
        t = r.t_asc or r.extra_summary.get("t_asc_nominal_s") or []
        if t:
            return list(t)
    return []


def write_figure(results: dict[str, RunResult], path: Path) -> Path:
    """Write the PNG (atomically) and return its path."""
    path = Path(path)
    fig, axes = plt.subplots(3, 2, figsize=(13, 9.5), sharex="col", constrained_layout=True)
    t_asc = _asc(results)
    floor = 1e-3
    others = iter(OTHERS * (1 + len(results) // len(OTHERS)))
    for name, r in results.items():
        c = COLOURS.get(name) or next(others)
        ls = STYLES.get(name, "-")
        tau = np.abs(r.tau).max(axis=1) if r.tau.size else np.zeros_like(r.t)
        label = name + ("" if r.completed else " (not completed)")
        for col in (0, 1):
            ax = axes[0, col]
            ax.plot(r.t, np.maximum(tau, floor), color=c, ls=ls, lw=1.2, label=label)
            axes[1, col].plot(r.t, 1e3 * r.path_deviation(), color=c, ls=ls, lw=1.2, label=label)
            F0 = np.abs(np.where(np.isfinite(r.F0), r.F0, np.nan))
            axes[2, col].plot(r.t, np.maximum(F0, floor), color=c, ls=ls, lw=1.2, label=label)
        for ts in r.extra_summary.get("switch_times_s", []):
            for ax in axes.ravel():
                ax.axvline(ts, color=c, ls=":", lw=1.0)
    for ax in axes.ravel():
        for ta in t_asc:
            ax.axvline(ta, color="0.5", ls="--", lw=0.8)
        ax.grid(True, which="major", alpha=0.3)
    for col in (0, 1):
        axes[0, col].set_yscale("log")
        axes[2, col].set_yscale("log")
        axes[2, col].set_xlabel("time t (s)")
    axes[0, 0].set_ylabel("max over joints |τ| (N m)")
    axes[1, 0].set_ylabel("path deviation |P − P*| (mm)")
    axes[2, 0].set_ylabel("|F0| (N)")
    axes[0, 0].set_title("whole motion")
    if t_asc:
        ta = t_asc[0]
        axes[0, 1].set_xlim(ta - ZOOM_S, ta + ZOOM_S)
        axes[0, 1].set_title(f"zoom around the ASC at t = {ta:.3f} s (dashed)")
        _autoscale_zoom(axes[:, 1], results, ta)
    axes[0, 0].legend(loc="upper left", fontsize=9, framealpha=0.9)
    fig.suptitle("ASC remedies on the same motion (MuJoCo); dotted: actuation-set switches")
    from experiments.output.atomic import atomic_path

    try:
        with atomic_path(path, ".png") as tmp:
            fig.savefig(tmp, dpi=110)
    finally:
        plt.close(fig)
    return path


def _autoscale_zoom(axes, results: dict[str, RunResult], ta: float) -> None:
    """y limits of the zoom column from the samples inside it (linear row from 0)."""
    top = 0.0
    for r in results.values():
        m = np.abs(r.t - ta) <= ZOOM_S
        if m.any():
            top = max(top, float(np.nanmax(1e3 * r.path_deviation()[m])))
    if top > 0:
        axes[1].set_ylim(0.0, 1.05 * top)
