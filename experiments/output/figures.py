"""Matplotlib figures (PNG): the paper's figures 4-8 and the energy/deviation trade-off.

The figures read run folders written by :func:`experiments.output.folders.write_run`
(``timeseries.csv``, ``summary.json``) and recompute no physics, except fig. 4, which is
eq. 57 on the planned motion (:func:`controller.law.planned_F0`).

========================  ====================================================================
file                      content (paper figure)
========================  ====================================================================
fig4_F0_planned.png       F0 of eq. 57 on the planned motion, F0* lines, the ASC (fig. 4)
fig5_F0_bounded.png       F0 raw (eq. 57) and applied (eq. 58) of both runs (fig. 5)
fig6_alpha_hat.png        the deviations α̂ of the right arm's joint accelerations (fig. 6)
fig7_path_a.png           modified vs planned path of P, and |P − P*| over time, run a (fig. 7)
fig8_path_b.png           the same for run b (fig. 8)
energy_vs_deviation.png   energy vs peak path deviation over all runs (name chosen by sweep)
========================  ====================================================================
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from controller.errors import TestbedError  # noqa: E402
from controller.grasp import TABLE_KEYS  # noqa: E402
from controller.law import planned_F0  # noqa: E402
from controller.params import Scenario  # noqa: E402

__all__ = [
    "DPI",
    "RunData",
    "read_run",
    "fig4_planned_F0",
    "fig5_bounded_F0",
    "fig6_alpha_hat",
    "fig_path",
    "paper_figures",
    "tradeoff_plot",
    "tradeoff_figure",
]

DPI = 130
"""Resolution of the PNGs, dots per inch."""

_SIZE = (10.0, 5.2)
"""Figure size, inches (1300 x 676 px at DPI)."""

_C_RAW, _C_APPLIED, _C_PLAN, _C_ACT, _C_WIN = "#1f77b4", "#d62728", "0.45", "#2ca02c", "#ffbf00"

plt.rcParams.update(
    {
        "font.size": 10,
        "axes.titlesize": 11,
        "axes.grid": True,
        "grid.alpha": 0.3,
        "legend.fontsize": 9,
        "legend.framealpha": 0.9,
    }
)


class RunData:
    """One run folder's timeseries.csv columns (``.col[name]``) and summary.json."""

    def __init__(self, folder: Path):
        self.folder = Path(folder)
        csv, js = self.folder / "timeseries.csv", self.folder / "summary.json"
        if not csv.is_file() or not js.is_file():
            raise TestbedError(f"{self.folder}: not a run folder (timeseries.csv, summary.json)")
        self.summary: dict = json.loads(js.read_text())
        data = np.genfromtxt(csv, delimiter=",", names=True, dtype=float)
        data = np.atleast_1d(data)
        self.col: dict[str, np.ndarray] = {n: np.asarray(data[n]) for n in data.dtype.names}

    @property
    def windows(self) -> list[tuple[float, float]]:
        """Neighbourhoods of the run, s."""
        return [tuple(map(float, w)) for w in self.summary.get("windows_s") or []]

    @property
    def label(self) -> str:
        """Short description: neighbourhood, F0* and the run's swept values (the grid and zip
        parts of a sweep run's folder name, e.g. ``control.kp = 100``)."""
        w = self.windows
        win = ", ".join(f"{a:.2f}-{b:.2f} s" for a, b in w) or "no neighbourhood"
        f0 = self.F0_max
        out = f"neighbourhood {win}" + (f", F0* = {f0:g} N" if f0 is not None else "")
        parts = self.folder.name.split("__")
        if parts[0].startswith(("F0star_", "window_")):  # the width; the rest was swept
            parts = parts[1:]
        swept = [p.rsplit("_", 1) for p in parts if "_" in p and "." in p]
        if not swept:
            return out
        return out + "\n" + ", ".join(f"{_short(k)} = {v}" for k, v in swept)

    @property
    def F0_max(self) -> float | None:
        """F0* of the run from its scenario.toml, N (None if absent)."""
        import tomllib

        p = self.folder / "scenario.toml"
        if not p.is_file():
            return None
        return float(tomllib.loads(p.read_text()).get("control", {}).get("F0_max", np.nan))


def read_run(folder: Path) -> RunData:
    """Read one run folder."""
    return RunData(folder)


def _shade(ax, windows: Sequence[tuple[float, float]], label: str | None = "neighbourhood"):
    for i, (a, b) in enumerate(windows):
        ax.axvspan(a, b, color=_C_WIN, alpha=0.18, lw=0, label=label if i == 0 else None)


