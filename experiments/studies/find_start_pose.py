"""Determine the paper's unstated start pose from its reported ASC time and neighbourhood.

The paper gives the velocities (0.0416, 0.0208) m/s, 0.05 rad/s, the L12-R1 ASC at t = 3.04 s
and the F0* = 50 N neighbourhood 2.84-3.24 s, but not the start pose (x_p0, y_p0, θb0) nor the
elbow signs. This script searches them: a coarse grid over the pose and all four elbow
combinations, then a local pattern search on

    cost = (t_ASC - 3.04)² + (t0 - 2.84)² + (t1 - 3.24)²        (s²)

where t_ASC and [t0, t1] come from the planned motion alone (no gains involved). F0 depends
on the right arm and the object only, so σL is not determined by these data (σL = +1 kept).

The free search finds a one-parameter family of poses that all match within the paper's
rounding (±5 ms on numbers printed to 0.01 s). The choice made: the member with θb0 = 0 (the
object level at the start, the natural example and the family member nearest the hint
(0.15, 0.06, 0)), fitted in (x_p0, y_p0) and rounded to 0.1 mm, provided its residuals stay
within the rounding.

    python -m experiments.studies.find_start_pose [--coarse-step 0.01]
"""

from __future__ import annotations

import argparse
import itertools
import sys

import numpy as np

from controller.errors import KinematicsError
from controller.f0 import f0_raw, h0_coefficients
from controller.kinematics import object_to_joints
from controller.params import SystemParams, TrajectoryParams

TARGET = (3.04, 2.84, 3.24)
ROUNDING = 0.005  # s: the paper prints these times to 0.01 s
F0_STAR = 50.0


def features(
    sys_: SystemParams, start, elbows, traj: TrajectoryParams, dt: float = 0.005
) -> tuple[float, float, float] | None:
    """(t_ASC, t0, t1) of L12-R1 on the planned motion, by linear interpolation; None if the
    motion is infeasible or has no single ASC with a neighbourhood around it."""
    t = np.arange(int(round(traj.duration / dt)) + 1) * dt
    v = np.asarray(traj.velocity)
    pose = np.asarray(start) + v * t[:, None]
    try:
        q, dq, ddq = object_to_joints(sys_, pose, np.broadcast_to(v, pose.shape), None, elbows)
    except KinematicsError:
        return None
    K, K0, z = h0_coefficients(sys_, q, dq)
    F0 = f0_raw(sys_, np.einsum("ij,ij->i", K, ddq[:, 3:6]) + K0, z)
    sgn = np.sign(z)
    idx = np.flatnonzero(sgn[:-1] * sgn[1:] < 0)
    if len(idx) != 1:
        return None
    i = idx[0]
    t_asc = t[i] + dt * z[i] / (z[i] - z[i + 1])
    g = np.abs(F0) - F0_STAR
    lo = i
    while lo > 0 and g[lo] > 0:
        lo -= 1
    hi = i + 1
    while hi < len(t) - 1 and g[hi] > 0:
        hi += 1
    if g[lo] > 0 or g[hi] > 0:
        return None
    t0 = t[lo] + dt * (-g[lo]) / (g[lo + 1] - g[lo])
    t1 = t[hi - 1] + dt * g[hi - 1] / (g[hi - 1] - g[hi])
    return float(t_asc), float(t0), float(t1)


def cost(f) -> float:
    if f is None:
        return float("inf")
    return float(sum((a - b) ** 2 for a, b in zip(f, TARGET, strict=True)))


def refine(sys_, start, elbows, traj, step=0.004, tol=1e-7):
    """Pattern search around start; returns (start, cost)."""
    x = np.asarray(start, dtype=float)
    c = cost(features(sys_, x, elbows, traj))
    scale = np.array([1.0, 1.0, 5.0])  # θb steps in rad are 5x the position steps in m
    while step > tol:
        improved = False
        for k, s in itertools.product(range(3), (1.0, -1.0)):
            y = x.copy()
            y[k] += s * step * scale[k]
            cy = cost(features(sys_, y, elbows, traj))
            if cy < c:
                x, c, improved = y, cy, True
        if not improved:
            step /= 2
    return x, c


