"""`augment run` through the shipped motion model: every performance source, codes in the output,
key-frame projection close to the take, and the same dataset twice."""

from __future__ import annotations

import numpy as np
import yaml

from augment.cli import main
from augment.dataset.layout import DatasetLayout
from augment.rig.builtin import builtin_rig

from test_run_pipeline import _same_sequence


def test_model_decoder_with_every_source(tmp_path, perf_dir):
    takes = [str(perf_dir / "livelinkface-alexdjulin" / n) for n in ("apfel.csv", "facial.csv")]
    recipe = {"name": "model", "seed": 4, "sequences": 4, "rig": "builtin",
              "performance": {"source": {"dist": "choice", "values": ["sample", "take", "interpolate", "keyframes"]},
                              "takes": takes, "keyframe_every": 5, "projection_steps": 40},
              "timing": {"duration_s": 0.8, "fps": 15}, "render": {"width": 48, "height": 48, "spp": 4, "denoise": False}}
    path = tmp_path / "r.yaml"
    path.write_text(yaml.safe_dump(recipe))
    for out in ("a", "b"):
        assert main(["run", str(path), "--out", str(tmp_path / out), "--no-progress"]) == 0
    layout = DatasetLayout(tmp_path / "a" / "model")
    rows = layout.read_manifest()
    sources = {r["performance"]["source"] for r in rows}
    assert {"keyframes", "interpolate"} <= sources, sources  # seed 4 draws these (and more)
    rig = builtin_rig()
    for row in rows:
        seq = layout.sequence_dir(row["id"])
        with np.load(seq / "geometry.npz") as g:
            assert g["z_id"].shape == (128,) and g["z_perf"].shape == (1, 128)  # 0.8 s: one segment
            assert g["segment_start_s"].tolist() == [0.0]
            assert g["vertices"].shape == (row["n_frames"], rig.n_vertices, 3)
            if row["performance"]["source"] == "keyframes":
                take = rig.evaluate(g["identity_weights"][None], g["weights"])
                err_mm = np.linalg.norm(g["vertices"] - take, axis=-1)[:, rig.face_region()].mean() * 1e3
                # The shipped model's own reconstruction floor is ~2 mm on held-out takes.
                assert err_mm < 3.0, err_mm
        _same_sequence(seq, tmp_path / "b" / "model" / seq.name)


def test_ict_recipe_uses_the_shipped_ict_model(tmp_path, ict_env):
    """rig: ict with the model decoder and no checkpoint: the ICT checkpoint shipped in the package."""
    recipe = {"name": "ictmodel", "seed": 1, "sequences": 1, "rig": "ict", "performance": {"source": "sample"},
              "timing": {"duration_s": 0.4, "fps": 10}, "render": {"width": 32, "height": 32, "spp": 1, "denoise": False}}
    path = tmp_path / "r.yaml"
    path.write_text(yaml.safe_dump(recipe))
    assert main(["run", str(path), "--out", str(tmp_path / "o"), "--no-progress"]) == 0
    with np.load(tmp_path / "o" / "ictmodel" / "seq_000000" / "geometry.npz") as g:
        v = g["vertices"]
        assert v.shape == (4, 26719, 3) and np.isfinite(v).all()
        assert g["z_perf"].shape[-1] == 128


def test_sequences_past_the_training_window_are_cross_faded_segments(tmp_path, perf_dir, capsys):
    """5 s sequences from a model trained on 4 s windows: two segments, each with its own code, and the
    stored codes remake the stored vertices; a cross-fade longer than a third of the window is refused."""
    from augment.motion.apps.chain import decode_segments
    from augment.motion.training.checkpoint import load_checkpoint, shipped_checkpoint

    takes = [str(perf_dir / "livelinkface-alexdjulin" / "apfel.csv")]
    recipe = {"name": "long", "seed": 5, "sequences": 3, "rig": "builtin",  # seed 5 draws each source once
              "performance": {"source": {"dist": "choice", "values": ["sample", "take", "keyframes"]}, "takes": takes,
                              "keyframe_every": 4, "projection_steps": 20, "bounded": False, "dynamics": False},
              "timing": {"duration_s": 5.0, "fps": 4}, "render": {"width": 32, "height": 32, "spp": 1, "denoise": False}}
    path = tmp_path / "r.yaml"
    path.write_text(yaml.safe_dump(recipe))
    assert main(["run", str(path), "--out", str(tmp_path / "o"), "--no-progress"]) == 0
    rig = builtin_rig()
    ckpt = load_checkpoint(shipped_checkpoint("builtin"), rig)
    lids = np.zeros(rig.n_vertices, bool)
    for name in ("eyeBlink_L", "eyeBlink_R"):
        lids |= np.abs(rig.expression_basis[rig.expression_names.index(name)]).max(-1) > 0
    layout = DatasetLayout(tmp_path / "o" / "long")
    rows = layout.read_manifest()
    assert sorted(r["performance"]["source"] for r in rows) == ["keyframes", "sample", "take"]
    for row in rows:
        assert row["performance"]["segment_starts_s"] == [0.0, 0.75]  # 20 frames: the last at 4.75 s
        with np.load(layout.sequence_dir(row["id"]) / "geometry.npz") as g:
            assert g["z_perf"].shape == (2, 128) and g["segment_start_s"].tolist() == [0.0, 0.75]
            again = decode_segments(ckpt.model, g["z_id"], g["z_perf"], g["times"], g["segment_start_s"],
                                    ckpt.window_s, 1.0)
            # the codes remake every vertex but the eyelids, which performance.blinks closes on its own
            np.testing.assert_allclose(g["vertices"][:, ~lids], again[:, ~lids], atol=1e-6)
            if row["performance"]["source"] != "sample":  # the take (seen at key-frames only for keyframes)
                take = rig.evaluate(g["identity_weights"][None], g["weights"])
                err_mm = np.linalg.norm(g["vertices"] - take, axis=-1)[:, rig.face_region()].mean() * 1e3
                assert err_mm < 3.0, (row["performance"]["source"], err_mm)
    recipe["performance"]["chain_overlap_s"] = 2.0
    path.write_text(yaml.safe_dump(recipe))
    capsys.readouterr()
    assert main(["run", str(path), "--out", str(tmp_path / "bad"), "--no-progress"]) == 2
    assert "performance.chain_overlap_s" in capsys.readouterr().err
    assert not (tmp_path / "bad").exists()
