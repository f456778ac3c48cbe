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
