"""Fixtures for the performance tests: the real ICT rig (imported once, then cached natively)."""

from __future__ import annotations

from pathlib import Path

import pytest


@pytest.fixture(scope="session")
def ict_rig(ict_dir: Path):
    from augment.rig.ict import ict_rig as load_ict

    return load_ict(ict_dir)
