"""Live Link Face CSV reader and import onto rigs, on the shared real takes."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from augment.errors import InputError
from augment.perf.livelink import (LIVE_LINK_SHAPES, import_take, load_shared_takes, map_to_rig, parse_timecode,
                                   read_live_link_csv)

# Rows of the shared takes with face data (BlendShapeCount 61); the README's 15,333 + 328.
FACE_ROWS = {"S07-001": 2028, "S88-001": 1662, "alex_rom_3": 4030, "alex_rom_4": 3809, "apfel": 1891,
             "facial": 1913, "MySlate_3_Jason_Millers_iPhone": 328}
NO_FACE_ROWS = {"S88-001": 277, "apfel": 35}  # rows of just a time code and BlendShapeCount 0
ABOVE_ONE = {"alex_rom_3": 1, "alex_rom_4": 91, "apfel": 52, "facial": 9}


def _csv_rows(path: Path) -> list[list[str]]:
    with open(path, newline="") as fh:
        return list(csv.reader(fh))[1:]


@pytest.fixture(scope="module")
def raw_takes(live_link_csvs):
    return {p.stem: read_live_link_csv(p) for p in live_link_csvs}


def test_all_takes_read_with_face_row_counts(raw_takes, live_link_csvs):
    assert len(live_link_csvs) == 7
    assert {k: p.n_frames for k, p in raw_takes.items()} == FACE_ROWS
    alex = sum(p.n_frames for p in raw_takes.values() if p.source.startswith("livelinkface-alexdjulin/"))
    assert alex == 15_333 and raw_takes["MySlate_3_Jason_Millers_iPhone"].n_frames == 328
    for path in live_link_csvs:  # every CSV row is either a frame or a counted skipped row
        p = raw_takes[path.stem]
        assert p.n_frames + p.skipped_rows == len(_csv_rows(path))
        assert p.skipped_rows == NO_FACE_ROWS.get(path.stem, 0)
        assert p.names == LIVE_LINK_SHAPES and p.weights.shape == (p.n_frames, 52)
        assert p.eye_rotation.shape == (p.n_frames, 2, 3) and p.head_rotation.shape == (p.n_frames, 3)
        assert np.all(np.diff(p.times) > 0) and p.times[0] == 0.0


def test_time_stamps_from_known_lines(raw_takes, perf_dir):
    apfel = raw_takes["apfel"]
    # apfel.csv line 2: 12:21:59:06.595, line 3: 12:21:59:08.595 (60 fps units: 2 units = 1/30 s)
    assert apfel.times[1] == pytest.approx(2.0 / 60.0, abs=1e-9)
    first, last = parse_timecode("12:21:59:06.595", "t"), parse_timecode("12:23:03:20.065", "t")
    assert apfel.duration == pytest.approx(last - first, abs=1e-9)
    assert last - first == pytest.approx(64 + (20.065 - 6.595) / 60, abs=1e-9)
    # line 3 of the raw file carries its weights unchanged
    row = _csv_rows(perf_dir / "livelinkface-alexdjulin" / "apfel.csv")[1]
    assert apfel.channel("EyeLookOutLeft")[1] == pytest.approx(float(row[5]), abs=1e-7)
    assert apfel.eye_rotation[1, 1, 0] == pytest.approx(float(row[-3]), abs=1e-7)  # RightEyeYaw


def test_dropped_frames_give_the_measured_rate(raw_takes):
    s88 = raw_takes["S88-001"]
    assert s88.fps == pytest.approx(25.68, abs=0.01)  # time stamps, not rows, give timing
    assert np.diff(s88.times).max() == pytest.approx(4.366, abs=1e-3)  # lost tracking
    assert raw_takes["MySlate_3_Jason_Millers_iPhone"].fps == pytest.approx(59.96, abs=0.01)
    assert raw_takes["facial"].fps == pytest.approx(29.99, abs=0.01)


def test_head_rotation_zero_eye_rotation_in_radians(raw_takes):
    rom = raw_takes["alex_rom_3"]
    assert np.abs(rom.head_rotation).max() == 0.0
    look = rom.channel("EyeLookOutLeft") - rom.channel("EyeLookInLeft")
    slope = np.polyfit(look, rom.eye_rotation[:, 0, 0], 1)[0]
    assert -0.65 < slope < -0.55  # ~0.6 rad (35 deg) for a full look-out: radians, not degrees


def test_import_clamps_counts_and_resamples(live_link_csvs, ict_rig):
    for path in live_link_csvs:
        raw = read_live_link_csv(path)
        perf = import_take(path, ict_rig, fps=30.0)
        assert perf.clamped == ABOVE_ONE.get(path.stem, 0)
        assert perf.n_frames == int(np.floor(raw.duration * 30.0)) + 1
        assert perf.fps == 30.0 and np.allclose(np.diff(perf.times), 1 / 30.0)
        assert perf.weights.min() >= 0.0 and perf.weights.max() <= 1.0
        assert perf.names == ict_rig.expression_names and perf.rig_fingerprint == ict_rig.fingerprint()
        assert perf.dropped == ("TongueOut",) and perf.absent == ()


def test_mapping_splits_sides_and_reorders(raw_takes, ict_rig):
    raw = raw_takes["facial"]
    mapped = map_to_rig(raw, ict_rig)
    assert mapped.weights.shape == (raw.n_frames, 53)
    np.testing.assert_array_equal(mapped.channel("browInnerUp_L"), raw.channel("BrowInnerUp"))
    np.testing.assert_array_equal(mapped.channel("browInnerUp_R"), raw.channel("BrowInnerUp"))
    np.testing.assert_array_equal(mapped.channel("cheekPuff_R"), raw.channel("CheekPuff"))
    np.testing.assert_array_equal(mapped.channel("jawLeft"), raw.channel("JawLeft"))
    np.testing.assert_array_equal(mapped.channel("eyeBlink_R"), raw.channel("EyeBlinkRight"))
    partial = map_to_rig(raw.select(["JawOpen", "TongueOut"]), ict_rig)
    assert partial.dropped == ("TongueOut",) and len(partial.absent) == 52
    assert np.count_nonzero(partial.weights[:, [i for i, n in enumerate(ict_rig.expression_names) if n != "jawOpen"]]) == 0


def test_resample_interpolates_linearly_by_time(raw_takes):
    s88 = raw_takes["S88-001"]
    up = s88.resample(30.0)
    k = int(np.searchsorted(s88.times, 10.0))  # the frame straddling t = 10 s
    t0, t1 = s88.times[k - 1], s88.times[k]
    frac = (10.0 - t0) / (t1 - t0)
    expected = s88.weights[k - 1] * (1 - frac) + s88.weights[k] * frac
    np.testing.assert_allclose(up.weights[300], expected, atol=1e-6)
    np.testing.assert_allclose(up.eye_rotation[300], s88.eye_rotation[k - 1] * (1 - frac) + s88.eye_rotation[k] * frac,
                               atol=1e-6)


def test_load_shared_takes(perf_dir, ict_rig):
    takes = load_shared_takes(perf_dir, ict_rig, fps=30.0)
    assert len(takes) == 7 and len({t.source for t in takes}) == 7
    assert sum(t.clamped for t in takes) == sum(ABOVE_ONE.values())


# ---- bad input --------------------------------------------------------------------------------
def _write_take(tmp_path: Path, rows: list[list[str]], header: list[str] | None = None) -> Path:
    # the header is the real format's; the rows are made up to break one rule each
    header = header or ["Timecode", "BlendShapeCount", *LIVE_LINK_SHAPES, "HeadYaw", "HeadPitch", "HeadRoll",
                        "LeftEyeYaw", "LeftEyePitch", "LeftEyeRoll", "RightEyeYaw", "RightEyePitch", "RightEyeRoll"]
    path = tmp_path / "take.csv"
    with open(path, "w", newline="") as fh:
        csv.writer(fh).writerows([header, *rows])
    return path


def _row(tc: str, value: str = "0.5") -> list[str]:
    return [tc, "61", *([value] * 52), *(["0.0"] * 9)]


def test_bad_cells_name_file_row_and_column(tmp_path):
    rows = [_row("10:00:00:00.000"), _row("10:00:00:02.000")]
    rows[1][5] = "abc"
    with pytest.raises(InputError, match=r"take.csv: row 3, column 'EyeLookOutLeft'.*not a number"):
        read_live_link_csv(_write_take(tmp_path, rows))
    rows[1][5] = "nan"
    with pytest.raises(InputError, match=r"row 3, column 'EyeLookOutLeft'.*not finite"):
        read_live_link_csv(_write_take(tmp_path, rows))
    rows[1][5], rows[1][0] = "0.1", "10:00:00:61.000"
    with pytest.raises(InputError, match=r"row 3.*Timecode '10:00:00:61.000' out of range"):
        read_live_link_csv(_write_take(tmp_path, rows))


def test_missing_columns_and_short_rows(tmp_path):
    header = ["Timecode", "BlendShapeCount", *LIVE_LINK_SHAPES[:-1]]
    with pytest.raises(InputError, match=r"missing columns \['TongueOut'\]"):
        read_live_link_csv(_write_take(tmp_path, [["10:00:00:00.000", "61", *["0"] * 51]], header))
    with pytest.raises(InputError, match="row 3 has 5 cells"):
        read_live_link_csv(_write_take(tmp_path, [_row("10:00:00:00.000"), ["10:00:00:02.000", "61", "1", "2", "3"]]))


def test_duplicates_dropped_and_midnight_unwrapped(tmp_path):
    rows = [_row("23:59:59:56.000", "0.1"), _row("23:59:59:58.000", "0.2"), _row("23:59:59:58.000", "0.9"),
            _row("00:00:00:00.000", "0.3"), _row("23:59:59:57.000", "0.9"), _row("00:00:00:02.000", "1.02")]
    perf = read_live_link_csv(_write_take(tmp_path, rows))
    np.testing.assert_allclose(perf.times, [0, 2 / 60, 4 / 60, 6 / 60], atol=1e-9)
    np.testing.assert_allclose(perf.channel("JawOpen"), [0.1, 0.2, 0.3, 1.02], atol=1e-6)
    assert perf.skipped_rows == 2
    from augment.perf.performance import clamp_weights

    assert clamp_weights(perf).clamped == 52  # the last frame's 52 values of 1.02


def test_too_few_frames(tmp_path):
    with pytest.raises(InputError, match="1 frames with face data"):
        read_live_link_csv(_write_take(tmp_path, [_row("10:00:00:00.000"), ["10:00:00:02.000", "0"]]))
    with pytest.raises(InputError, match="time stamps are equal"):
        read_live_link_csv(_write_take(tmp_path, [_row("10:00:00:00.000"), _row("10:00:00:00.000")]))