def _asc_lines(ax, t_asc: Sequence[float]):
    for i, t in enumerate(t_asc):
        ax.axvline(t, color="k", ls=":", lw=1.2, label="ASC (planned motion)" if i == 0 else None)


def _f0_lines(ax, f0: float, label: str = "±F0*"):
    ax.axhline(f0, color="k", ls="--", lw=0.9, label=label)
    ax.axhline(-f0, color="k", ls="--", lw=0.9)


def _zoom_range(windows, t_asc, t: np.ndarray, margin: float = 0.35) -> tuple[float, float]:
    pts = [x for w in windows for x in w] + list(t_asc)
    if not pts:
        return float(t[0]), float(t[-1])
    return max(float(t[0]), min(pts) - margin), min(float(t[-1]), max(pts) + margin)


def fig4_planned_F0(base: Scenario, t_asc: Sequence[float] = (), n: int = 20001) -> Figure:
    """F0 of eq. 57 on the planned motion (α = θ̈R*), with ±F0* and the ASC (paper fig. 4).

    Left: the whole motion; right: around the ASC. The y axis is limited to ±6 F0* because
    F0 grows without bound at the ASC; the region |F0| > F0* (the threshold neighbourhood)
    is shaded.
    """
    T = base.trajectory.duration
    t = np.linspace(0.0, T, n)
    F0 = planned_F0(base, t)
    f0 = base.control.F0_max
    over = np.abs(F0) > f0
    wins = _runs(t, over)
    fig, axes = plt.subplots(1, 2, figsize=_SIZE, dpi=DPI, gridspec_kw={"width_ratios": [3, 2]})
    lo, hi = _zoom_range(wins, t_asc, t, 0.6)
    for ax, (a, b) in zip(axes, ((0.0, T), (lo, hi)), strict=True):
        # far beyond the axis the curve is cut, so the ±inf flip at the ASC draws no line
        shown = np.where(np.abs(F0) < 20 * f0, F0, np.nan)
        ax.plot(t, shown, color=_C_RAW, lw=1.3, label="F0, eq. 57")
        _f0_lines(ax, f0, f"±F0* = ±{f0:g} N")
        _shade(ax, wins, "|F0| > F0*")
        _asc_lines(ax, t_asc)
        ax.set_xlim(a, b)
        ax.set_ylim(-6 * f0, 6 * f0)
        ax.set_xlabel("time t (s)")
    axes[0].set_ylabel("F0 (N)")
    axes[0].set_title("F0 on the planned motion (axis limited to ±6 F0*)")
    axes[1].set_title("around the ASC")
    axes[0].legend(loc="lower left")
    txt = ", ".join(f"{x:.3f} s" for x in t_asc) or "none"
    win = ", ".join(f"{a:.3f}-{b:.3f} s" for a, b in wins) or "none"
    fig.suptitle(
        f"Fig. 4 - active set {'-'.join(base.control.actuated)}: ASC at {txt}; |F0| > F0* for {win}"
    )
    fig.tight_layout()
    return fig


def _runs(t: np.ndarray, mask: np.ndarray) -> list[tuple[float, float]]:
    """Time intervals where mask is true (sample resolution)."""
    out, i, n = [], 0, len(t)
    while i < n:
        if mask[i]:
            j = i
            while j + 1 < n and mask[j + 1]:
                j += 1
            out.append((float(t[i]), float(t[j])))
            i = j + 1
        else:
            i += 1
    return out


def fig5_bounded_F0(runs: Sequence[RunData], names: Sequence[str]) -> Figure:
    """F0 raw (eq. 57 with the PD command) and F0 applied (eq. 58) of each run (paper fig. 5).

    Raw values beyond the axis (±3 F0*) are cut off by the axis.
    """
    fig, axes = plt.subplots(1, len(runs), figsize=_SIZE, dpi=DPI, sharey=True, squeeze=False)
    for ax, r, name in zip(axes[0], runs, names, strict=True):
        t, c = r.col["t"], r.col
        f0 = r.F0_max or float(np.nanmax(np.abs(c["F0"])))
        lo, hi = _zoom_range(r.windows, r.summary.get("t_asc_s", []), t, 0.35)
        raw = np.where(np.abs(c["F0_raw"]) < 20 * f0, c["F0_raw"], np.nan)  # cut off far out
        ax.plot(t, raw, color=_C_RAW, lw=1.1, label="F0 raw, eq. 57")
        ax.plot(t, c["F0"], color=_C_APPLIED, lw=1.8, label="F0 applied, eq. 58")
        _f0_lines(ax, f0, f"±F0* = ±{f0:g} N")
        _shade(ax, r.windows)
        _asc_lines(ax, r.summary.get("t_asc_s", []))
        ax.set_xlim(lo, hi)
        ax.set_ylim(-3 * f0, 3 * f0)
        ax.set_xlabel("time t (s)")
        ax.set_title(f"{name}: {r.label}", fontsize=10)
    axes[0][0].set_ylabel("F0 (N)")
    axes[0][0].legend(loc="lower left")
    fig.suptitle("Fig. 5 - bounded F0 in the neighbourhood (raw F0 beyond ±3 F0* off the axis)")
    fig.tight_layout()
    return fig


