"""Performance windows, splits, storage and the perf CLI, on the shared real takes."""

from __future__ import annotations

import json

import numpy as np
import pytest

from augment.cli import main
from augment.errors import InputError
from augment.commands.perf import blink_count
from augment.perf.livelink import import_take, read_live_link_csv
from augment.perf.performance import (load_performances, random_window, save_performances, split_at_gaps,
                                      split_by_take)


@pytest.fixture(scope="module")
def takes(live_link_csvs, ict_rig):
    return [import_take(p, ict_rig, fps=30.0) for p in live_link_csvs]


def test_split_by_take_never_by_frame(takes):
    train, val = split_by_take(takes, ["apfel", "livelinkface-jmtechart/MySlate_3_Jason_Millers_iPhone"])
    assert sorted(p.source.split("/")[1] for p in val) == ["MySlate_3_Jason_Millers_iPhone", "apfel"]
    assert len(train) == 5 and not {p.source for p in train} & {p.source for p in val}
    assert sum(p.n_frames for p in train + val) == sum(p.n_frames for p in takes)
    with pytest.raises(InputError, match="'apfle'"):
        split_by_take(takes, ["apfle"])


def test_random_window_lengths_and_determinism(takes):
    facial = next(p for p in takes if p.source.endswith("/facial"))
    lengths = []
    for seed in range(40):
        w = random_window(facial, np.random.default_rng(seed), 30, 90)
        assert 30 <= w.n_frames <= 90 and w.times[0] == 0.0
        start = int(round(facial.times[np.flatnonzero((facial.weights == w.weights[0]).all(1))[0]] * 30))
        np.testing.assert_array_equal(w.weights, facial.weights[start:start + w.n_frames])
        lengths.append(w.n_frames)
    assert min(lengths) < 45 and max(lengths) > 75  # the whole range is used
    a = random_window(facial, np.random.default_rng(3), 30, 90)
    b = random_window(facial, np.random.default_rng(3), 30, 90)
    np.testing.assert_array_equal(a.weights, b.weights)
    short = next(p for p in takes if p.source.endswith("iPhone"))  # 164 frames at 30 fps
    assert random_window(short, np.random.default_rng(0), 100, 1000).n_frames <= 164
    with pytest.raises(InputError, match="fewer than min_frames=200"):
        random_window(short, np.random.default_rng(0), 200, 300)


def test_window_and_select(takes):
    p = takes[0]
    w = p.window(100, 50)
    assert w.n_frames == 50 and w.times[0] == 0 and w.duration == pytest.approx(49 / 30)
    np.testing.assert_array_equal(w.eye_rotation, p.eye_rotation[100:150])
    s = p.select(["jawOpen", "eyeBlink_L"])
    np.testing.assert_array_equal(s.weights[:, 0], p.channel("jawOpen"))
    with pytest.raises(InputError, match="outside its"):
        p.window(p.n_frames - 10, 20)
    with pytest.raises(InputError, match="no channels"):
        p.select(["tongueOut"])


def test_split_at_gaps_cuts_lost_tracking(perf_dir):
    s88 = read_live_link_csv(perf_dir / "livelinkface-alexdjulin" / "S88-001.csv")
    pieces = split_at_gaps(s88, max_gap=0.25)
    assert len(pieces) == 4 and sum(p.n_frames for p in pieces) == s88.n_frames  # 3 no-face runs
    assert all(np.diff(p.times).max() <= 0.25 for p in pieces if p.n_frames > 1)


def test_save_load_exact(takes, tmp_path):
    path = save_performances(takes, tmp_path / "perfs.npz")
    back = load_performances(path)
    assert len(back) == len(takes)
    for a, b in zip(takes, back):
        for f in ("weights", "times", "head_rotation", "eye_rotation"):
            np.testing.assert_array_equal(getattr(a, f), getattr(b, f))
        for f in ("names", "fps", "source", "rig_fingerprint", "clamped", "dropped", "absent", "skipped_rows"):
            assert getattr(a, f) == getattr(b, f)
    assert [p.name for p in tmp_path.iterdir()] == ["perfs.npz"]  # nothing half-written left behind
    (tmp_path / "bad.npz").write_bytes(b"not a zip")
    with pytest.raises(InputError, match="bad.npz"):
        load_performances(tmp_path / "bad.npz")


def test_blink_count_on_real_take(takes):
    apfel = next(p for p in takes if p.source.endswith("/apfel"))
    blink = 0.5 * (apfel.channel("eyeBlink_L") + apfel.channel("eyeBlink_R"))
    n = blink_count(apfel)
    assert n == int(np.count_nonzero((blink[1:] >= 0.5) & (blink[:-1] < 0.5)))
    assert 5 <= n <= 60  # a minute of speech: people blink ~10-20 times a minute


def test_perf_cli_import_and_info(live_link_csvs, ict_dir, tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("AUGMENT_ICT_PATH", str(ict_dir))
    out = tmp_path / "takes.npz"
    csvs = [str(p) for p in live_link_csvs if p.stem in ("apfel", "facial")]
    assert main(["perf", "import", *csvs, "--rig", "ict", "--fps", "30", "--out", str(out)]) == 0
    capsys.readouterr()
    assert main(["perf", "info", str(out), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    apfel = info["takes"][0]
    assert apfel["source"] == "livelinkface-alexdjulin/apfel" and apfel["frames"] == 1927
    assert apfel["clamped"] == 52 and apfel["dropped_channels"] == ["TongueOut"]
    assert apfel["channels"]["jawOpen"]["max"] <= 1.0 and apfel["blinks"] >= 5
    assert main(["perf", "info", csvs[0]]) == 0
    assert "1891 frames" in capsys.readouterr().out
    assert main(["perf", "info", csvs[0], "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["takes"][0]["out_of_range"] == 52  # raw: not clamped yet
    assert main(["perf", "info", str(tmp_path / "missing.npz")]) == 2
