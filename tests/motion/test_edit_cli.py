"""``augment animate``: every sub-command writes its sequences (NPZ, meshes, preview, plot) from real takes."""

from __future__ import annotations

import json

import numpy as np
import pytest

from augment.cli import main
from edit_support import HELD_OUT, tiny_checkpoint

OTHER = "livelinkface-jmtechart/MySlate_3_Jason_Millers_iPhone.csv"


@pytest.fixture(scope="module")
def ckpt(perf_dir):
    return tiny_checkpoint(perf_dir)


def _run(ckpt, out, *args: str) -> dict:
    folder, _ = ckpt
    code = main(["animate", *args, "--checkpoint", str(folder), "--out", str(out)])
    assert code == 0
    return json.loads((out / "animate.json").read_text())


def _npz(path):
    with np.load(path, allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


def test_sample_writes_meshes_preview_and_plot(ckpt, tmp_path):
    rig = ckpt[1]
    info = _run(ckpt, tmp_path, "sample", "--count", "2", "--seconds", "0.5", "--preview", "gif",
                "--plot-vertex", "lower_lip", "--seed", "3")
    assert [s["name"] for s in info["sequences"]] == ["sample_000", "sample_001"]
    seq = _npz(tmp_path / "sample_000" / "sequence.npz")
    assert seq["vertices"].shape == (16, rig.n_vertices, 3) and seq["times"].shape == (16,)
    assert seq["z_perf"].shape == seq["z_id"].shape
    assert len(list((tmp_path / "sample_000" / "meshes").glob("*.ply"))) == 16
    import imageio.v2 as imageio

    frames = imageio.mimread(tmp_path / "sample_000" / "preview.gif")
    assert len(frames) == 16 and frames[0].shape[:2] == (256, 256)
    assert frames[0].std() > 10  # a face, not a blank image
    lip = int(rig.landmarks[57])
    assert (tmp_path / "sample_001" / f"vertex_{lip}.png").stat().st_size > 10_000
    other = _npz(tmp_path / "sample_001" / "sequence.npz")
    assert np.abs(other["z_perf"] - seq["z_perf"]).max() > 1e-3  # two different draws


def test_sample_past_the_training_window_is_made_of_cross_faded_segments(ckpt, tmp_path):
    from augment.motion.apps.chain import decode_segments
    from augment.motion.training.checkpoint import load_checkpoint

    info = _run(ckpt, tmp_path, "sample", "--count", "1", "--seconds", "7", "--fps", "10", "--mesh-format", "none",
                "--overlap", "0.5", "--seed", "2")
    assert info["segments"] == 3  # 7 s from windows of the tiny model's 3 s
    seq = _npz(tmp_path / "sample_000" / "sequence.npz")
    assert seq["z_perf"].shape == (3, 32) and seq["segment_start_s"].tolist() == pytest.approx([0.0, 2.0, 4.0])
    loaded = load_checkpoint(ckpt[0], ckpt[1])
    again = decode_segments(loaded.model, seq["z_id"], seq["z_perf"], seq["times"], seq["segment_start_s"],
                            loaded.window_s, 0.5)
    np.testing.assert_allclose(seq["vertices"], again, atol=1e-6)  # the stored codes remake the sequence
    assert main(["animate", "sample", "--checkpoint", str(ckpt[0]), "--out", str(tmp_path / "bad"),
                 "--seconds", "7", "--overlap", "1.5"]) == 2
    assert not (tmp_path / "bad").exists()


def test_retarget_obj_and_weights(ckpt, tmp_path, perf_dir):
    rig = ckpt[1]
    info = _run(ckpt, tmp_path, "retarget", "--take", str(perf_dir / HELD_OUT), "--frames", "300:320",
                "--identities", "2", "--mesh-format", "obj")
    names = [s["name"] for s in info["sequences"]]
    assert names == ["source", "identity_000", "identity_001"]
    a, b = (_npz(tmp_path / n / "sequence.npz") for n in ("source", "identity_001"))
    np.testing.assert_array_equal(a["z_perf"], b["z_perf"])
    assert np.abs(a["z_id"] - b["z_id"]).max() > 1e-3
    assert a["weights"].shape == (20, rig.n_expressions)
    from augment.io.mesh import read_obj

    mesh = read_obj(tmp_path / "identity_000" / "meshes" / "frame_00005.obj")
    assert np.abs(mesh.vertices - _npz(tmp_path / "identity_000" / "sequence.npz")["vertices"][5]).max() < 1e-6


def test_interpolate_extrapolate_retime(ckpt, tmp_path, perf_dir):
    take = str(perf_dir / HELD_OUT)
    info = _run(ckpt, tmp_path / "i", "interpolate", "--take-a", take, "--take-b", str(perf_dir / OTHER),
                "--frames-a", "0:30", "--frames-b", "0:20", "--alphas", "0,0.5,1", "--mesh-format", "none")
    assert [s["frames"] for s in info["sequences"]] == [30, 30, 30]
    info = _run(ckpt, tmp_path / "e", "extrapolate", "--take", take, "--frames", "0:31", "--factor", "4",
                "--mesh-format", "none")
    assert info["sequences"][0]["frames"] == 121
    info = _run(ckpt, tmp_path / "r", "retime", "--take", take, "--frames", "0:31", "--speed", "0.5",
                "--mesh-format", "none", "--plot-vertex", "100")
    seq = _npz(tmp_path / "r" / "retimed" / "sequence.npz")
    assert len(seq["times"]) == 61 and seq["weights"].shape[0] == 61
    assert (tmp_path / "r" / "retimed" / "vertex_100.png").is_file()


def test_inpaint_and_denoise_report_errors(ckpt, tmp_path, perf_dir):
    take = str(perf_dir / HELD_OUT)
    info = _run(ckpt, tmp_path / "g", "inpaint", "--take", take, "--frames", "300:340", "--gap", "10:15",
                "--steps", "3", "--mesh-format", "none")
    seq = info["sequences"][0]
    assert seq["observed_frames"] == 25 and seq["error_mm"] > 0 and seq["linear_error_mm"] > 0
    assert [s["name"] for s in info["sequences"]] == ["inpainted", "linear"]
    info = _run(ckpt, tmp_path / "d", "denoise", "--take", take, "--frames", "300:330", "--noise-mm", "1",
                "--steps", "3", "--mesh-format", "none")
    before = info["sequences"][0]["error_before_mm"]
    assert 1.2 < before < 2.0  # 1 mm per axis → ~1.6 mm mean distance


def test_inpaint_from_npz_with_missing_values(ckpt, tmp_path, perf_dir):
    from augment.perf.livelink import import_take

    rig = ckpt[1]
    take = import_take(perf_dir / HELD_OUT, rig, 30.0).window(300, 30)
    verts = rig.evaluate(None, take.weights)
    verts[10:15] = np.nan  # a gap of frames
    verts[:, rig.part_vertices("lips")] = np.nan  # and a missing region
    np.savez(tmp_path / "obs.npz", vertices=verts, times=take.times)
    info = _run(ckpt, tmp_path / "o", "inpaint", "--input", str(tmp_path / "obs.npz"), "--steps", "2",
                "--mesh-format", "none")
    seq = info["sequences"][0]
    assert seq["observed_frames"] == 25 and seq["observed_vertices"] == rig.n_vertices - len(rig.part_vertices("lips"))
    out = _npz(tmp_path / "o" / "inpainted" / "sequence.npz")["vertices"]
    assert out.shape == verts.shape and np.isfinite(out).all()


def test_bad_input_exits_2_and_writes_nothing(ckpt, tmp_path, perf_dir, capsys):
    folder, _ = ckpt
    out = tmp_path / "bad"
    code = main(["animate", "retarget", "--take", str(perf_dir / HELD_OUT), "--frames", "0:999999",
                 "--checkpoint", str(folder), "--out", str(out)])
    assert code == 2 and "frames" in capsys.readouterr().err and not out.exists()
    code = main(["animate", "sample", "--plot-vertex", "nose_tip", "--checkpoint", str(folder), "--out", str(out)])
    assert code == 2 and "plot-vertex" in capsys.readouterr().err and not out.exists()
