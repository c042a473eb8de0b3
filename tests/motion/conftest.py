"""Fixtures of the motion tests: the real ICT rig and the real Live Link takes mapped onto it."""

from __future__ import annotations

import pytest

from augment.motion.network.model import MotionConfig


@pytest.fixture(scope="session")
def motion_rig(ict_dir):
    """The ICT Face Model Light (26,719 vertices, 100 identity modes, 53 expressions)."""
    from augment.rig.ict import ict_rig

    return ict_rig(ict_dir)


@pytest.fixture(scope="session")
def motion_takes(motion_rig, perf_dir):
    """Every shared take, resampled to 30 fps and mapped onto ICT, by take name."""
    from augment.perf.livelink import load_shared_takes

    return {p.source.split("/")[-1]: p for p in load_shared_takes(perf_dir, motion_rig, 30.0)}


@pytest.fixture()
def tiny_config() -> MotionConfig:
    """A small network (fast on CPU) with the paper's structure."""
    return MotionConfig(dim=32, n_heads=4, ffn_hidden=64, mlp_hidden=64, time_hidden=32)


@pytest.fixture(autouse=True, scope="session")
def _one_torch_thread():
    """One intra-op thread: the machine's cores are shared, and small ops run faster without threading."""
    import torch

    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)
