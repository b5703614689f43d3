"""The one disk cache (controller/disk_cache.py): keyed by the inputs, the source of every file
of the controller package and the version; used by the optimal passages and the LQR.

References: the source digest is recomputed independently here (hashlib over a temp copy of
controller/); the passage that comes out of the cache is compared with the solve it stored;
the solver is replaced by a counter so that hit / miss is observed, not inferred."""

from __future__ import annotations

import hashlib
import shutil
from dataclasses import replace

import numpy as np
import pytest

from controller import disk_cache
from controller.methods import optimal
from controller.scenario import load_scenario


@pytest.fixture
def cache_dir(tmp_path, monkeypatch):
    d = tmp_path / "cache"
    monkeypatch.setenv("ASC_TESTBED_CACHE", str(d))
    return d


def _independent_digest(root) -> str:
    h = hashlib.sha256()
    for f in sorted((root / "controller").rglob("*.py")):
        h.update(f.relative_to(root).as_posix().encode() + b"\0" + f.read_bytes() + b"\0")
    return h.hexdigest()


def test_source_digest_covers_every_controller_file(tmp_path):
    root = tmp_path / "copy"
    shutil.copytree(disk_cache.PACKAGE_ROOT / "controller", root / "controller",
                    ignore=shutil.ignore_patterns("__pycache__"))  # fmt: skip
    d0 = disk_cache.source_digest(root)
    assert d0 == _independent_digest(root)
    assert d0 == disk_cache.source_digest(disk_cache.PACKAGE_ROOT)  # the copy is the package
    # an edit of files the passages depend on but optimal.py is not (a fresh copy each time:
    # the digest is memoised per root)
    for rel in ("reduced.py", "trajectory.py", "kinematics.py", "planner.py",
                "methods/lqr.py"):  # fmt: skip
        edited = tmp_path / f"edit-{rel.replace('/', '-')}"
        shutil.copytree(root, edited)
        f = edited / "controller" / rel
        f.write_bytes(f.read_bytes() + b"\n# edited\n")
        d1 = disk_cache.source_digest(edited)
        assert d1 == _independent_digest(edited)
        assert d1 != d0, rel


def test_key_depends_on_inputs_source_and_version(monkeypatch):
    inputs = {"a": [1.0, 2.0], "set": "L1-L2-R1"}
    k0 = disk_cache.key("optimal", inputs)
    assert k0 == disk_cache.key("optimal", dict(reversed(list(inputs.items()))))  # order-free
    assert k0 != disk_cache.key("lqr", inputs)
    assert k0 != disk_cache.key("optimal", {**inputs, "a": [1.0, 2.0 + 1e-12]})
    monkeypatch.setattr(disk_cache, "source_digest", lambda root=None: "0" * 64)
    assert disk_cache.key("optimal", inputs) != k0
    monkeypatch.undo()
    monkeypatch.setattr(disk_cache, "package_version", lambda: "99.0.0")
    assert disk_cache.key("optimal", inputs) != k0


def test_store_load_roundtrip_and_corrupt_entry_is_a_miss(cache_dir):
    arrays = {"x": np.arange(6.0).reshape(2, 3), "meta": '{"n": 1}'}
    p = disk_cache.store("k", {"i": 1}, arrays)
    assert p is not None and p.parent == cache_dir / "k"
    z = disk_cache.load("k", {"i": 1})
    np.testing.assert_array_equal(z["x"], arrays["x"])
    assert str(z["meta"]) == '{"n": 1}'
    assert disk_cache.load("k", {"i": 2}) is None
    p.write_bytes(b"not a zip")
    assert disk_cache.load("k", {"i": 1}) is None


@pytest.fixture
def counted_solve(monkeypatch):
    """solve_passage replaced by a counter returning a fixed, distinctive passage."""
    calls = []

    def fake(scenario, S, window, lim):
        calls.append(window)
        n = 4
        t = np.linspace(window[0], window[1], n + 1)
        return optimal.Passage(float(window[0]), float(window[1]), float(window[2]), t,
                               np.full((n + 1, 6), 0.25), np.full((n + 1, 3), -1.5),
                               np.full((n + 1, 3), 2.0), np.full((n, 3), 3.0), "Solve_Succeeded",
                               7, 1.25, 0.0, 1e-3, 3.0, 2e-3)  # fmt: skip

    monkeypatch.setattr(optimal, "solve_passage", fake)
    return calls


