"""The batch option against the process pool on the default sweep (docs/performance.md).

    python -m experiments.studies.batch_vs_pool [--repeats N] [--workers W]

Times the default sweep's runs (simulations only, no writing) on a pool of W spawned
processes running run_mujoco and as one experiments.sim.batch.run_batch with W threads, and
checks that both give bit-identical results.
"""

from __future__ import annotations

import time

import numpy as np

from controller.params import Scenario
from controller.result import RunResult
from experiments.sim.batch import run_batch
from experiments.sim.simulate import run_mujoco

__all__ = ["main"]


def _pool_run(scenario: Scenario) -> RunResult:
    return run_mujoco(scenario)


def _same(a: RunResult, b: RunResult) -> bool:
    """Bit-for-bit equal samples (t, q, q̇, τ, λ, F0, MuJoCo λ) and completion."""
    return (
        a.completed == b.completed
        and all(
            np.array_equal(getattr(a, k), getattr(b, k))
            for k in ("t", "q", "dq", "tau", "lam", "F0")
        )
        and all(np.array_equal(a.extra[k], b.extra[k]) for k in a.extra if k.startswith("mj_"))
    )


def main(argv: list[str] | None = None) -> int:
    """Measure the batch against a 2-process pool of run_mujoco on the default sweep."""
    import argparse
    import concurrent.futures as cf
    import multiprocessing
    import os
    import resource
    import statistics

    from experiments.commands.sweep_spec import default_sweep

    ap = argparse.ArgumentParser(description=main.__doc__)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args(argv)
    scs = [r.scenario for r in default_sweep().runs]
    print(f"{len(scs)} runs, {os.cpu_count()} cores, load {os.getloadavg()[0]:.2f}")
    t_pool, t_batch, c_pool, c_batch, pool, bat = [], [], [], [], None, None
    for _ in range(args.repeats):
        t0, c0 = time.perf_counter(), resource.getrusage(resource.RUSAGE_CHILDREN)
        ctx = multiprocessing.get_context("spawn")
        with cf.ProcessPoolExecutor(args.workers, mp_context=ctx) as ex:
            pool = list(ex.map(_pool_run, scs))
        c1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        t_pool.append(time.perf_counter() - t0)
        c_pool.append(c1.ru_utime + c1.ru_stime - c0.ru_utime - c0.ru_stime)
        t0, c0 = time.perf_counter(), time.process_time()
        tm: dict[str, float] = {}
        bat = run_batch(scs, nthread=args.workers, timing=tm)
        t_batch.append(time.perf_counter() - t0)
        c_batch.append(time.process_time() - c0)
        print(f"pool {t_pool[-1]:.2f} s wall, {c_pool[-1]:.2f} s CPU;  batch {t_batch[-1]:.2f} s "
              f"wall, {c_batch[-1]:.2f} s CPU (" + ", ".join(f"{k} {v:.2f}" for k, v in tm.items())
              + f");  load {os.getloadavg()[0]:.2f}", flush=True)
    same = all(_same(a, b) for a, b in zip(pool, bat, strict=True))
    med = statistics.median
    print(f"median: pool ({args.workers} processes) {med(t_pool):.2f} s wall / "
          f"{med(c_pool):.2f} s CPU, batch ({args.workers} threads) {med(t_batch):.2f} s wall / "
          f"{med(c_batch):.2f} s CPU; "
          f"results bit-identical: {same}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
