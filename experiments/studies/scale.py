"""The default robustness study's wall time on 1 and 2 workers and on a Dask LocalCluster, and a
10,000-run projection (issue 17.6; docs/performance.md#scale).

    python -m experiments.studies.scale [--out out/scale] [--skip-dask] [--record]

Runs the study of ``asc-testbed robustness`` without a file (60 runs: 6 methods x the model
and 4 plants with ±10 % masses x 2 clocks) into a fresh folder per executor: 1 worker,
2 workers (process pool), a Dask LocalCluster of 2 single-threaded worker processes; no
figures, recordings only with ``--record``. Reports the wall time, runs/s and the seconds
per run on one worker (wall / runs).

Projection: a study of N runs on W workers takes about N c / (W e) + s, with c the measured
seconds per run on one worker, e the parallel efficiency measured here on 2 workers (wall on
1 / (2 x wall on 2)) and s the fixed start-up (the study's resolution and the workers' first
compile or cache load). It assumes runs of the default study's mix and length (10 s motions),
workers like these cores, and a scheduler that keeps every worker busy (Dask's default);
the network and the result transfer of a real cluster are not in it.

Prints a markdown table and writes DIR/scale.json.
"""

from __future__ import annotations

import argparse
import json
import shutil
import time
from pathlib import Path

from experiments.commands.robustness import load_robustness, run_robustness

__all__ = ["main", "projection"]


def projection(n_runs: int, workers: int, per_run_s: float, efficiency: float,
               startup_s: float) -> float:  # fmt: skip
    """Wall seconds of n_runs on workers, from the measured per-run cost (module text)."""
    return n_runs * per_run_s / (workers * efficiency) + startup_s


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("out/scale"))
    ap.add_argument("--skip-dask", action="store_true")
    ap.add_argument("--record", action="store_true", help="write each run's recording")
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    study = load_robustness(None)
    resolve_s = time.perf_counter() - t0
    n = len([s for s in study.runs if s.error is None])
    rows = []
    executors = [("1 worker", {"workers": 1}, None), ("2 workers", {"workers": 2}, None)]
    if not args.skip_dask:
        executors.append(("Dask LocalCluster (2 processes)", {}, "dask"))
    for label, kw, kind in executors:
        cluster = None
        if kind == "dask":
            from distributed import LocalCluster

            cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                   dashboard_address=None)  # fmt: skip
            kw = {"scheduler": cluster.scheduler_address}
        folder = args.out / ("dask" if kind else f"workers{kw['workers']}")
        shutil.rmtree(folder, ignore_errors=True)
        try:
            t0 = time.perf_counter()
            out = run_robustness(study, folder, record=args.record, figures=False,
                                 progress=False, **kw)  # fmt: skip
            wall = time.perf_counter() - t0
        finally:
            if cluster is not None:
                cluster.close()
        done = sum(1 for r in out.rows if r.get("completed") in (True, "True", 1))
        rows.append({"executor": label, "runs": n, "wall_s": wall, "runs_per_s": n / wall,
                     "completed": done})  # fmt: skip
    w1 = rows[0]["wall_s"]
    per_run = w1 / n
    eff = w1 / (2.0 * rows[1]["wall_s"])
    startup = resolve_s + 5.0  # the resolution and a worker's first kernel load (~5 s)
    proj = {w: projection(10_000, w, per_run, min(eff, 1.0), startup) for w in (2, 16, 64, 256)}
    res = {"runs": n, "resolution_s": resolve_s, "executors": rows, "per_run_s_1_worker": per_run,
           "parallel_efficiency_2_workers": eff, "record": args.record,
           "projection_10000_runs_s": proj}  # fmt: skip
    (args.out / "scale.json").write_text(json.dumps(res, indent=2) + "\n")
    print(f"default robustness study: {n} runs, resolved in {resolve_s:.1f} s, "
          f"recordings {'on' if args.record else 'off'}, figures off\n")
    print("| executor | runs | completed | wall s | runs/s |")
    print("|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['executor']} | {r['runs']} | {r['completed']} | {r['wall_s']:.1f} | "
              f"{r['runs_per_s']:.3f} |")
    print(f"\nper run on one worker {per_run:.2f} s; efficiency on 2 workers {eff:.2f}\n")
    print("| 10,000 runs on | projected wall |")
    print("|---|---|")
    for w, s in proj.items():
        print(f"| {w} workers | {s / 3600:.2f} h ({s:,.0f} s) |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
