"""Overfitting two real windows, a smoke-train through the real data with resume, the CLI and its config."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch
import yaml

from augment.cli import main
from augment.errors import InputError
from augment.commands.motion import build_config
from augment.motion.training.data import pad_windows, sample_batch, split_takes
from augment.motion.training.loop import train_run
from augment.motion.network.simple import build_model
from augment.motion.training.train import (TrainConfig, draw_batch, evaluate_mm, mean_errors_mm, prepare_data,
                                           reconstruction_loss, still_face)
from augment.rig.torch_rig import RigLayer

OVERFIT_FACE_MM = 0.15  # two 60-frame windows, 300 Adam steps with the learning rate decayed linearly to 0
# (as training decays it; at a constant rate a late loss spike can land on the last step, seen with one
# BLAS thread count and not the other): measured 0.070 / 0.074 mm face, 0.054 / 0.055 mm whole mesh with
# 1 / 2 BLAS threads


def test_tiny_model_overfits_two_real_windows(motion_rig, motion_takes, tiny_config):
    windows = [motion_takes["apfel"].window(300, 60), motion_takes["alex_rom_3"].window(900, 60)]
    batch = pad_windows(windows, np.random.default_rng(0).standard_normal((2, motion_rig.n_identity)))
    tensors = batch.to_torch("cpu")
    with torch.random.fork_rng():
        torch.manual_seed(0)
        model = build_model(tiny_config, motion_rig)
    rig_layer, face = RigLayer(motion_rig), motion_rig.face_region()
    before = evaluate_mm(model, rig_layer, [batch], face, torch.device("cpu"))
    opt = torch.optim.Adam(model.parameters(), lr=2e-3)
    decay = torch.optim.lr_scheduler.LambdaLR(opt, lambda step: 1 - step / 300)
    for _ in range(300):
        loss = reconstruction_loss(model, tensors)
        opt.zero_grad()
        loss.backward()
        opt.step()
        decay.step()
    after = evaluate_mm(model, rig_layer, [batch], face, torch.device("cpu"))
    motion = evaluate_mm(model, rig_layer, [batch], face, torch.device("cpu"), within_window=True)
    assert before["face_mm"] > 1.0  # the canonical face is far from these meshes
    assert after["face_mm"] < OVERFIT_FACE_MM, after
    assert after["all_mm"] < OVERFIT_FACE_MM, after
    assert motion["face_mm"] < OVERFIT_FACE_MM, motion  # the motion inside the windows, not just their mean


def test_within_window_error_scores_only_the_motion(motion_rig, motion_takes):
    batch = pad_windows([motion_takes["apfel"].window(300, 40)], np.zeros((1, motion_rig.n_identity)))
    rig_layer, face, cpu = RigLayer(motion_rig), motion_rig.face_region(), torch.device("cpu")
    moved = lambda ident, w, t: rig_layer(ident[:, None], w)[0] + 0.002  # noqa: E731  (truth + 2 mm in x, y, z)
    assert mean_errors_mm(rig_layer, [batch], face, cpu, moved)["face_mm"] == pytest.approx(2 * 3 ** 0.5, rel=1e-3)
    assert mean_errors_mm(rig_layer, [batch], face, cpu, moved, within_window=True)["face_mm"] < 1e-3
    w = torch.from_numpy(batch.weights[0])
    truth = rig_layer(torch.zeros(1, 1, motion_rig.n_identity), w[None])[0][:, face]
    motion_size = float((truth - truth.mean(0)).norm(dim=-1).mean()) * 1000
    assert mean_errors_mm(rig_layer, [batch], face, cpu, still_face(rig_layer), within_window=True)["face_mm"] == \
        pytest.approx(motion_size, rel=1e-4)


def test_batches_split_by_take_and_pad(motion_takes):
    train, val = split_takes(list(motion_takes.values()), ["facial", "MySlate_3_Jason_Millers_iPhone"], 30)
    assert {p.source.split("/")[-1] for p in val} == {"facial", "MySlate_3_Jason_Millers_iPhone"}
    assert not {p.source for p in train} & {p.source for p in val}
    batch = sample_batch(train, np.random.default_rng(1), 8, 30, 120, 100)
    lengths = batch.lengths
    assert lengths.min() >= 30 and lengths.max() <= 120 and batch.weights.shape[1] == lengths.max()
    assert (batch.weights[batch.padding] == 0).all()
    np.testing.assert_allclose(np.diff(batch.times, axis=1), 1 / 30, atol=1e-5)  # resampled to 30 fps
    again = sample_batch(train, np.random.default_rng(1), 8, 30, 120, 100)
    np.testing.assert_array_equal(batch.weights, again.weights)  # seeded
    assert batch.time_shift is None
    shifted = sample_batch(train, np.random.default_rng(1), 8, 30, 120, 100, time_shift_max_s=12.0)
    assert shifted.time_shift.shape == (8,) and 0 <= shifted.time_shift.min() and shifted.time_shift.max() <= 12.0
    assert shifted.time_shift.std() > 1.0


def _smoke_config(perf_dir, steps, kind="styled"):
    return TrainConfig(rig="ict", performances=[str(perf_dir)], steps=steps, batch_size=3, val_every=2,
                       min_frames=30, max_frames=45, val_windows=2, val_identities=1, val_frames=45,
                       latent_windows=6, latent_identities=6, threads=1, warmup_steps=2,
                       model={"kind": kind, "dim": 32, "ffn_hidden": 64, "mlp_hidden": 64, "time_hidden": 32})


def test_smoke_train_on_real_takes_resumes_exactly(tmp_path, perf_dir, motion_rig, motion_takes):
    cfg = _smoke_config(perf_dir, 4)
    data = prepare_data(cfg, rig=motion_rig, takes=list(motion_takes.values()))
    full = train_run(cfg, tmp_path / "full", progress=False, data=data)
    train_run(cfg.model_copy(update={"steps": 2}), tmp_path / "resumed", progress=False, data=data)
    resumed = train_run(cfg, tmp_path / "resumed", progress=False, data=data)
    assert full["step"] == 4 and resumed["step"] == 4 and resumed["steps_this_run"] == 2
    curve_full = json.loads((tmp_path / "full" / "val_curve.json").read_text())
    curve_res = json.loads((tmp_path / "resumed" / "val_curve.json").read_text())
    assert [c["step"] for c in curve_full] == [2, 4]
    for a, b in zip(curve_full, curve_res):  # resuming continues the very same run
        assert a["face_mm"] == pytest.approx(b["face_mm"], rel=1e-4)
        assert np.isfinite(a["face_mm"]) and 0 < a["face_mm"] < 50
    for name in ("weights.safetensors", "latents.safetensors", "config.json", "val_curve.png", "train_state.json"):
        assert (tmp_path / "full" / name).is_file()


def test_smoke_train_simple_baseline(tmp_path, perf_dir, motion_rig, motion_takes):
    cfg = _smoke_config(perf_dir, 2, kind="simple")
    data = prepare_data(cfg, rig=motion_rig, takes=list(motion_takes.values()))
    summary = train_run(cfg, tmp_path / "simple", progress=False, data=data)
    assert summary["step"] == 2 and 0 < summary["validation"]["face_mm"] < 50
    assert np.isfinite(summary["validation"]["loss"])


def test_smoke_train_with_pose_offsets(tmp_path, perf_dir, motion_rig, motion_takes):
    cfg = _smoke_config(perf_dir, 2).model_copy(update={"pose_offset_max": 0.5})
    data = prepare_data(cfg, rig=motion_rig, takes=list(motion_takes.values()))
    plain_cfg = cfg.model_copy(update={"pose_offset_max": 0.0})
    rng_a, rng_b = np.random.default_rng(3), np.random.default_rng(3)
    means = [(draw_batch(cfg, data, rng_a), draw_batch(plain_cfg, data, rng_b)) for _ in range(20)]
    offset_mean = np.mean([b.weights[~b.padding].mean() for b, _ in means])
    plain_mean = np.mean([p.weights[~p.padding].mean() for _, p in means])
    # a held pose adds weight to every frame: E[u] × mean weight = 0.25 × 0.11 before clipping (measured +0.019
    # over these 60 windows)
    assert 0.01 < offset_mean - plain_mean < 0.04
    assert all(0.0 <= b.weights.min() and b.weights.max() <= 1.0 for b, _ in means)
    summary = train_run(cfg, tmp_path / "offset", progress=False, data=data)
    assert summary["step"] == 2 and 0 < summary["validation"]["face_mm"] < 50
    assert json.loads((tmp_path / "offset" / "config.json").read_text())["train"]["pose_offset_max"] == 0.5


def test_resume_refuses_another_config(tmp_path, perf_dir, motion_rig, motion_takes):
    cfg = _smoke_config(perf_dir, 2)
    data = prepare_data(cfg, rig=motion_rig, takes=list(motion_takes.values()))
    train_run(cfg, tmp_path / "run", progress=False, data=data)
    other = cfg.model_copy(update={"lr": 1e-2})
    with pytest.raises(InputError, match="lr"):
        train_run(other, tmp_path / "run", progress=False, data=data)


def test_yaml_config_maps_onto_the_training_config(tmp_path):
    path = tmp_path / "train.yaml"
    path.write_text(yaml.safe_dump({"steps": 7, "model": {"kind": "simple", "dim": 64}}))
    cfg = build_config(str(path), {"lr": 1e-3, "seed": None}, ["model.n_heads=2"])
    assert (cfg.steps, cfg.lr, cfg.model.kind, cfg.model.dim, cfg.model.n_heads) == (7, 1e-3, "simple", 64, 2)
    path.write_text("steps: 7\nstpes: 8\n")
    with pytest.raises(InputError, match=r"(?s)train.yaml.*stpes"):
        build_config(str(path))
    path.write_text("model:\n  output: sideways\n")
    with pytest.raises(InputError, match="model.output"):
        build_config(str(path))


def test_cli_train_runs_and_reports_json(tmp_path, perf_dir, ict_dir, motion_rig, capsys, monkeypatch):
    monkeypatch.setenv("AUGMENT_ICT_PATH", str(ict_dir))  # never a download
    cfg = tmp_path / "c.yaml"
    cfg.write_text(yaml.safe_dump({"min_frames": 30, "max_frames": 40, "val_windows": 1, "val_identities": 1,
                                   "val_frames": 40, "latent_windows": 4, "latent_identities": 4,
                                   "model": {"dim": 32, "ffn_hidden": 64, "mlp_hidden": 64, "time_hidden": 32}}))
    rc = main(["train", "--out", str(tmp_path / "run"), "--config", str(cfg), "--rig", "ict", "--performances",
               str(perf_dir), "--steps", "2", "--batch-size", "2", "--val-every", "2", "--threads", "1", "--json"])
    assert rc == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["step"] == 2 and summary["validation"]["face_mm"] > 0
    assert main(["train", "--out", str(tmp_path / "bad"), "--set", "model.bogus=1", "--show-config"]) == 2
    assert main(["train", "--out", str(tmp_path / "tune"), "--init", str(tmp_path / "run"), "--show-config"]) == 0
    assert json.loads(capsys.readouterr().out)["init_from"] == str(tmp_path / "run")


def test_performance_files_are_training_data_and_foreign_rigs_are_refused(tmp_path, motion_rig, motion_takes):
    import dataclasses

    from augment.errors import RigMismatchError
    from augment.motion.training.data import load_takes
    from augment.perf.performance import save_performances

    take = motion_takes["apfel"].window(0, 90)
    save_performances([take], tmp_path / "fitted.npz")
    (loaded,) = load_takes([tmp_path / "fitted.npz"], motion_rig, 30.0)
    np.testing.assert_allclose(loaded.weights, take.weights, atol=1e-6)
    save_performances([dataclasses.replace(take, rig_fingerprint="0123456789abcdef")], tmp_path / "other.npz")
    with pytest.raises(RigMismatchError, match="other.npz"):
        load_takes([tmp_path / "other.npz"], motion_rig, 30.0)
    with pytest.raises(InputError, match="neither"):
        load_takes([tmp_path / "missing.csv"], motion_rig, 30.0)


def test_time_budget_bounds_the_run(tmp_path, perf_dir, motion_rig, motion_takes):
    cfg = _smoke_config(perf_dir, 50).model_copy(update={"time_budget_min": 1e-6})
    data = prepare_data(cfg, rig=motion_rig, takes=list(motion_takes.values()))
    summary = train_run(cfg, tmp_path / "bounded", progress=False, data=data)
    assert summary["step"] == 1  # the budget was spent after the first step, which still validated and saved
    assert json.loads((tmp_path / "bounded" / "val_curve.json").read_text())[-1]["step"] == 1
    longer = cfg.model_copy(update={"time_budget_min": 60.0, "steps": 3})  # extending a run is a resume
    extended = train_run(longer, tmp_path / "bounded", progress=False, data=data)
    assert extended["step"] == 3 and extended["steps_this_run"] == 2


def test_fine_tune_starts_from_a_checkpoints_weights(tmp_path, perf_dir, motion_rig, motion_takes):
    """``init_from``: the network and weights are the checkpoint's; fields set against it, or another
    rig's checkpoint, are refused by name; the fine-tune itself trains and resumes like any run."""
    from augment.errors import RigMismatchError
    from augment.motion.training.checkpoint import load_checkpoint
    from augment.motion.training.loop import initial_model

    base = _smoke_config(perf_dir, 2)
    data = prepare_data(base, rig=motion_rig, takes=list(motion_takes.values()))
    train_run(base, tmp_path / "base", progress=False, data=data)
    tune = TrainConfig.model_validate({**base.model_dump(exclude={"model"}), "init_from": str(tmp_path / "base"),
                                       "lr": 1e-4, "steps": 4})
    assert tune.model.dim != base.model.dim  # the network fields are left unset (defaults) ...
    resolved, model = initial_model(tune, data)
    assert resolved.model == base.model  # ... and taken from the checkpoint
    stored = load_checkpoint(tmp_path / "base", motion_rig).model.state_dict()
    for name, value in model.state_dict().items():
        torch.testing.assert_close(value, stored[name], rtol=0, atol=0)
    clash = TrainConfig.model_validate({**tune.model_dump(exclude={"model"}), "model": {"dim": 64}})
    with pytest.raises(InputError, match=r"model\.dim.*dim=32"):
        initial_model(clash, data)
    builtin = TrainConfig.model_validate({**tune.model_dump(exclude={"model"}), "init_from": "builtin"})
    with pytest.raises(RigMismatchError, match="builtin"):
        initial_model(builtin, data)
    train_run(tune.model_copy(update={"steps": 2}), tmp_path / "tuned", progress=False, data=data)
    summary = train_run(tune, tmp_path / "tuned", progress=False, data=data)  # resumes the fine-tune
    assert summary["step"] == 4 and summary["steps_this_run"] == 2
    assert json.loads((tmp_path / "tuned" / "config.json").read_text())["train"]["init_from"] == str(tmp_path / "base")


