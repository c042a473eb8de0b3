"""Averaging fine-tuned checkpoints (``augment average``): exact weighted mean, refitted latents,
validation on the first checkpoint's own validation set, and refusals that write nothing."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from augment.errors import InputError
from augment.motion.training.average import average_checkpoints, average_states
from augment.motion.training.checkpoint import load_checkpoint, save_checkpoint
from augment.motion.network.model import MotionConfig
from augment.motion.network.simple import build_model
from augment.motion.training.train import TrainConfig, evaluate_mm, prepare_data
from augment.rig.resolve import resolve_rig
from augment.rig.torch_rig import RigLayer

TINY = MotionConfig(dim=32, n_heads=4, ffn_hidden=64, mlp_hidden=64, time_hidden=32)


@pytest.fixture(scope="module")
def rig():
    return resolve_rig("builtin")


def _train_config(perf_dir) -> dict:
    cfg = TrainConfig(rig="builtin", performances=[str(perf_dir)], max_frames=60, val_windows=2, val_identities=1,
                      val_frames=45, latent_windows=8, latent_identities=8, model=TINY)
    return cfg.model_dump(mode="json")


def _checkpoint(folder, rig, perf_dir, seed: int, model_config: MotionConfig = TINY):
    with torch.random.fork_rng():
        torch.manual_seed(seed)
        model = build_model(model_config, rig)
    save_checkpoint(folder, model, rig, 100 + seed, _train_config(perf_dir), None)
    return folder, model


def test_average_states_is_the_weighted_mean_and_keeps_equal_integer_buffers():
    a = {"w": torch.tensor([1.0, 2.0]), "n": torch.tensor([3])}
    b = {"w": torch.tensor([5.0, -2.0]), "n": torch.tensor([3])}
    mixed = average_states([a, b], [3.0, 1.0])  # normalised to 0.75 / 0.25
    torch.testing.assert_close(mixed["w"], torch.tensor([2.0, 1.0]), atol=1e-7, rtol=0)
    assert torch.equal(mixed["n"], a["n"])
    with pytest.raises(InputError, match="'n'"):
        average_states([a, {"w": b["w"], "n": torch.tensor([4])}], [1.0, 1.0])


def test_averaged_checkpoint_holds_the_weighted_mean_latents_and_its_validation(tmp_path, rig, perf_dir):
    (fa, ma), (fb, mb) = _checkpoint(tmp_path / "a", rig, perf_dir, 1), _checkpoint(tmp_path / "b", rig, perf_dir, 2)
    summary = average_checkpoints([fa, fb], [3.0, 1.0], rig, tmp_path / "avg")
    ck = load_checkpoint(tmp_path / "avg", rig)
    sa, sb = ma.state_dict(), mb.state_dict()
    for key, value in ck.model.state_dict().items():
        if value.is_floating_point():
            torch.testing.assert_close(value, 0.75 * sa[key] + 0.25 * sb[key], atol=1e-6, rtol=1e-6, msg=key)
    assert ck.step == 101 and ck.config == TINY
    assert ck.latents["z_perf"].mean.shape == (TINY.dim,) and ck.latents["z_id"].cov.shape == (TINY.dim, TINY.dim)
    record = json.loads((tmp_path / "avg" / "average.json").read_text())
    assert [s["weight"] for s in record["sources"]] == [0.75, 0.25] and record == {k: summary[k] for k in record}
    data = prepare_data(TrainConfig.model_validate(ck.train_config), rig)
    val = evaluate_mm(ck.model, RigLayer(rig), data.validation, rig.face_region(), torch.device("cpu"))
    assert np.isclose(val["face_mm"], record["validation"]["face_mm"], rtol=1e-5)
    curve = json.loads((tmp_path / "avg" / "val_curve.json").read_text())
    assert curve == [{"step": 101, **record["validation"]}]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a", "avg", "b"]  # no temporary folder left


def test_averaging_refuses_mismatched_networks_bad_weights_and_a_used_folder(tmp_path, rig, perf_dir):
    fa, _ = _checkpoint(tmp_path / "a", rig, perf_dir, 1)
    fb, _ = _checkpoint(tmp_path / "b", rig, perf_dir, 2, TINY.model_copy(update={"time_hidden": 16}))
    with pytest.raises(InputError, match=r"differs .* in model\.time_hidden"):
        average_checkpoints([fa, fb], [1.0, 1.0], rig, tmp_path / "avg")
    for weights, message in (([1.0], "2 checkpoints"), ([1.0, 0.0], "> 0"), ([1.0, float("nan")], "> 0")):
        with pytest.raises(InputError, match=message):
            average_checkpoints([fa, fa], weights, rig, tmp_path / "avg")
    with pytest.raises(InputError, match="at least 2"):
        average_checkpoints([fa], [1.0], rig, tmp_path / "avg")
    (tmp_path / "used").mkdir()
    (tmp_path / "used" / "keep.txt").write_text("x")
    with pytest.raises(InputError, match="not empty"):
        average_checkpoints([fa, fa], [1.0, 1.0], rig, tmp_path / "used")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a", "b", "used"]
    assert [p.name for p in (tmp_path / "used").iterdir()] == ["keep.txt"]


def test_average_command_writes_a_loadable_checkpoint_and_rejects_bad_weights(tmp_path, rig, perf_dir, capsys):
    from augment.cli import main

    fa, _ = _checkpoint(tmp_path / "a", rig, perf_dir, 1)
    fb, _ = _checkpoint(tmp_path / "b", rig, perf_dir, 2)
    assert main(["average", str(fa), str(fb), "--weights", "1,two", "--out", str(tmp_path / "bad")]) == 2
    assert "--weights '1,two'" in capsys.readouterr().err and not (tmp_path / "bad").exists()
    assert main(["average", str(fa), str(fb), "--weights", "1,1", "--out", str(tmp_path / "avg"), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert [s["weight"] for s in summary["sources"]] == [0.5, 0.5]
    assert load_checkpoint(tmp_path / "avg", rig).step == 101