def _scenario():
    s = load_scenario(overrides=["control.method=optimal"])
    return replace(s, control=replace(s.control, actuated=("L1", "L2", "R1")))


def test_passages_hit_on_same_inputs_miss_on_edit_and_version(cache_dir, counted_solve,
                                                              monkeypatch):  # fmt: skip
    s = _scenario()
    first = optimal.passages(s)
    n = len(first)
    assert n >= 1 and len(counted_solve) == n  # solved
    assert len(list((cache_dir / "optimal").glob("*.npz"))) == n
    again = optimal.passages(s)
    assert len(counted_solve) == n  # the same inputs: every passage from the cache
    for a, b in zip(first, again, strict=True):
        np.testing.assert_array_equal(a.X, b.X)
        np.testing.assert_array_equal(a.Um, b.Um)
        assert (a.t0, a.status, a.iterations, a.objective) == (b.t0, b.status, b.iterations,
                                                               b.objective)  # fmt: skip
    # an edit of any controller file (the digest of a temp copy with reduced.py edited)
    root = cache_dir.parent / "edited"
    shutil.copytree(disk_cache.PACKAGE_ROOT / "controller", root / "controller",
                    ignore=shutil.ignore_patterns("__pycache__"))  # fmt: skip
    f = root / "controller" / "reduced.py"
    f.write_bytes(f.read_bytes() + b"\n# edited\n")
    edited = disk_cache.source_digest(root)
    real = disk_cache.source_digest
    monkeypatch.setattr(disk_cache, "source_digest", lambda root=None: edited)
    optimal.passages(s)
    assert len(counted_solve) == 2 * n  # missed: solved again
    monkeypatch.setattr(disk_cache, "source_digest", real)
    optimal.passages(s)
    assert len(counted_solve) == 2 * n  # back to the real source: hit
    monkeypatch.setattr(disk_cache, "package_version", lambda: "0.0.0-other")
    optimal.passages(s)
    assert len(counted_solve) == 3 * n  # another version: miss


def test_threads_that_miss_the_same_passage_at_once_solve_it_once(cache_dir, counted_solve,
                                                                   monkeypatch):  # fmt: skip
    """Two threads ask for the same passages on an empty cache while the (counted, slowed)
    solver runs: the second waits on the entry's lock and loads what the first stored."""
    import threading
    import time

    fake = optimal.solve_passage

    def slow(*args):
        time.sleep(0.3)  # s: long enough for the other thread to miss too
        return fake(*args)

    monkeypatch.setattr(optimal, "solve_passage", slow)
    s = _scenario()
    got = []
    threads = [threading.Thread(target=lambda: got.append(optimal.passages(s))) for _ in "ab"]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    n = len(got[0])
    assert n >= 1 and len(counted_solve) == n  # once, not twice (2n without the lock)
    for a, b in zip(*got, strict=True):
        np.testing.assert_array_equal(a.X, b.X)


def test_another_process_holding_the_entry_is_waited_for(cache_dir):
    """exclusive() across processes: a child takes the lock, says so, stores the entry after
    a second and releases; this process's exclusive() returns only after that, so the entry
    is there when it gets in (without the lock it would get in at once and find nothing)."""
    import subprocess
    import sys

    code = ("import sys, time, numpy as np\n"
            "from controller import disk_cache as d\n"
            "with d.exclusive('t', {'i': 7}):\n"
            "    print('held', flush=True)\n"
            "    time.sleep(1.0)\n"
            "    d.store('t', {'i': 7}, {'a': np.arange(4.0)})\n")  # fmt: skip
    child = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True,
                             cwd=disk_cache.PACKAGE_ROOT)  # fmt: skip
    try:
        assert child.stdout.readline().strip() == "held"
        assert disk_cache.load("t", {"i": 7}) is None  # not stored yet
        with disk_cache.exclusive("t", {"i": 7}):
            got = disk_cache.load("t", {"i": 7})
        assert got is not None
        np.testing.assert_array_equal(got["a"], np.arange(4.0))
    finally:
        assert child.wait(timeout=60) == 0


