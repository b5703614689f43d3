"""ASC loci of a mechanism over its task plane (``asc-testbed map`` for system.mjcf).

For an actuated set S of the mechanism's joints (default: its motors; any set of as many
joints: what the ASCs would be with the motors there), the ASC locus at a fixed task angle θ
(three motors) is the zero set of S's ASC measure (route.asc_measure: det Φ_P / Π‖columns‖
of the passive block) over the task point's (x, y):

- a grid of ``n`` x ``n`` points over the box that holds the task chain's reach around its
  base, the planned path and the mechanism at its start pose (every joint's anchor), with a
  margin;
- the closed chain solved at every grid point by inverse kinematics (route.solve_ik) by
  continuation from the plan's start pose: a breadth-first fill from the grid point nearest
  x*(0), each point from a solved neighbour, so the map stays on the plan's working mode (the
  branch of each leg); a point where Newton does not converge, or converges to a pose more
  than ``JUMP`` rad from its neighbour's (another branch), is left out (not reachable on
  this mode: grey in the figure);
- the zero contour of the measure (contourpy, marching squares) with every vertex moved onto
  the zero set by bisection along its grid edge (inverse kinematics from the edge's solved
  end), so |measure| ≤ LOCUS_TOL at each drawn vertex; a vertex on an edge whose two ends
  were reached on two branches (a seam of the fill, more than JUMP apart: the sign differs
  with no zero between) is not drawn, the polyline split there (counted);
- the plan's crossings of S's ASC (route.crossings), each checked to lie within two grid
  spacings of the locus at its θ.

The inverse kinematics does not depend on S, so every set's map at one θ shares one grid.
"""

from __future__ import annotations

import copy
import itertools
import math
from collections import deque

import mujoco
import numpy as np

from controller.errors import KinematicsError
from experiments.mechanism.route import Plan, asc_measure, crossings, solve_ik

__all__ = ["with_set", "all_sets", "task_grid", "set_locus", "mechanism_maps", "LOCUS_TOL",
           "JUMP"]  # fmt: skip

LOCUS_TOL = 1e-6
"""Largest |ASC measure| accepted at a drawn vertex (dimensionless)."""
JUMP = 0.5
"""Largest joint change between neighbouring grid points of one working mode, rad (m)."""


def with_set(mech, actuated: tuple[str, ...]):
    """The mechanism with another actuated set (the same file; only the ASC measure and the
    names change): a shallow copy with actuated and passive replaced. The set has one joint
    per degree of freedom (n_task), so its passive block is square."""
    n = mech.n_task
    if len(actuated) != n or len(set(actuated)) != len(actuated):
        raise ValueError(f"a set of {n} distinct joints (one per degree of freedom), got "
                         f"{'-'.join(actuated)}")  # fmt: skip
    unknown = [j for j in actuated if j not in mech.joints]
    if unknown:
        raise ValueError(f"no joint {unknown[0]!r} (joints: {', '.join(mech.joints)})")
    m = copy.copy(mech)
    m.actuated = tuple(actuated)
    m.passive = tuple(j for j in mech.joints if j not in actuated)
    return m


def all_sets(mech) -> list[tuple[str, ...]]:
    """Every set of one joint per degree of freedom (the file's motors first, where they are
    such a set)."""
    own = tuple(mech.actuated)
    rest = [s for s in itertools.combinations(mech.joints, mech.n_task) if set(s) != set(own)]
    return [own, *rest] if len(own) == mech.n_task else rest


GRID_ITERATIONS = 12
"""Newton iterations at a grid point (from a neighbour's pose, 4-5 suffice inside the
workspace; a point that needs more is treated as out of reach on this mode)."""


HALVINGS = 30
"""Bisection steps of a locus vertex along its grid edge (the edge / 2^30: 1e-11 m here)."""


def _newton(mech, data: mujoco.MjData, target: np.ndarray, q0: np.ndarray) -> np.ndarray | None:
    """route.solve_ik's Newton with GRID_ITERATIONS iterations; None if it does not converge."""
    from experiments.mechanism.route import newton_ik

    return newton_ik(mech, data, target, q0, GRID_ITERATIONS)[0]