def fig6_alpha_hat(runs: Sequence[RunData], names: Sequence[str]) -> Figure:
    """The deviations α̂ of θ̈1R, θ̈2R, θ̈3R (eq. 56) around each run's neighbourhood (fig. 6)."""
    fig, axes = plt.subplots(1, len(runs), figsize=_SIZE, dpi=DPI, sharey=True, squeeze=False)
    colours = ("#1f77b4", "#ff7f0e", "#9467bd")
    for ax, r, name in zip(axes[0], runs, names, strict=True):
        t = r.col["t"]
        lo, hi = _zoom_range(r.windows, [], t, 0.15)
        for i, col in enumerate(colours):
            ax.plot(
                t,
                r.col[f"alpha_hat_R{i + 1}"],
                color=col,
                lw=1.4,
                label=f"α̂{i + 1}R (deviation of θ̈{i + 1}R)",
            )
        _shade(ax, r.windows)
        _asc_lines(ax, r.summary.get("t_asc_s", []))
        ax.set_xlim(lo, hi)
        ax.set_xlabel("time t (s)")
        ax.set_title(f"{name}: {r.label}", fontsize=10)
    axes[0][0].set_ylabel("acceleration deviation α̂ (rad/s²)")
    axes[0][0].legend(loc="best")
    fig.suptitle("Fig. 6 - deviations of the right arm's joint accelerations (eq. 56, weights Ŵ_R)")
    fig.tight_layout()
    return fig


def fig_path(r: RunData, title: str) -> Figure:
    """Modified vs planned path of P (x-y, m) and |P − P*| over time (mm) (paper figs. 7, 8)."""
    c, t = r.col, r.col["t"]
    fig, (ax, ax2) = plt.subplots(
        1, 2, figsize=_SIZE, dpi=DPI, gridspec_kw={"width_ratios": [1, 1.25]}
    )
    win = np.zeros(t.size, dtype=bool)
    for a, b in r.windows:
        win |= (t >= a) & (t <= b)
    ax.plot(c["x_p_plan"], c["y_p_plan"], color=_C_PLAN, ls="--", lw=1.6, label="planned P*")
    ax.plot(c["x_p"], c["y_p"], color=_C_ACT, lw=1.6, label="actual P")
    if win.any():
        ax.plot(
            np.where(win, c["x_p"], np.nan),
            np.where(win, c["y_p"], np.nan),
            color=_C_APPLIED,
            lw=2.6,
            label="in the neighbourhood",
        )
    ax.plot(c["x_p"][0], c["y_p"][0], "ko", ms=5, label="start")
    ax.plot(c["x_p"][-1], c["y_p"][-1], "ks", ms=5, mfc="w", label=f"end (t = {t[-1]:g} s)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x_p (m)")
    ax.set_ylabel("y_p (m)")
    ax.set_title("path of P in the plane")
    ax.legend(loc="best")
    dev = c["dev_P"] * 1e3
    k = int(np.nanargmax(dev)) if np.isfinite(dev).any() else 0
    ax2.plot(t, dev, color=_C_ACT, lw=1.5, label=f"|P − P*| (max {dev[k]:.1f} mm at {t[k]:.2f} s)")
    _shade(ax2, r.windows)
    _asc_lines(ax2, r.summary.get("t_asc_s", []))
    lo, hi = _deviation_range(t, dev, r.windows)
    ax2.set_xlim(lo, hi)
    ax2.set_xlabel("time t (s)")
    ax2.set_ylabel("path deviation |P − P*| (mm)")
    ax2.set_ylim(0, 1.25 * max(float(np.nanmax(dev)) if dev.size else 0.0, 1e-6))
    ax2.set_title(f"path deviation over time ({lo:.1f}-{hi:.1f} s)")
    ax2.legend(loc="upper right")
    e = r.summary.get("energy_J")
    fig.suptitle(f"{title}: {r.label}" + (f", energy {e:.2f} J" if e is not None else ""))
    fig.tight_layout()
    return fig