def test_exclusive_in_an_unwritable_folder_holds_nothing(tmp_path, monkeypatch):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    monkeypatch.setenv("ASC_TESTBED_CACHE", str(ro / "cache"))
    try:
        with disk_cache.exclusive("t", {"i": 1}):  # no error: computed without a lock
            pass
    finally:
        ro.chmod(0o700)


def test_lqr_gains_go_through_the_same_cache(cache_dir, monkeypatch):
    from controller.actuation import ActuationSet
    from controller.methods import lqr

    s = _scenario()
    inputs = lqr._cache_inputs(s, ActuationSet(("L1", "L2", "R1")))
    n = 5
    tau, K = np.linspace(-1, 1, 3 * n).reshape(n, 3), np.arange(n * 18.0).reshape(n, 3, 6)
    disk_cache.store("lqr", inputs, {"tau_ref": tau, "K": K})
    got = lqr._load(inputs, n)
    np.testing.assert_array_equal(got[0], tau)
    np.testing.assert_array_equal(got[1], K)
    assert lqr._load(inputs, n + 1) is None  # another grid's shape: a miss
    assert lqr._load({**inputs, "grid": inputs["grid"] * 2}, n) is None
    monkeypatch.setattr(disk_cache, "source_digest", lambda root=None: "f" * 64)
    assert lqr._load(inputs, n) is None  # an edited controller: a miss


def test_memo_computes_once_per_inputs_and_cache_folder_read_only(cache_dir, monkeypatch,
                                                                 tmp_path):  # fmt: skip
    calls = []

    def compute():
        calls.append(1)
        return {"a": np.arange(3.0)}, (np.ones(2), [np.zeros(1)])

    first = disk_cache.memo("t", {"i": 1}, compute)
    assert disk_cache.memo("t", {"i": 1}, compute) is first and calls == [1]
    disk_cache.memo("t", {"i": 2}, compute)
    assert calls == [1, 1]  # other inputs: computed
    for arr in (first[0]["a"], first[1][0], first[1][1][0]):
        assert not arr.flags.writeable
        with pytest.raises(ValueError):
            arr[0] = 1.0
    monkeypatch.setenv("ASC_TESTBED_CACHE", str(tmp_path / "other"))
    disk_cache.memo("t", {"i": 1}, compute)
    assert calls == [1, 1, 1]  # another cache folder: what compute loads may differ


def test_a_study_builds_the_optimal_and_lqr_tables_once_per_law():
    """Two laws of one scenario on different plants share the passages' tables (one
    reference_forces evaluation); the tables equal a fresh evaluation; another grid builds
    its own. (The session's cache: the default passage is solved by other tests too.)"""
    from controller.methods import lqr, make_law

    s = _scenario()
    a = make_law(s)
    b = make_law(replace(s, plant=replace(s.plant, m3=0.66)))
    assert a._tables and b._tables[0] is a._tables[0] and b.passages[0] is a.passages[0]
    for (_ts, f, mu), p in zip(a._tables, a.passages, strict=True):
        f2, s2 = optimal.reference_forces(s, a.S, p, np.linspace(p.t0, p.t1, a.GRID + 1))
        np.testing.assert_array_equal(f, f2)
        assert mu == optimal.MU_FRACTION * float(np.abs(s2).max())
    class Coarse(optimal.OptimalLaw):
        GRID = 500

    c = Coarse(s)  # another grid: its own tables (the same passage, from the disk)
    assert len(c._tables[0][0]) == 501 and c._tables[0] is not a._tables[0]
    np.testing.assert_array_equal(c.passages[0].X, a.passages[0].X)
    ls = load_scenario(overrides=["control.method=lqr", 'control.lqr_reference="consistent"',
                                  "trajectory.duration=1.0"])  # fmt: skip
    la, lb = lqr.LqrLaw(ls), lqr.LqrLaw(replace(ls, plant=replace(ls.plant, m1=0.55)))
    assert lb.K is la.K and lb.x_ref is la.x_ref and not la.K.flags.writeable
    q, dq, _ = la.plan.joints(la.t_grid)  # x* is the reference's own state
    np.testing.assert_array_equal(la.x_ref, np.concatenate([q[:, 3:6], dq[:, 3:6]], axis=1))
