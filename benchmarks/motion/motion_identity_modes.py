"""Which identity modes a motion checkpoint reproduces: the identity path, mode by mode.

    python benchmarks/motion/motion_identity_modes.py CHECKPOINT [CHECKPOINT ...] [--identities 1500] [--json OUT]

For prior identities (rig weights ~ N(0, I)), each decoded at zero expression weights (30 frames,
averaged), in network-independent millimetres (RMS over vertices of the whole mesh):
- ``decoded_rms_mm``: decoded neutral vs the true neutral;
- ``zero_identity_rms_mm``: the decode of the canonical identity (a constant the model adds);
- ``linear_from_z_id_rms_mm``: the best affine map from z_id to the identity's offsets, fitted on
  two thirds of the identities and scored on the rest: what the identity code still holds;
- ``mode_rel_error``: per identity mode, sorted by the mode's size, the RMS of the decoded neutral's
  error in that mode's weight (1.0 = the mode is not reproduced at all);
- ``error_share_by_rank``: share of the squared error in the 10 / 30 / 60 largest modes.
Writes JSON (default benchmarks/motion/motion_identity_modes.json).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
import torch

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))

from augment.motion.training.checkpoint import load_checkpoint, read_config  # noqa: E402
from augment.motion.training.train import TrainConfig, resolve_training_rig  # noqa: E402
from augment.io.paths import atomic_path  # noqa: E402

FRAMES = 30


@torch.no_grad()
def decoded_identities(model, weights: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(true coefficients (N, C), decoded mean coefficients at zero expression (N, C), z_id (N, D))."""
    a = model.space.identity_coeffs.double().numpy()
    true = weights @ a
    times = torch.arange(FRAMES, dtype=torch.float32)[None] / 30.0
    z_perf = model.encode_performance(torch.zeros(1, FRAMES, model.space.expression_coeffs.shape[0]), times)
    decoded, codes = [], []
    for s in range(0, len(weights), 100):
        z_id = model.encode_identity(torch.from_numpy(true[s:s + 100].astype(np.float32)))
        b = z_id.shape[0]
        decoded.append(model.decode_coeffs(z_id, z_perf.expand(b, -1), times.expand(b, -1)).mean(1).double().numpy())
        codes.append(z_id.double().numpy())
    return true, np.concatenate(decoded), np.concatenate(codes)


def identity_modes(folder: Path, n: int, seed: int) -> dict:
    train = TrainConfig.model_validate(read_config(folder)["train"])
    rig = resolve_training_rig(train.rig)
    ckpt = load_checkpoint(folder, rig)
    model = ckpt.model
    # network units → mm RMS over vertices: sum(Δc²) = offset_scale² · mean_v |Δx_v|² (space.OutputSpace)
    rms_mm = lambda dc: float(1000 * np.sqrt((dc ** 2).sum(-1)).mean() / model.space.offset_scale)  # noqa: E731
    weights = np.random.default_rng(seed).standard_normal((n, rig.n_identity))
    true, decoded, z_id = decoded_identities(model, weights)
    zero = decoded_identities(model, np.zeros((1, rig.n_identity)))[1]
    fit = 2 * n // 3
    x = np.c_[z_id, np.ones(n)]
    beta, *_ = np.linalg.lstsq(x[:fit], true[:fit], rcond=None)
    a = model.space.identity_coeffs.double().numpy()
    weight_err = (decoded - true) @ np.linalg.pinv(a)  # (N, K) error in each mode's weight
    size = np.linalg.norm(a, axis=1)
    order = np.argsort(-size)
    share = (weight_err ** 2).mean(0) * size ** 2
    cum = np.cumsum(share[order]) / share.sum()
    return {"checkpoint": str(folder), "rig": rig.name, "step": ckpt.step, "identities": n,
            "identity_size_rms_mm": rms_mm(true), "decoded_rms_mm": rms_mm(decoded - true),
            "zero_identity_rms_mm": rms_mm(zero), "linear_from_z_id_rms_mm": rms_mm(x[fit:] @ beta - true[fit:]),
            "mode_size_sorted": size[order].tolist(),
            "mode_rel_error": np.sqrt((weight_err ** 2).mean(0))[order].tolist(),
            "error_share_by_rank": {str(k): float(cum[min(k, len(cum)) - 1]) for k in (10, 30, 60)}}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("checkpoints", nargs="+")
    p.add_argument("--identities", type=int, default=1500)
    p.add_argument("--seed", type=int, default=5)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--json", default=str(REPO / "benchmarks" / "motion" / "motion_identity_modes.json"))
    args = p.parse_args()
    torch.set_num_threads(args.threads)
    rows = [identity_modes(Path(c), args.identities, args.seed) for c in args.checkpoints]
    for r in rows:
        rel = r["mode_rel_error"]
        ranks = [i for i in (0, 9, 19, 39, 59, 99) if i < len(rel)]
        print(f"{r['checkpoint']} ({r['rig']}, step {r['step']}): identity {r['identity_size_rms_mm']:.2f} mm RMS; "
              f"decoded error {r['decoded_rms_mm']:.3f}, zero identity {r['zero_identity_rms_mm']:.3f}, "
              f"linear from z_id {r['linear_from_z_id_rms_mm']:.3f} mm")
        print("  relative weight error by mode rank " + ", ".join(f"#{i + 1} {rel[i]:.3f}" for i in ranks)
              + "; error share in the largest 10/30/60 modes "
              + "/".join(f"{v:.2f}" for v in r["error_share_by_rank"].values()))
    with atomic_path(Path(args.json)) as tmp:
        tmp.write_text(json.dumps(rows, indent=2) + "\n")
    print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