def _deviation_range(t: np.ndarray, dev: np.ndarray, windows) -> tuple[float, float]:
    """Time range around the deviation: from 0.3 s before it exceeds 0.1 % of its peak (or
    the neighbourhood starts) to 0.3 s after it last exceeds 1 % of its peak."""
    peak = float(np.nanmax(dev)) if dev.size else 0.0
    if not peak > 0:
        return float(t[0]), float(t[-1])
    on = np.flatnonzero(dev > 1e-3 * peak)
    late = np.flatnonzero(dev > 1e-2 * peak)
    a = min([float(t[on[0]])] + [w[0] for w in windows]) - 0.3
    b = max([float(t[late[-1]])] + [w[1] for w in windows]) + 0.3
    return max(float(t[0]), a), min(float(t[-1]), b)


def _save(fig: Figure, path: Path) -> Path:
    from experiments.output.atomic import atomic_path

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        with atomic_path(path, path.suffix) as tmp:
            fig.savefig(tmp, dpi=DPI)
    finally:
        plt.close(fig)
    return path


def paper_figures(base: Scenario, run_a: Path, run_b: Path, out_dir: Path) -> list[Path]:
    """Write the equivalents of the paper's figures 4-8 as PNGs into out_dir.

    Args:
        base: the scenario whose planned motion fig. 4 shows.
        run_a: run folder of the first neighbourhood (paper: F0* = 50 N, 2.84-3.24 s).
        run_b: run folder of the second (paper: 2.64-3.44 s).
        out_dir: folder for the PNGs (created).

    Returns:
        The paths written, in figure order.
    """
    a, b = read_run(run_a), read_run(run_b)
    out = Path(out_dir)
    t_asc = a.summary.get("t_asc_s") or []
    names = ("run a", "run b")
    return [
        _save(fig4_planned_F0(base, t_asc), out / "fig4_F0_planned.png"),
        _save(fig5_bounded_F0([a, b], names), out / "fig5_F0_bounded.png"),
        _save(fig6_alpha_hat([a, b], names), out / "fig6_alpha_hat.png"),
        _save(fig_path(a, "Fig. 7 - modified path of P, run a"), out / "fig7_path_a.png"),
        _save(fig_path(b, "Fig. 8 - modified path of P, run b"), out / "fig8_path_b.png"),
    ]


# --- trade-off ----------------------------------------------------------------------------


def _num(v: object) -> float:
    if v is None or (isinstance(v, str) and v.strip() in ("", "none", "None", "null")):
        return float("nan")
    try:
        return float(v)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return float("nan")


def _true(v: object) -> bool:
    if isinstance(v, str):
        return v.strip().lower() in ("true", "1", "yes")
    return bool(v)


