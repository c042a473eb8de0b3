"""The detector-box protocol of `augment eval sim2real`: the box map's fit, the boxes file's errors,
misses, and a tiny end-to-end run; the --max-frames subset."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from augment.cli import main
from augment.errors import InputError
from augment.eval.boxes import BoxMap, fit_box_map, read_boxes
from augment.eval.crops import BOX_SCALE
from augment.eval.data import subset
from augment.eval.realfaces import list_faces


def _points_in(lo: tuple[float, float], hi: tuple[float, float], seed: int) -> np.ndarray:
    """(68, 2) points whose bounding box is exactly [lo, hi]."""
    pts = np.random.default_rng(seed).uniform(lo, hi, (68, 2))
    pts[0], pts[1] = lo, hi
    return pts


def test_fit_box_map_hand_computed():
    det = np.array([[0, 0, 100, 100], [10, 10, 60, 50], [0, 0, 200, 100]], dtype=float)
    pts = np.stack([_points_in((10, 20), (90, 100), 0),     # w, h ratios .8, .8; centre offset (0, 10) / 100
                    _points_in((15, 14), (55, 50), 1),      # .8, .9; (0, 2) / (50, 40)
                    _points_in((20, 10), (200, 110), 2)])   # .9, 1.0; (10, 10) / (200, 100)
    m = fit_box_map(det, pts)  # medians: sx (.8 .8 .9), sy (.8 .9 1), ox (0 0 .05), oy (.1 .05 .1)
    assert (m.scale_x, m.scale_y, m.offset_x, m.offset_y) == pytest.approx((0.8, 0.9, 0.0, 0.1), abs=1e-12)
    box = m.crop_boxes(np.array([0, 0, 100, 100]))
    assert box == pytest.approx(np.array([[50.0, 60.0, BOX_SCALE * 90.0]]), abs=1e-9)
    wide = BoxMap(1.0, 0.5, 0.1, 0.0).crop_boxes(np.array([[0, 0, 40, 20]]))  # larger side: 40 x 1.0
    assert wide == pytest.approx(np.array([[24.0, 10.0, BOX_SCALE * 40.0]]), abs=1e-9)


def _write(path: Path, sets: dict, **top) -> Path:
    path.write_text(json.dumps({"format": "augment-face-boxes", "version": 1, "sets": sets, **top}))
    return path


@pytest.mark.parametrize("entry", [[1, 2, 3], [10, 0, 5, 20], [0, 0, 10, "x"], "0 0 10 10", [0, 0, 10, True]],
                         ids=["three", "x1<x0", "text", "string", "bool"])
def test_bad_entry_names_file_and_key(tmp_path: Path, entry):
    path = _write(tmp_path / "boxes.json", {"afw": {"good.jpg": [0, 0, 10, 10], "bad.jpg": entry}})
    with pytest.raises(InputError, match=r"boxes\.json: sets\.afw\.bad\.jpg: expected null or \[x0") as err:
        read_boxes(path)
    assert "good.jpg" not in str(err.value)


def test_bad_files(tmp_path: Path):
    (tmp_path / "a.json").write_text("{not json")
    with pytest.raises(InputError, match="a.json: cannot read as JSON"):
        read_boxes(tmp_path / "a.json")
    with pytest.raises(InputError, match="unknown key"):
        read_boxes(_write(tmp_path / "b.json", {}, extra=1))
    with pytest.raises(InputError, match="version 1"):
        read_boxes(_write(tmp_path / "c.json", {}, version=2))
    (tmp_path / "d.json").write_text(json.dumps({"afw": {}}))
    with pytest.raises(InputError, match="'sets'"):
        read_boxes(tmp_path / "d.json")
    assert read_boxes(_write(tmp_path / "e.json", {"afw": {"x.jpg": None}})) == {"afw": {"x.jpg": None}}


def _detector_boxes(real5: Path, path: Path, skip: str) -> Path:
    """Boxes 1.2 x the landmarks' box, 10 % of its height higher; ``skip`` has none (a miss)."""
    sets = {}
    for face in list_faces(real5):
        if face.image.name == skip:
            continue
        lo, hi = face.landmarks.min(axis=0), face.landmarks.max(axis=0)
        c, s = 0.5 * (lo + hi) - [0.0, 0.1 * (hi - lo)[1]], 1.2 * (hi - lo)
        sets[face.image.name] = [*(c - s / 2), *(c + s / 2)]
    return _write(path, {real5.name: sets}, detector="test: landmark box x 1.2, shifted up")


