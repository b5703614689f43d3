"""Figures (experiments/output/figures.py): the PNGs are written with the expected size, and what
they draw is the run folders' data (and eq. 57 on the planned motion for fig. 4)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pytest
from PIL import Image

from controller.errors import TestbedError
from controller.law import threshold_windows
from controller.params import PAPER_START, Scenario
from controller.planner import simulate
from experiments.output import figures
from experiments.output.folders import write_run

SIZE = (1300, 676)  # figures._SIZE (10 x 5.2 in) at DPI 130, px


def _shifted() -> Scenario:
    """The paper motion started 2.5 s later on its own path, 1 s long: ASC at ~0.54 s."""
    scn = Scenario()
    v = scn.trajectory.velocity
    start = tuple(p + 2.5 * dv for p, dv in zip(PAPER_START, v, strict=True))
    return dataclasses.replace(
        scn, trajectory=dataclasses.replace(scn.trajectory, start=start, duration=1.0)
    )


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> tuple[Scenario, Path, Path]:
    np.seterr(all="ignore")
    base = _shifted()
    wide = dataclasses.replace(base, control=dataclasses.replace(base.control, window=(0.34, 0.74)))
    root = tmp_path_factory.mktemp("runs")
    a = write_run(simulate(base), root / "a")
    b = write_run(simulate(wide), root / "b")
    return base, a, b


def _png_size(path: Path) -> tuple[int, int]:
    with Image.open(path) as im:
        arr = np.asarray(im.convert("L"), dtype=float)
        assert arr.std() > 5, f"{path} looks blank"  # grey levels 0-255
        return im.size


def test_paper_figures_written(runs, tmp_path):
    base, a, b = runs
    out = figures.paper_figures(base, a, b, tmp_path / "fig")
    names = [p.name for p in out]
    assert names == [
        "fig4_F0_planned.png",
        "fig5_F0_bounded.png",
        "fig6_alpha_hat.png",
        "fig7_path_a.png",
        "fig8_path_b.png",
    ]
    for p in out:
        assert p.stat().st_size > 20_000, p
        assert _png_size(p) == SIZE, p
    assert sorted(x.name for x in (tmp_path / "fig").iterdir()) == sorted(names)  # no temps


def test_fig4_shades_the_threshold_neighbourhood(runs):
    base, a, _ = runs
    t_asc = figures.read_run(a).summary["t_asc_s"]
    fig = figures.fig4_planned_F0(base, t_asc, n=20001)
    ax = fig.axes[0]
    assert ax.get_xlabel() == "time t (s)" and ax.get_ylabel() == "F0 (N)"
    spans = [p for p in ax.patches if p.get_label() == "|F0| > F0*"]
    assert len(spans) == 1
    x0 = spans[0].get_x()  # axvspan is a Rectangle in data x
    x1 = x0 + spans[0].get_width()
    ((w0, w1),) = threshold_windows(base)  # bisection to 1e-9 s
    step = base.trajectory.duration / 20000  # the figure's sampling, s
    assert w0 <= x0 <= w0 + step and w1 - step <= x1 <= w1
    asc = [ln for ln in ax.lines if ln.get_label() == "ASC (planned motion)"]
    assert asc[0].get_xdata()[0] == pytest.approx(t_asc[0], abs=0)
    plt.close(fig)


def test_fig5_and_fig6_draw_the_csv_columns(runs):
    _, a, b = runs
    ra, rb = figures.read_run(a), figures.read_run(b)
    fig = figures.fig5_bounded_F0([ra, rb], ["run a", "run b"])
    for ax, r in zip(fig.axes, (ra, rb), strict=True):
        (applied,) = [ln for ln in ax.lines if ln.get_label() == "F0 applied, eq. 58"]
        np.testing.assert_array_equal(applied.get_ydata(), r.col["F0"])
        assert ax.get_xlabel() == "time t (s)"
        lo, hi = ax.get_xlim()
        assert lo <= r.windows[0][0] and hi >= r.windows[0][1]
    assert fig.axes[0].get_ylabel() == "F0 (N)"
    plt.close(fig)
    fig = figures.fig6_alpha_hat([ra, rb], ["run a", "run b"])
    assert fig.axes[0].get_ylabel() == "acceleration deviation α̂ (rad/s²)"
    lines = [ln for ln in fig.axes[1].lines if ln.get_label().startswith("α̂2R")]
    np.testing.assert_array_equal(lines[0].get_ydata(), rb.col["alpha_hat_R2"])
    plt.close(fig)


def test_fig_path_draws_planned_and_actual(runs):
    _, a, _ = runs
    r = figures.read_run(a)
    fig = figures.fig_path(r, "Fig. 7")
    ax, ax2 = fig.axes
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("x_p (m)", "y_p (m)")
    assert ax2.get_ylabel() == "path deviation |P − P*| (mm)"
    lines = {ln.get_label(): ln for ln in ax.lines}
    np.testing.assert_array_equal(lines["planned P*"].get_xdata(), r.col["x_p_plan"])
    np.testing.assert_array_equal(lines["actual P"].get_ydata(), r.col["y_p"])
    (dev,) = ax2.lines[:1]
    np.testing.assert_allclose(dev.get_ydata(), r.col["dev_P"] * 1e3, rtol=1e-15)
    peak = r.summary["max_path_deviation_m"] * 1e3
    assert f"max {peak:.1f} mm" in dev.get_label()
    plt.close(fig)


def _rows():
    return [
        dict(
            name="w1",
            width_s="0.4",
            F0_max_N="50",
            window_s="",
            energy_J="43.5",
            max_path_deviation_m="0.25",
            completed="True",
        ),
        dict(
            name="w2",
            width_s=0.2,
            F0_max_N=100.0,
            window_s="2.9389-3.1390",
            energy_J=30.8,
            max_path_deviation_m=0.117,
            completed=True,
        ),
        dict(
            name="w3",
            neighbourhood="explicit",
            width_s="0.8",
            F0_max_N="50",
            window_s="2.64-3.44",
            energy_J="47.9",
            max_path_deviation_m="0.265",
            completed="true",
        ),
        dict(
            name="f20",
            width_s="1.0",
            F0_max_N="20",
            window_s="",
            energy_J="112.0",
            max_path_deviation_m="0.29",
            completed="False",
        ),
        dict(
            name="broken",
            width_s="",
            F0_max_N="10",
            window_s="",
            energy_J="",
            max_path_deviation_m="",
            completed="False",
        ),
    ]


def test_tradeoff_figure(tmp_path):
    rows = _rows()
    fig = figures.tradeoff_plot(rows)
    ax = fig.axes[0]
    assert ax.get_xlabel() == "peak path deviation max |P − P*| (mm)"
    assert ax.get_ylabel() == "energy ∫Σ|τω| dt (J)"
    sets = {c.get_label(): np.asarray(c.get_offsets()) for c in ax.collections}
    np.testing.assert_allclose(
        sets["completed, threshold neighbourhood"], [[250.0, 43.5], [117.0, 30.8]], rtol=1e-12
    )
    np.testing.assert_allclose(sets["completed, explicit window"], [[265.0, 47.9]], rtol=1e-12)
    # the failed run's 112 J lies far above the completed runs' range: its marker is clipped
    # to the top edge of that range and its real value is in the note
    bad = sets["not completed (values up to the stop)"]
    lo, top = ax.get_ylim()
    assert bad[0, 0] == pytest.approx(290.0, rel=1e-12) and 47.9 < bad[0, 1] < top < 112.0
    texts = [t.get_text() for t in ax.texts]
    assert "50 N, 0.40 s" in texts
    assert any("f20: 112 J, 290 mm" in t for t in texts)
    assert "window 2.64-3.44 s" in texts
    assert any("broken" in t for t in texts)
    plt.close(fig)
    p = figures.tradeoff_figure(rows, tmp_path / "tradeoff.png")
    assert _png_size(p) == (1170, 780)  # 9 x 6 in at 130 dpi
    with pytest.raises(TestbedError, match="no sweep rows"):
        figures.tradeoff_figure([], tmp_path / "empty.png")


def test_not_a_run_folder(tmp_path):
    with pytest.raises(TestbedError, match="not a run folder"):
        figures.read_run(tmp_path)