def tradeoff_plot(rows: Sequence[Mapping[str, object]]) -> Figure:
    """Energy vs peak path deviation over the runs of a sweep (rows as in sweep.csv).

    Completed runs are coloured by neighbourhood width: circles for threshold neighbourhoods
    (labelled F0*, width), squares for explicit windows (labelled with the window, when the
    row's ``neighbourhood`` is "explicit"). Failed runs are red crosses where they have
    values (up to the stop), and listed in a note otherwise.
    """
    w = np.array([_num(r.get("width_s")) for r in rows])
    f0 = np.array([_num(r.get("F0_max_N")) for r in rows])
    e = np.array([_num(r.get("energy_J")) for r in rows])
    d = np.array([_num(r.get("max_path_deviation_m")) for r in rows]) * 1e3
    ok = np.array([_true(r.get("completed")) for r in rows], dtype=bool)
    explicit = np.array([str(r.get("neighbourhood", "")) == "explicit" for r in rows])
    has = np.isfinite(e) & np.isfinite(d)
    fig, ax = plt.subplots(figsize=(9.0, 6.0), dpi=DPI)
    good = ok & has
    finite_w = w[good & np.isfinite(w)]
    norm = plt.Normalize(*(finite_w.min(), finite_w.max())) if finite_w.size else None
    sc = None
    for sel, marker, label in (
        (good & ~explicit, "o", "completed, threshold neighbourhood"),
        (good & explicit, "s", "completed, explicit window"),
    ):
        if sel.any():
            sc = ax.scatter(
                d[sel],
                e[sel],
                c=w[sel],
                cmap="viridis",
                norm=norm,
                s=60,
                marker=marker,
                zorder=3,
                edgecolors="k",
                linewidths=0.5,
                label=label,
            )
    if sc is not None and norm is not None:
        fig.colorbar(sc, ax=ax, label="neighbourhood width (s)")
    bad = ~ok & has
    # the y range is that of the completed runs; failed runs (whose energies up to the stop
    # can be 20x larger) are drawn clipped at the top edge, labelled with their real energy
    e_plot = e.copy()
    top = None
    if good.any():
        lo, hi = float(e[good].min()), float(e[good].max())
        span = max(hi - lo, 0.1 * max(abs(hi), 1.0))
        top = hi + 1.2 * span
        ax.set_ylim(max(0.0, lo - 0.5 * span), top)
        e_plot = np.where(bad & (e > top), top - 0.04 * span, e)
    if bad.any():
        ax.scatter(
            d[bad],
            e_plot[bad],
            marker="x",
            color="#d62728",
            s=70,
            zorder=4,
            label="not completed (values up to the stop)",
        )
    grid = grid_keys(rows)
    for i, r in enumerate(rows):
        if not has[i]:
            continue
        width = f"{w[i]:.2f} s" if np.isfinite(w[i]) else ""
        if explicit[i] and r.get("window_s"):
            text = f"window {r.get('window_s')} s"
        else:
            text = ", ".join(x for x in (f"{f0[i]:g} N" if np.isfinite(f0[i]) else "", width) if x)
        if grid:  # the swept values of the grid and the zip (kp with its kd ...)
            text += "; " + ", ".join(f"{_short(k)} {_fmt(r.get(k))}" for k in grid)
        if not ok[i]:
            continue  # listed in the note below: their markers sit together at the top edge
        off = (6, -12) if explicit[i] else (6, 4)
        ax.annotate(text, (d[i], e_plot[i]), xytext=off, textcoords="offset points", fontsize=8)
    stopped = [
        f"{r.get('name')}: {e[i]:.0f} J, {d[i]:.0f} mm" for i, r in enumerate(rows) if bad[i]
    ]
    if stopped:
        ax.text(
            0.99, 0.02, "not completed (values up to the stop, clipped at the top):\n"
            + "\n".join(stopped), transform=ax.transAxes, fontsize=8, color="#d62728",
            va="bottom", ha="right",
            bbox={"facecolor": "white", "alpha": 0.85, "edgecolor": "#d62728"},
        )
    missing = [str(r.get("name") or i) for i, r in enumerate(rows) if not has[i]]
    if missing:
        ax.text(
            0.01,
            0.01,
            "no values (not completed): " + ", ".join(missing),
            transform=ax.transAxes,
            fontsize=8,
            color="#d62728",
            va="bottom",
        )
    ax.set_xlabel("peak path deviation max |P − P*| (mm)")
    ax.set_ylabel("energy ∫Σ|τω| dt (J)")
    ax.set_title("Energy vs path deviation over the sweep (labels: F0*, neighbourhood width)")
    if good.any() or bad.any():
        ax.legend(loc="best")
    ax.margins(x=0.12, y=0.12 if top is None else 0.0)
    fig.tight_layout()
    return fig


SWEEP_ROW_KEYS = ("name", "neighbourhood", "width_s", "F0_max_N", "window_s", "energy_J",
                  "max_abs_torque_Nm", "max_path_deviation_m", "max_abs_F0_N", "completed",
                  "error", "checks_passed", "energy_abs_net_power_J", *TABLE_KEYS)
"""The columns of a sweep row that are not swept keys (experiments/commands/sweep.py)."""


def grid_keys(rows: Sequence[Mapping[str, object]]) -> list[str]:
    """The swept keys of a sweep's rows ([sweep.grid], [sweep.zip]), in column order."""
    keys: list[str] = []
    for r in rows:
        keys += [k for k in r if k not in SWEEP_ROW_KEYS and not k.startswith("_")
                 and k not in keys]  # fmt: skip
    return keys


def _short(key: str) -> str:
    """control.params.kp -> kp, control.kd -> kd (the key's last part)."""
    return key.rsplit(".", 1)[-1]


def _fmt(v: object) -> str:
    if isinstance(v, float):
        return f"{v:g}"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    return str(v)


def tradeoff_figure(rows: list[dict], path: Path) -> Path:
    """Write the energy vs deviation trade-off plot (see :func:`tradeoff_plot`) to path."""
    if not rows:
        raise TestbedError(f"{path}: no sweep rows to plot")
    return _save(tradeoff_plot(rows), path)
