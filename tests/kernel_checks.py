"""Comparisons shared by the kernel tests (tests/test_fast.py, tests/test_compiled_methods.py):
a compiled law's output against a reference output, 1e-9 relative to the reference's scale."""

from __future__ import annotations

import numpy as np

from controller.errors import TestbedError

RTOL = 1e-9
"""Relative to each output's scale. Was 1e-10; the worst case measured since is 1.06e-10 (λ of
method "optimal" on L1-R1-R2 at a perturbed state 2 ms from a crossing, where the 6x6
solve's conditioning amplifies round-off, with a freshly solved passage: the test's states
depend on the passage, so the margin moved when the disk cache's key changed). 1e-9 keeps a
10x margin and still fails a sign or a factor of (1 + 1e-9)."""


def close(a, b, scale=None) -> None:
    """|a - b| ≤ RTOL x scale (default: b's largest entry); non-finite b must match exactly
    (F0 of eq. 57 exactly at sin θ3R = 0 is ±inf)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    if not np.all(np.isfinite(b)):
        np.testing.assert_array_equal(a, b)
        return
    s = np.abs(b).max() if scale is None else scale
    assert np.abs(a - b).max() <= RTOL * max(s, 1e-300), (a, b)


def outcome(fn, *args):
    """(fn(*args), None), or (None, the TestbedError it raised)."""
    try:
        return fn(*args), None
    except TestbedError as exc:
        return None, exc


def outputs_close(got, ref) -> None:
    """Two LawOutputs: τ, λ, α, q, q̇, q̈ each to its own scale; α̂ to α's (it corrects α, eq. 56:
    E0 = a2 a3 F0 z - H0 cancels where F0 ≈ F0_raw); F0 and F0_raw to λ's (F0 is a component
    of λR); the neighbourhood flag exactly."""
    assert got.in_window == ref.in_window
    for field in ("tau", "lam", "alpha", "q", "dq", "ddq"):
        close(getattr(got, field), getattr(ref, field))
    close(got.alpha_hat, ref.alpha_hat,
          scale=max(np.abs(ref.alpha_hat).max(), np.abs(ref.alpha).max()))  # fmt: skip
    lam_scale = np.abs(ref.lam).max()
    close(got.F0, ref.F0, scale=max(abs(ref.F0), lam_scale))
    close(got.F0_raw, ref.F0_raw, scale=max(abs(ref.F0_raw), lam_scale))
