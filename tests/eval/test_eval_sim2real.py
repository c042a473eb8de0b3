"""`augment eval sim2real` end to end: a tiny network trained a few steps on a tiny rendered
dataset (and fine-tuned on real photographs), evaluated on 5 real photographs; resumption."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import torch
from safetensors.torch import load_file

from augment.cli import main
from augment.errors import InputError
from augment.eval import train as train_mod
from augment.eval.augmentations import AugmentConfig
from augment.eval.data import load_real, load_synthetic
from augment.eval.network import NetConfig

METRICS = ("nme_inter_ocular", "nme_inter_pupil", "nme_box_diagonal", "failure_rate_10", "auc_8", "auc_10")


def _args(dataset: Path, real: Path, out: Path, *extra: str) -> list[str]:
    return ["eval", "sim2real", "--dataset", str(dataset), "--real", str(real), "--real-train", str(real),
            "--out", str(out), "--steps", "4", "--finetune-steps", "2", "--size", "64", "--batch", "4",
            "--device", "cpu", "--no-progress", *extra]


def test_report_fields_and_plots(tiny_dataset, real5, tmp_path):
    out = tmp_path / "r"
    assert main(_args(tiny_dataset, real5, out)) == 0
    report = json.loads((out / "report.json").read_text())
    assert [t["stage"] for t in report["training"]] == ["synthetic", "finetune"]
    assert report["training"][0]["samples"] == 8 and report["training"][1]["samples"] == 5
    assert report["network"]["parameters"] > 1_000_000 and report["network"]["size"] == 64
    for stage in ("synthetic", "finetune"):
        m = report["results"][stage][real5.name]
        assert m["n_faces"] == 5 and len(m["per_face"]) == 5
        for k in METRICS:
            assert math.isfinite(m[k]) and m[k] >= 0, (stage, k)
        assert set(m["nme_regions"]) == {"jaw", "brows", "nose", "eyes", "mouth"}
        assert all(math.isfinite(v) for v in m["nme_regions"].values())
        assert 0 <= m["auc_8"] <= 1 and 0 <= m["failure_rate_10"] <= 1
        assert m["nme_inter_ocular"] == pytest.approx(np.mean(m["per_face"]), rel=1e-12)
    for png in ("ced.png", "contact_sheet.png"):
        assert (out / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    state = json.loads((out / "synthetic" / "checkpoint" / "state.json").read_text())
    assert state["step"] == 4
    # a finished run is not retrained: the same report again
    assert main(_args(tiny_dataset, real5, out)) == 0
    again = json.loads((out / "report.json").read_text())
    assert again["results"] == report["results"]


def test_missing_label_array(tiny_dataset, real5, tmp_path, capsys):
    assert main(_args(tiny_dataset, real5, tmp_path / "r", "--labels", "landmarks_2d_dense")) == 2
    err = capsys.readouterr().err  # names the missing array and those the dataset has (both 68-point sets)
    assert "cam0.landmarks_2d_dense" in err and "cam0.landmarks_2d_fixed" in err


def test_resume_equals_uninterrupted(tiny_dataset, tmp_path, monkeypatch):
    samples = load_synthetic(tiny_dataset, 64)
    cfg = train_mod.TrainConfig(steps=4, batch=2, checkpoint_every=2, seed=3)

    def run(out: Path) -> train_mod.Run:
        return train_mod.Run(samples, cfg, NetConfig(size=64), out, AugmentConfig(), progress=False)

    train_mod.train(run(tmp_path / "a"))
    save = train_mod.save_checkpoint

    def save_then_stop(folder, model, opt, state):
        save(folder, model, opt, state)
        raise KeyboardInterrupt

    monkeypatch.setattr(train_mod, "save_checkpoint", save_then_stop)
    with pytest.raises(KeyboardInterrupt):
        train_mod.train(run(tmp_path / "b"))
    assert json.loads((tmp_path / "b" / "checkpoint" / "state.json").read_text())["step"] == 2
    monkeypatch.setattr(train_mod, "save_checkpoint", save)
    train_mod.train(run(tmp_path / "b"))
    wa = load_file(str(tmp_path / "a" / "checkpoint" / "weights.safetensors"))
    wb = load_file(str(tmp_path / "b" / "checkpoint" / "weights.safetensors"))
    assert wa.keys() == wb.keys()
    for k in wa:
        assert torch.allclose(wa[k].float(), wb[k].float(), atol=1e-6), k


def test_resume_refuses_other_labels_of_the_same_size(tiny_dataset, tmp_path):
    cfg = train_mod.TrainConfig(steps=2, batch=2, checkpoint_every=2, seed=3)
    two_d, fixed = load_synthetic(tiny_dataset, 64), load_synthetic(tiny_dataset, 64, "landmarks_2d_fixed")
    assert len(two_d) == len(fixed) and not np.array_equal(two_d.points, fixed.points)
    train_mod.train(train_mod.Run(two_d, cfg, NetConfig(size=64), tmp_path, AugmentConfig(), progress=False))
    with pytest.raises(InputError, match="another configuration"):
        train_mod.train(train_mod.Run(fixed, cfg, NetConfig(size=64), tmp_path, AugmentConfig(), progress=False))


def test_training_lowers_the_loss(real5, tmp_path):
    samples = load_real(real5, 64)
    cfg = train_mod.TrainConfig(steps=30, batch=4, lr=3e-3, warmup=5, seed=0)
    net = train_mod.LandmarkNet(NetConfig(size=64))
    train_mod.init_weights(net, 0)
    x, y = train_mod.make_batch(samples, np.random.default_rng(0), AugmentConfig.none(), 64, 5)
    with torch.no_grad():
        before = float(train_mod.wing_loss(net.eval()(x), y, 5.0, 1.0))
    model = train_mod.train(train_mod.Run(samples, cfg, NetConfig(size=64), tmp_path,
                                          AugmentConfig.none(), progress=False))
    with torch.no_grad():
        after = float(train_mod.wing_loss(model(x), y, 5.0, 1.0))
    assert after < 0.7 * before


def test_prefetch_gives_the_same_weights(tiny_dataset, tmp_path, monkeypatch):
    samples = load_synthetic(tiny_dataset, 64)
    cfg = train_mod.TrainConfig(steps=5, batch=2, checkpoint_every=5, seed=4)

    def weights(prefetch: int, out: str) -> dict:
        run = train_mod.Run(samples, cfg, NetConfig(size=64), tmp_path / out, AugmentConfig(), progress=False,
                            prefetch=prefetch)
        return train_mod.train(run).state_dict()

    inline, ahead = weights(0, "inline"), weights(3, "ahead")
    for k in inline:
        assert torch.equal(inline[k], ahead[k]), k

    make = train_mod.make_batch

    def fail_at_step_3(samples, rng, *args):
        fail_at_step_3.calls += 1
        if fail_at_step_3.calls == 3:
            raise ValueError("bad sample")
        return make(samples, rng, *args)

    fail_at_step_3.calls = 0
    monkeypatch.setattr(train_mod, "make_batch", fail_at_step_3)
    with pytest.raises(ValueError, match="bad sample"):
        weights(2, "failing")
    assert not (tmp_path / "failing" / "checkpoint" / "state.json").exists()  # stopped before its first checkpoint
