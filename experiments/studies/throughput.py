"""How fast studies resolve and run: the numbers of docs/sweeps.md#large-studies (issue 18).

    python -m experiments.studies.throughput [--out out/throughput] [--runs 8] [--skip-dask]

* Resolution: a sweep file of N F0* values (N = 1,000 and 100,000) resolved and validated
  by :func:`experiments.commands.sweep_spec.load_sweep` (what ``asc-testbed sweep`` does before
  any run); wall time and per run.
* Throughput: runs per second of a sweep (``--runs`` F0* values on the paper motion, the
  compiled paper law) and of a robustness study (methods paper and lqr, ±10 % masses,
  ``--runs`` / 2 plants each), on 1 worker, 2 workers (process pool) and a Dask LocalCluster
  of 2 single-threaded worker processes; no recordings, no figures; a fresh folder each.

Prints a markdown table and writes DIR/throughput.json.
"""

from __future__ import annotations

import argparse
import json
import shutil
import tempfile
import time
from pathlib import Path

from experiments.commands.robustness import build_robustness, run_robustness
from experiments.commands.sweep import run_sweep
from experiments.commands.sweep_spec import build_sweep, load_sweep

__all__ = ["main"]


def resolution(n: int) -> float:
    """Seconds to load and resolve a sweep file of n F0* values."""
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "big.toml"
        vals = ", ".join(f"{50 + 100.0 * i / n:.6f}" for i in range(n))
        p.write_text(f"[sweep]\nF0_max = [{vals}]\n")
        t0 = time.perf_counter()
        spec = load_sweep(p, max_runs=None)
        dt = time.perf_counter() - t0
        assert len(spec.runs) == n
    return dt


def _executors(skip_dask: bool):
    yield "1 worker", {"workers": 1}, None
    yield "2 workers", {"workers": 2}, None
    if not skip_dask:
        yield "Dask LocalCluster (2 processes)", {}, "dask"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("out/throughput"))
    ap.add_argument("--runs", type=int, default=8)
    ap.add_argument("--skip-dask", action="store_true")
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    res: dict = {"resolution_s": {}, "throughput": []}
    for n in (1_000, 100_000):
        res["resolution_s"][n] = resolution(n)
    F0s = [50.0 + 10.0 * i for i in range(args.runs)]
    sweep = build_sweep(None, "<paper scenario>", [], F0s, [], {}, "<throughput sweep>")
    study = build_robustness({"methods": ["paper", "lqr"], "levels": [0.1],
                              "parameters": ["m1", "m2", "m3"],
                              "samples": max(1, args.runs // 2), "grid": {}},
                             None, "<paper scenario>", [], "<throughput study>")  # fmt: skip
    for label, kw, kind in _executors(args.skip_dask):
        cluster = None
        if kind == "dask":
            from distributed import LocalCluster

            cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                   dashboard_address=None)  # fmt: skip
            kw = {"scheduler": cluster.scheduler_address}
        try:
            for what, fn, n in (
                ("sweep", lambda o, kw=kw: run_sweep(sweep, o, record=False, figures=False,
                                              progress=False, **kw), len(sweep.runs)),
                ("robustness", lambda o, kw=kw: run_robustness(
                    study, o, record=False, figures=False, progress=False, **kw),
                 len(study.runs)),
            ):  # fmt: skip
                folder = args.out / f"{what}_{label.split()[0]}{label.split()[1][0]}"
                shutil.rmtree(folder, ignore_errors=True)
                t0 = time.perf_counter()
                fn(folder)
                wall = time.perf_counter() - t0
                res["throughput"].append({"study": what, "executor": label, "runs": n,
                                          "wall_s": wall, "runs_per_s": n / wall})  # fmt: skip
        finally:
            if cluster is not None:
                cluster.close()
    (args.out / "throughput.json").write_text(json.dumps(res, indent=2) + "\n")
    print("| runs resolved | wall s | per run µs |")
    print("|---|---|---|")
    for n, s in res["resolution_s"].items():
        print(f"| {n:,} | {s:.2f} | {1e6 * s / n:.0f} |")
    print("\n| study | executor | runs | wall s | runs/s |")
    print("|---|---|---|---|---|")
    for r in res["throughput"]:
        print(f"| {r['study']} | {r['executor']} | {r['runs']} | {r['wall_s']:.1f} | "
              f"{r['runs_per_s']:.3f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