def _reach(mech, data: mujoco.MjData) -> tuple[np.ndarray, float]:
    """(base, reach): the position of the task site's chain's first body (the child of the
    world) and the sum of the offsets along the chain to the site, m: the site stays within
    reach of base for hinge chains (an upper bound; slides can extend it)."""
    m = mech.model
    sid = m.site(mech.task_site).id
    r = float(np.linalg.norm(m.site_pos[sid]))
    b = int(m.site_bodyid[sid])
    while b != 0 and m.body_parentid[b] != 0:
        r += float(np.linalg.norm(m.body_pos[b]))
        b = int(m.body_parentid[b])
    return data.xpos[b, :2].copy(), r


def _domain(mech, plan: Plan, q0: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """The grid's axes: the box around the task chain's base ± its reach, the mechanism's
    anchors at the start pose and the planned path, with a margin (m)."""
    data = mujoco.MjData(mech.model)
    data.qpos[:] = q0
    mujoco.mj_kinematics(mech.model, data)
    base, r = _reach(mech, data)
    pts = np.vstack([data.xanchor[:, :2], [plan.target(0.0)[:2], plan.target(plan.duration)[:2]],
                     base - r, base + r])  # fmt: skip
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    pad = 0.05 * float(np.max(hi - lo))
    lo, hi = lo - pad, hi + pad
    # shifted by an irrational fraction of a cell: no grid line through a symmetric point
    shift = (1.0 / math.pi) * (hi - lo) / (n - 1)
    return (np.linspace(lo[0], hi[0], n) + shift[0], np.linspace(lo[1], hi[1], n) + shift[1])


def task_grid(mech, plan: Plan, theta: float | None, n: int) -> dict:
    """The grid (x, y), the solved poses Q (n, n, nq; NaN where left out) at task angle theta
    (None: two motors), by the breadth-first continuation of the module text: first on a
    coarse grid (n/3 points) over the whole domain (grown, up to three times, while what it
    reaches touches its edge), then on n x n over the box of what it reached (two coarse
    cells wider)."""
    data = mujoco.MjData(mech.model)
    q_start = solve_ik(mech, data, plan.target(0.0), mech.home, 0.0)
    nc = max(11, n // 3)
    x, y = _domain(mech, plan, q_start, nc)
    for _ in range(3):  # a region cut by the domain's edge: the domain grown by half a side
        coarse = _fill(mech, plan, theta, x, y, q_start)
        ok = np.isfinite(coarse["Q"][..., 0])
        if not (ok[0].any() or ok[-1].any() or ok[:, 0].any() or ok[:, -1].any()):
            break
        wx, wy = 0.5 * (x[-1] - x[0]), 0.5 * (y[-1] - y[0])
        x = np.linspace(x[0] - wx, x[-1] + wx, nc)
        y = np.linspace(y[0] - wy, y[-1] + wy, nc)
    if ok.any():
        hx, hy = x[1] - x[0], y[1] - y[0]
        cols, rows = np.flatnonzero(ok.any(axis=0)), np.flatnonzero(ok.any(axis=1))
        x0, x1 = x[cols[0]] - 2 * hx, x[cols[-1]] + 2 * hx
        y0, y1 = y[rows[0]] - 2 * hy, y[rows[-1]] + 2 * hy
        shift = (1.0 / math.pi) / (n - 1)
        x = np.linspace(x0, x1, n) + shift * (x1 - x0)
        y = np.linspace(y0, y1, n) + shift * (y1 - y0)
    else:
        x, y = _domain(mech, plan, q_start, n)
    return _fill(mech, plan, theta, x, y, q_start)


def _fill(mech, plan: Plan, theta: float | None, x: np.ndarray, y: np.ndarray,
          q_start: np.ndarray) -> dict:  # fmt: skip
    data = mujoco.MjData(mech.model)
    n = len(x)
    Q = np.full((len(y), n, mech.model.nq), np.nan)
    x0 = plan.target(0.0)

    def target(i, j):
        return np.array([x[j], y[i]] + ([] if theta is None else [theta]))

    i0 = int(np.argmin(np.abs(y - x0[1])))
    j0 = int(np.argmin(np.abs(x - x0[0])))
    seed = q_start
    try:
        if theta is not None:  # from the start pose to the map's angle, by continuation
            for th in np.linspace(float(x0[2]), theta,
                                  max(2, int(abs(theta - x0[2]) / 0.05) + 1)):  # fmt: skip
                seed = solve_ik(mech, data, np.array([x0[0], x0[1], th]), seed)
        Q[i0, j0] = solve_ik(mech, data, target(i0, j0), seed)
    except KinematicsError:
        return {"x": x, "y": y, "Q": Q}
    seen = np.zeros((len(y), n), bool)
    seen[i0, j0] = True
    queue = deque([(i0, j0)])
    while queue:
        i, j = queue.popleft()
        for a, b in ((i + 1, j), (i - 1, j), (i, j + 1), (i, j - 1)):
            if not (0 <= a < len(y) and 0 <= b < n) or seen[a, b]:
                continue
            seen[a, b] = True
            q = _newton(mech, data, target(a, b), Q[i, j])
            if q is None or float(np.max(np.abs(q - Q[i, j]))) > JUMP:
                continue
            Q[a, b] = q
            queue.append((a, b))
    return {"x": x, "y": y, "Q": Q}


def _measures(mech, Q: np.ndarray) -> np.ndarray:
    data = mujoco.MjData(mech.model)
    n = Q.shape[0]
    Z = np.full((n, n), np.nan)
    for i in range(n):
        for j in range(n):
            if np.isfinite(Q[i, j, 0]):
                Z[i, j] = asc_measure(mech, data, Q[i, j])
    return Z


def _refine(mech, grid: dict, Z: np.ndarray, theta, pts: np.ndarray) -> np.ndarray:
    """Each marching-squares vertex moved onto the zero set by bisection (HALVINGS) along
    its grid edge, the chain solved from the edge's end; |measure| at the result (NaN: not
    refined; -1: a seam, the edge's ends solved on two branches, no zero between them)."""
    x, y, Q = grid["x"], grid["y"], grid["Q"]
    hx, hy = x[1] - x[0], y[1] - y[0]
    data = mujoco.MjData(mech.model)
    out = np.full(len(pts), np.nan)
    for k, p in enumerate(pts):
        fx, fy = (p[0] - x[0]) / hx, (p[1] - y[0]) / hy
        if abs(fx - round(fx)) < 1e-6:  # on a vertical edge x = x[j]
            j, i = int(round(fx)), int(math.floor(fy))
            ends = [(i, j), (i + 1, j)]
        else:
            i, j = int(round(fy)), int(math.floor(fx))
            ends = [(i, j), (i, j + 1)]
        (ia, ja), (ib, jb) = ends
        if not (0 <= ia < len(y) and 0 <= ib < len(y) and 0 <= ja < len(x) and 0 <= jb < len(x)):
            continue
        za, zb = Z[ia, ja], Z[ib, jb]
        if not (np.isfinite(za) and np.isfinite(zb)) or za * zb > 0:
            continue
        if float(np.max(np.abs(Q[ia, ja] - Q[ib, jb]))) > JUMP:
            out[k] = -1.0  # a seam: the two ends were reached on different branches
            continue
        a, b = np.array([x[ja], y[ia]]), np.array([x[jb], y[ib]])
        qa = Q[ia, ja]
        m_best = za
        for _ in range(HALVINGS):
            c = 0.5 * (a + b)
            qc = _newton(mech, data, np.r_[c, [] if theta is None else [theta]], qa)
            if qc is None:
                break
            zc = asc_measure(mech, data, qc)
            m_best = zc
            if np.sign(zc) == np.sign(za):
                a, qa = c, qc
            else:
                b = c
        else:
            pts[k] = 0.5 * (a + b)
            out[k] = abs(m_best)
    return out


def set_locus(mech, grid: dict, theta: float | None) -> dict:
    """One set's map on a solved grid: Z (its measure), the refined zero contour's polylines
    and the largest |measure| at their vertices."""
    import contourpy

    Z = _measures(mech, grid["Q"])
    lines = contourpy.contour_generator(grid["x"], grid["y"], np.ma.masked_invalid(Z),
                                        corner_mask=False).lines(0.0)  # fmt: skip
    worst, nv, seams, kept = 0.0, 0, 0, []
    for ln in lines:
        ln = np.asarray(ln, float).copy()
        err = _refine(mech, grid, Z, theta, ln)
        seam = err == -1.0
        seams += int(seam.sum())
        fin = np.isfinite(err) & ~seam
        if fin.any():
            worst = max(worst, float(err[fin].max()))
            nv += int(fin.sum())
        # the polyline split at its seam vertices (they are not on the locus)
        start = 0
        for k in [*np.flatnonzero(seam), len(ln)]:
            if k - start >= 2:
                kept.append(ln[start:k])
            start = k + 1
    return {"Z": Z, "lines": kept, "locus_max_abs_measure": worst, "locus_vertices": nv,
            "seam_vertices": seams, "never_regular": bool(np.nanmax(np.abs(Z), initial=0.0)
                                                          < 1e-9)}  # fmt: skip


def _dist(p: np.ndarray, lines: list[np.ndarray]) -> float:
    best = math.inf
    for ln in lines:
        if len(ln) == 1:
            best = min(best, float(np.linalg.norm(ln[0] - p)))
            continue
        a, d = ln[:-1], np.diff(ln, axis=0)
        L2 = np.maximum(np.einsum("ij,ij->i", d, d), 1e-300)
        u = np.clip(np.einsum("ij,ij->i", p - a, d) / L2, 0.0, 1.0)
        best = min(best, float(np.min(np.linalg.norm(a + u[:, None] * d - p, axis=1))))
    return best


def mechanism_maps(mech, plan: Plan, sets: list[tuple[str, ...]], n: int = 101,
                   thetas: list[float] | None = None, dt: float = 0.01) -> list[dict]:  # fmt: skip
    """Every set's map: loci at each θ (three motors: the plan's θ at each of the set's
    crossings, else at the start, or the given thetas; two motors: one), the path, the
    crossings with their distance to the locus, and the checks."""
    three = mech.n_task == 3
    grids: dict = {}
    ts = np.linspace(0.0, plan.duration, 201)
    path = np.array([plan.target(t)[:2] for t in ts])
    maps = []
    for S in sets:
        mS = with_set(mech, S)
        cross = crossings(mS, plan, dt=dt)
        if not three:
            ths: list = [None]
        elif thetas:
            ths = list(thetas)
        else:
            ths = []
            for tc in cross or [0.0]:
                th = float(plan.target(tc)[2])
                if all(abs(th - o) > 1e-3 for o in ths):
                    ths.append(th)
        loci = []
        for th in ths:
            key = None if th is None else round(th, 9)
            if key not in grids:
                grids[key] = task_grid(mech, plan, th, n)
            g = grids[key]
            loci.append({"theta": th, "x": g["x"], "y": g["y"],
                         "reached": np.isfinite(g["Q"][..., 0]), **set_locus(mS, g, th)})
        h = max(float(loci[0]["x"][1] - loci[0]["x"][0]), float(loci[0]["y"][1] - loci[0]["y"][0]))
        cr = []
        for tc in cross:
            P = plan.target(tc)
            th = float(P[2]) if three else None
            mine = [lc for lc in loci if th is None or lc["theta"] is not None
                    and abs(lc["theta"] - th) <= 1e-3]  # fmt: skip
            d = _dist(P[:2], mine[0]["lines"]) if mine else math.nan
            cr.append({"t_s": float(tc), "x": float(P[0]), "y": float(P[1]),
                       **({"theta": th} if three else {}), "distance_m": d})  # fmt: skip
        worst = max(lc["locus_max_abs_measure"] for lc in loci)
        passed = worst <= LOCUS_TOL and all(c["distance_m"] <= 2.0 * h for c in cr
                                            if not math.isnan(c["distance_m"]))  # fmt: skip
        checks = {"locus_max_abs_measure": worst, "tolerance": LOCUS_TOL,
                  "locus_vertices": sum(lc["locus_vertices"] for lc in loci),
                  "grid_spacing_m": h, "crossings": cr, "passed": bool(passed)}  # fmt: skip
        maps.append({"set": S, "name": "-".join(S), "loci": loci, "path": path,
                     "crossings": cr, "checks": checks})  # fmt: skip
    return maps
