"""Shared test helpers. The real datasets live in ../shared/data (or $SLAMNAV_DATA);
tests that need one skip, with the reason, where it is absent."""

import os
from pathlib import Path

import pytest

DATA = Path(os.environ.get("SLAMNAV_DATA",
                           Path(__file__).resolve().parents[1].parent / "shared" / "data"))
"""The dataset folder."""


def need(sub):
    """``DATA / sub``, or skip the calling test when that folder is absent."""
    p = DATA / sub
    if not p.is_dir():
        pytest.skip(f"dataset folder {p} absent (set SLAMNAV_DATA to the data folder)")
    return p


def cholesky_indeterminate_at(monkeypatch, n_updates: int = 7):
    """Make iSAM2's update with Cholesky raise GTSAM's IndeterminateSystemException (as
    the Python wrapper words it, near ``x7``) at its ``n_updates``-th update; QR runs."""
    from slamnav.smoothing import backend as B
    orig = B.Isam2Smoother.update

    def flaky(self):
        if self.s.smoother.factorization == "cholesky" and self.n_updates == n_updates:
            raise RuntimeError("\nIndeterminate linear system detected while working near "
                               "variable\n8646911284551356400 (Symbol: x7).\n")
        return orig(self)

    monkeypatch.setattr(B.Isam2Smoother, "update", flaky)
