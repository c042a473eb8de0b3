"""Shared by the test_edit_* files: a small checkpoint trained briefly on the built-in head and the
real takes, cached on disk by rig fingerprint and a hash of the code that trains and saves it (so the
test files, and later sessions, train it once, and a change to that code retrains it)."""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import numpy as np

TEST_CACHE = Path(os.environ.get("AUGMENT_TEST_CACHE", Path.home() / ".cache" / "augment-tests"))
HELD_OUT = "livelinkface-alexdjulin/facial.csv"
MOTION = Path(__file__).resolve().parents[2] / "augment" / "motion"


def training_code_hash() -> str:
    """sha256 (12 hex digits) of the motion package's sources: what the cached checkpoint depends on."""
    h = hashlib.sha256()
    for path in sorted(MOTION.rglob("*.py")):
        h.update(str(path.relative_to(MOTION)).encode())
        h.update(path.name.encode() + path.read_bytes())
    return h.hexdigest()[:12]


def tiny_checkpoint(perf_dir: Path) -> tuple[Path, object]:
    """(checkpoint folder, rig): a 32-wide styled model trained 40 steps (~15 s), with latents."""
    import torch

    from augment.motion.training.loop import train_run
    from augment.motion.network.model import MotionConfig
    from augment.motion.training.train import TrainConfig
    from augment.rig.resolve import resolve_rig

    rig = resolve_rig("builtin")
    folder = TEST_CACHE / f"edit_tiny_{rig.fingerprint()}_{training_code_hash()}"
    if not (folder / "latents.safetensors").is_file():
        threads = torch.get_num_threads()
        cfg = TrainConfig(rig="builtin", performances=[str(perf_dir)], steps=40, batch_size=4, lr=2e-3, warmup_steps=5,
                          val_every=40, val_windows=2, val_identities=1, val_frames=60, latent_windows=64,
                          latent_identities=64, max_frames=90, threads=1, device="cpu",
                          model=MotionConfig(dim=32, n_heads=4, ffn_hidden=64, mlp_hidden=64, time_hidden=32))
        train_run(cfg, folder, progress=False)
        torch.set_num_threads(threads)
    return folder, rig


def held_out_window(perf_dir: Path, rig, start: int = 300, length: int = 61):
    """A window of the held-out take ``facial`` on ``rig`` at 30 fps."""
    from augment.perf.livelink import import_take

    return import_take(perf_dir / HELD_OUT, rig, 30.0).window(start, length)


def identity(rig, seed: int = 7) -> np.ndarray:
    return np.random.default_rng(seed).standard_normal(rig.n_identity).astype(np.float32)
