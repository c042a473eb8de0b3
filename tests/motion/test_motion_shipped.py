"""The checkpoint shipped for the built-in head: loads on a fresh install, reconstructs held-out takes, samples."""

from __future__ import annotations

import numpy as np
import torch

from augment.motion.checkpoint import load_checkpoint, resolve_checkpoint
from augment.motion.data import pad_windows
from augment.motion.train import evaluate_mm
from augment.rig.io import resolve_rig
from augment.rig.torch_rig import RigLayer

# Measured on the whole held-out take "facial" (never trained on) with two prior identities;
# the bound leaves room for float differences between machines, not for a worse model.
SHIPPED_FACE_MM = 1.2  # measured 0.993 mm face, 0.773 mm whole mesh (8 windows x 2 identities)


def test_shipped_checkpoint_is_small_and_complete():
    folder = resolve_checkpoint("builtin")
    sizes = sum(p.stat().st_size for p in folder.iterdir())
    assert sizes < 25e6
    assert (folder / "latents.safetensors").is_file() and (folder / "val_curve.json").is_file()


def test_shipped_checkpoint_reconstructs_a_held_out_take(perf_dir):
    from augment.perf.livelink import import_take

    rig = resolve_rig("builtin")
    ckpt = load_checkpoint(resolve_checkpoint("builtin"), rig)
    facial = import_take(perf_dir / "livelinkface-alexdjulin" / "facial.csv", rig, 30.0)
    windows = [facial.window(s, 120) for s in range(0, facial.n_frames - 120, 240)]
    ident = np.random.default_rng(123).standard_normal((2, rig.n_identity))
    batches = [pad_windows(windows, np.repeat(ident[i:i + 1], len(windows), 0)) for i in range(2)]
    res = evaluate_mm(ckpt.model, RigLayer(rig), batches, rig.face_region(), torch.device("cpu"))
    assert res["face_mm"] < SHIPPED_FACE_MM, res


def test_shipped_latents_sample_plausible_motion():
    rig = resolve_rig("builtin")
    ckpt = load_checkpoint(resolve_checkpoint("builtin"), rig)
    rng = np.random.default_rng(0)
    z_perf = torch.from_numpy(ckpt.latents["z_perf"].sample(rng, 3, temperature=1.0))
    z_id = torch.from_numpy(ckpt.latents["z_id"].sample(rng, 3, temperature=1.0))
    times = torch.arange(90, dtype=torch.float32).expand(3, -1) / 30.0
    with torch.no_grad():
        verts = ckpt.model.decode(z_id, z_perf, times)
    offsets = verts - torch.from_numpy(rig.canonical)
    assert torch.isfinite(verts).all()
    assert float(offsets.norm(dim=-1).max()) < 0.05  # no blow-up: the rig's largest shape moves 3.4 cm
    speed = (verts[:, 1:] - verts[:, :-1]).norm(dim=-1).mean()
    assert 0 < float(speed) < 2e-3  # moving, and smoothly (< 2 mm per frame on average)
    assert float((verts[0] - verts[1]).norm(dim=-1).mean()) > 1e-4  # different samples differ