def _args(dataset: Path, real: Path, out: Path, *extra: str) -> list[str]:
    return ["eval", "sim2real", "--dataset", str(dataset), "--real", str(real), "--out", str(out), "--steps", "3",
            "--size", "64", "--batch", "4", "--device", "cpu", "--no-progress", *extra]


def test_detector_protocol_end_to_end(tiny_dataset, real5, tmp_path):
    out, names = tmp_path / "r", [f.image.name for f in list_faces(real5)]
    assert main(_args(tiny_dataset, real5, out, "--max-frames", "5")) == 0
    by_landmarks = json.loads((out / "report.json").read_text())
    assert by_landmarks["training"][0]["samples"] == 5 and by_landmarks["max_frames"] == 5
    assert by_landmarks["box_protocol"]["kind"] == "landmarks"
    boxes = _detector_boxes(real5, tmp_path / "boxes.json", skip=names[2])
    # the same checkpoint (a finished stage is not retrained), evaluated through the detector's boxes
    assert main(_args(tiny_dataset, real5, out, "--max-frames", "5", "--box", "detector", "--detector-boxes",
                      str(boxes), "--box-fit", str(real5))) == 0
    report = json.loads((out / "report.json").read_text())
    proto = report["box_protocol"]
    assert proto["kind"] == "detector" and proto["detector"].startswith("test:")
    want = {"scale_x": 1 / 1.2, "scale_y": 1 / 1.2, "offset_x": 0.0, "offset_y": 0.1 / 1.2}
    assert {k: proto["map"][k] for k in want} == pytest.approx(want, abs=1e-9)
    assert proto["map"]["faces"] == 4 and proto["map"]["missed"] == 1 and proto["map"]["fitted_on"] == str(real5)
    m, ref = report["results"]["synthetic"][real5.name], by_landmarks["results"]["synthetic"][real5.name]
    assert m["n_images"] == 5 and m["n_faces"] == 4 and m["missed"] == [Path(names[2]).stem]
    assert m["miss_rate"] == pytest.approx(0.2) and ref["miss_rate"] == 0.0
    assert m["failure_rate_10_with_misses"] == pytest.approx((4 * m["failure_rate_10"] + 1) / 5)
    # the map recovers the landmark box exactly, so the 4 detected faces get the landmark protocol's errors
    kept = [ref["per_face"][i] for i in (0, 1, 3, 4)]
    assert m["per_face"] == pytest.approx(kept, rel=1e-4)
    assert m["nme_inter_ocular"] == pytest.approx(np.mean(kept), rel=1e-4)


def test_detector_protocol_input_errors(tiny_dataset, real5, tmp_path, capsys):
    boxes = _write(tmp_path / "boxes.json", {real5.name: {"x.jpg": [0, 0, 1]}})
    assert main(_args(tiny_dataset, real5, tmp_path / "r", "--box", "detector", "--detector-boxes", str(boxes),
                      "--box-fit", str(real5))) == 2
    assert f"sets.{real5.name}.x.jpg" in capsys.readouterr().err
    other = _write(tmp_path / "other.json", {"helen_train": {}})
    assert main(_args(tiny_dataset, real5, tmp_path / "r", "--box", "detector", "--detector-boxes", str(other),
                      "--box-fit", str(real5))) == 2
    assert f"no set {real5.name!r}" in capsys.readouterr().err
    assert main(_args(tiny_dataset, real5, tmp_path / "r", "--box", "detector", "--detector-boxes", str(other))) == 2
    assert "--box-fit FOLDER or --real-train" in capsys.readouterr().err
    assert main(_args(tiny_dataset, real5, tmp_path / "r", "--detector-boxes", str(other))) == 2
    assert "only with --box detector" in capsys.readouterr().err


def test_subset_is_fixed_and_nested():
    frames = list(range(40))
    small, large = subset(frames, 10), subset(frames, 25)
    assert len(small) == 10 and len(large) == 25 and set(small) <= set(large)
    assert small == sorted(small) and small == subset(list(range(40)), 10)
    assert subset(frames, 40) == frames and subset(frames, 100) == frames and subset(frames, None) == frames
