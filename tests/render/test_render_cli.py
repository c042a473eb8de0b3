"""``augment render`` on the real ICT rig and a real Live Link take: files, labels, errors."""

from __future__ import annotations

import json

import numpy as np

from augment.cli import main
from augment.io.files import read_image


def test_render_command_writes_png_exr_seg_and_labels(tmp_path, ict_dir, perf_dir, monkeypatch, capsys):
    monkeypatch.setenv("AUGMENT_ICT_PATH", str(ict_dir))
    take = perf_dir / "livelinkface-alexdjulin" / "apfel.csv"
    out = tmp_path / "look"
    code = main(["render", "--rig", "ict", "--weights", str(take), "--scene", "studio", "--frames", "40:42",
                 "--out", str(out), "--size", "48", "--spp", "4", "--json"])
    assert code == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["frames"] == 2 and summary["cameras"] == ["cam0"]
    files = sorted(p.name for p in (out / "cam0").iterdir())
    assert files == ["00040.exr", "00040.json", "00040.png", "00040_seg.png",
                     "00041.exr", "00041.json", "00041.png", "00041_seg.png"]
    assert not list(out.rglob(".*tmp*"))  # atomic writes leave no temporaries
    png, _ = read_image(out / "cam0" / "00041.png")
    exr, names = read_image(out / "cam0" / "00041.exr")
    assert png.shape == (48, 48, 3) and png.dtype == np.uint8
    assert names[:5] == ("R", "G", "B", "A", "depth")
    depth = exr[..., names.index("depth")]
    seg, _ = read_image(out / "cam0" / "00041_seg.png")
    assert ((depth > 0) == (seg[..., 0] > 0)).all() and 0.3 < depth[depth > 0].min() < 0.6
    labels = json.loads((out / "cam0" / "00041.json").read_text())
    assert np.array(labels["landmarks_2d"]).shape == (68, 2) and np.array(labels["K"]).shape == (3, 3)
    assert sum(labels["landmarks_visible"]) > 40 and labels["frame"] == 41
    scene = json.loads((out / "scene.json").read_text())
    assert scene["scene"]["spp"] == 4 and scene["classes"]["4"] == "iris_pupil"


def test_render_command_rejects_bad_frames_and_writes_nothing(tmp_path, ict_dir, perf_dir, monkeypatch, capsys):
    monkeypatch.setenv("AUGMENT_ICT_PATH", str(ict_dir))
    take = perf_dir / "livelinkface-alexdjulin" / "apfel.csv"
    out = tmp_path / "bad"
    code = main(["render", "--rig", "ict", "--weights", str(take), "--frames", "5:999999", "--out", str(out)])
    assert code == 2
    assert "--frames '5:999999'" in capsys.readouterr().err
    assert not out.exists()
    code = main(["render", "--rig", "ict", "--weights", str(take), "--scene", "nope", "--out", str(out)])
    assert code == 2 and "scene template 'nope' not found" in capsys.readouterr().err