@pytest.mark.parametrize("kind", ["styled", "simple"])
def test_bf16_autocast_step_matches_float32(motion_rig, motion_takes, tiny_config, kind):
    """The CUDA training step runs under bf16 autocast (``loop.train_step``). No GPU here, so the same
    autocast runs on the CPU: every op of both models must accept bf16 (ALiBi bias, padding masks, the
    output basis), and the loss and its gradients must stay close to float32's."""
    windows = [motion_takes["apfel"].window(300, 60), motion_takes["alex_rom_3"].window(900, 45)]
    tensors = pad_windows(windows, np.random.default_rng(0).standard_normal((2, motion_rig.n_identity))).to_torch("cpu")
    with torch.random.fork_rng():
        torch.manual_seed(0)
        model = build_model(tiny_config.model_copy(update={"kind": kind}), motion_rig)

    def loss_and_grads(bf16: bool):
        model.zero_grad(set_to_none=True)
        with torch.autocast("cpu", dtype=torch.bfloat16, enabled=bf16):
            loss = reconstruction_loss(model, tensors, torch.Generator().manual_seed(1))
        loss.backward()
        grads = torch.cat([p.grad.reshape(-1) for p in model.parameters() if p.grad is not None])
        return float(loss.detach()), grads

    loss32, g32 = loss_and_grads(False)
    loss16, g16 = loss_and_grads(True)
    # measured: loss rel. difference 5e-4 (both kinds), gradient cosine 0.99986 / 0.99996 (styled / simple)
    assert loss16 != loss32  # bf16 really ran
    assert np.isfinite(loss16) and torch.isfinite(g16).all()
    assert loss16 == pytest.approx(loss32, rel=5e-3)
    assert float(torch.nn.functional.cosine_similarity(g16, g32, dim=0)) > 0.999