def search(coarse_step: float = 0.01, out=sys.stdout):
    sys_ = SystemParams()
    traj = TrajectoryParams()
    xs = np.arange(0.0, 0.30 + 1e-9, coarse_step)
    ys = np.arange(-0.05, 0.25 + 1e-9, coarse_step)
    ths = np.arange(-0.4, 0.4 + 1e-9, 5 * coarse_step)
    found = []
    for elbows in itertools.product((1, -1), repeat=2):
        best = []
        for x0, y0, th0 in itertools.product(xs, ys, ths):
            c = cost(features(sys_, (x0, y0, th0), elbows, traj, dt=0.01))
            if c < 0.05**2 * 3:
                best.append((c, (x0, y0, th0)))
        best.sort()
        print(f"elbows {elbows}: {len(best)} coarse candidates", file=out)
        seen = []
        for _c, st in best[:12]:
            x, cx = refine(sys_, st, elbows, traj)
            f = features(sys_, x, elbows, traj, dt=0.001)
            if f is None or any(abs(a - b) > ROUNDING for a, b in zip(f, TARGET, strict=False)):
                continue
            if any(np.linalg.norm(x - s) < 1e-3 for s in seen):
                continue
            seen.append(x)
            found.append((elbows, x, f))
            print(
                f"  start = ({x[0]:.5f}, {x[1]:.5f}, {x[2]:.5f})  t_ASC = {f[0]:.4f} s  "
                f"window = [{f[1]:.4f}, {f[2]:.4f}] s",
                file=out,
            )
    if not found:
        print("no start pose reproduces the paper's times within the rounding", file=out)
        return None
    # the θb0 = 0 member of the family: its own (x, y) grid, then the pattern search
    fits = []
    for elbows in sorted({e for e, _, _ in found}, reverse=True):
        grid = []
        for x0, y0 in itertools.product(xs, ys):
            for dx, dy in itertools.product((0.0, coarse_step / 2), repeat=2):
                f = features(sys_, (x0 + dx, y0 + dy, 0.0), elbows, traj, dt=0.01)
                grid.append((cost(f), (x0 + dx, y0 + dy)))
        grid.sort()
        for _, xy0 in grid[:6]:
            xy, c = _refine_xy(sys_, xy0, elbows, traj)
            fits.append((c, elbows, xy))
    c, elbows, xy = min(fits, key=lambda e: e[0])
    start = (round(float(xy[0]), 4), round(float(xy[1]), 4), 0.0)
    f = features(sys_, start, elbows, traj, dt=0.0005)
    ok = f is not None and all(abs(a - b) <= ROUNDING for a, b in zip(f, TARGET, strict=False))
    if not ok:
        elbows, x, f = min(found, key=lambda e: np.linalg.norm(e[1] - np.array([0.15, 0.06, 0])))
        start = tuple(round(float(v), 4) for v in x)
    print(
        f"chosen: elbows = {elbows}, start = ({start[0]:.4f}, {start[1]:.4f}, {start[2]:.4f}), "
        f"t_ASC = {f[0]:.4f} s, window = [{f[1]:.4f}, {f[2]:.4f}] s",
        file=out,
    )
    return elbows, start, f


def _refine_xy(sys_, xy, elbows, traj, step=0.004, tol=1e-7):
    """Pattern search in (x_p0, y_p0) with θb0 = 0."""
    x = np.asarray(xy, dtype=float)

    def c(v):
        return cost(features(sys_, (v[0], v[1], 0.0), elbows, traj, dt=0.001))

    cx = c(x)
    while step > tol:
        improved = False
        for k, s in itertools.product(range(2), (1.0, -1.0)):
            y = x.copy()
            y[k] += s * step
            cy = c(y)
            if cy < cx:
                x, cx, improved = y, cy, True
        if not improved:
            step /= 2
    return x, cx


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--coarse-step", type=float, default=0.01, help="grid step in m (θb: 5x)")
    args = p.parse_args(argv)
    return 0 if search(args.coarse_step) else 1


if __name__ == "__main__":
    raise SystemExit(main())
