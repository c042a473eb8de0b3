"""Recipe fuzzing: random mutations of a valid recipe are either valid or rejected with exit code 2,
a message naming the field, and nothing written — never a traceback. Then hostile YAML: alias
bombs, duplicate keys, huge values, absurd counts and ranges."""

from __future__ import annotations

import copy
import csv
import tracemalloc
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from augment.cli import main
from augment.errors import InputError
from augment.io import strict_yaml
from augment.perf.livelink import LIVE_LINK_SHAPES

VALID = {
    "name": "fuzz", "seed": 3, "sequences": 2, "rig": "builtin", "decoder": "rig",
    "identity": {"source": "prior", "temperature": 1.0},
    "performance": {"source": "take", "takes": ["takes/*.csv"]},
    "timing": {"duration_s": {"dist": "uniform", "low": 0.5, "high": 1.0}, "fps": 30},
    "head_pose": {"rotation_std_deg": [10, 5, 2], "translation_std_m": [0.01, 0.01, 0.01], "timescale_s": 0.8},
    "scene": {"template": {"dist": "choice", "values": ["studio", "office"]}, "ranges": {"yaw_deg": [-20, 20]}},
    "render": {"width": 64, "height": 64, "spp": 4},
    "output": {"images": ["png"], "geometry": ["npz"]},
}

BAD_VALUES = st.sampled_from([
    None, "", "x" * 300, -1, -1e9, 0, 1e12, 2**70, 3.5, True, [], [1, 2], {}, {"dist": "uniform", "low": 5, "high": 1},
    {"dist": "normal", "mean": 0, "std": -1}, {"dist": "nope"}, {"dist": "choice", "values": []},
    "../../etc/passwd", "/abs/path", "a/../../b", "nan", float("nan"), float("inf"), "studio", "png",
    [10, -10], [-1000, 1000], "1e12", 1e6, "y" * 100_000,
])


def _paths(node, prefix=()):
    """Every (path, value) in the nested recipe."""
    if isinstance(node, dict):
        for k, v in node.items():
            yield prefix + (k,), v
            yield from _paths(v, prefix + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield prefix + (i,), v
            yield from _paths(v, prefix + (i,))


ALL_PATHS = [p for p, _ in _paths(VALID)]


@st.composite
def mutations(draw):
    data = copy.deepcopy(VALID)
    kind = draw(st.sampled_from(["replace", "unknown_key", "delete"]))
    path = draw(st.sampled_from(ALL_PATHS))
    parent = data
    for key in path[:-1]:
        parent = parent[key]
    if kind == "replace":
        parent[path[-1]] = draw(BAD_VALUES)
    elif kind == "unknown_key" and isinstance(parent, dict):
        key = draw(st.sampled_from(["colour", "spp2", "Name", "extra"]))
        parent[key] = 1
        path = path[:-1] + (key,)
    elif isinstance(parent, dict):
        del parent[path[-1]]
    else:
        parent[path[-1]] = draw(BAD_VALUES)
    return path, data


def _write_take(folder: Path) -> None:
    """A one-second Live Link Face CSV at 60 fps in ``folder/takes`` (validate checks that the takes exist)."""
    (folder / "takes").mkdir()
    header = ["Timecode", "BlendShapeCount", *LIVE_LINK_SHAPES, "HeadYaw", "HeadPitch", "HeadRoll",
              "LeftEyeYaw", "LeftEyePitch", "LeftEyeRoll", "RightEyeYaw", "RightEyePitch", "RightEyeRoll"]
    rows = [[f"10:00:00:{f:02d}.000", "61", *([f"{f / 60:.3f}"] * 52), *(["0.0"] * 9)] for f in range(60)]
    with open(folder / "takes" / "a.csv", "w", newline="") as fh:
        csv.writer(fh).writerows([header, *rows])


@settings(max_examples=250, deadline=None, derandomize=True, database=None,  # the same cases on every run and machine
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(case=mutations())
def test_mutated_recipes_never_crash(tmp_path_factory, capsys, case):
    path, data = case
    tmp = tmp_path_factory.mktemp("fuzz")
    _write_take(tmp)
    recipe = tmp / "recipe.yaml"
    recipe.write_text(yaml.safe_dump(data, allow_unicode=True))
    capsys.readouterr()
    code = main(["validate", str(recipe)])
    err = capsys.readouterr().err
    event(f"exit code {code}")
    assert code in (0, 2), f"exit {code} for {path}: {err}"
    assert "Traceback" not in err
    if code == 2:
        assert "recipe.yaml" in err and ":" in err
        assert len(err) < 2000, f"{len(err)} characters of error for {path}"
        # The message names the mutated field or the section that holds it.
        assert any(str(p) in err for p in path if isinstance(p, str)) or "(top level)" in err, (path, err)
        out = tmp / "out"
        assert main(["run", str(recipe), "--out", str(out), "--no-progress"]) == 2
        assert not out.exists(), "a rejected recipe wrote output"


def _validate(tmp: Path, text: str, capsys) -> tuple[int, str]:
    """(exit code, stderr, or stdout when it exits 0) of ``augment validate`` on ``text``."""
    recipe = tmp / "recipe.yaml"
    recipe.write_text(text)
    capsys.readouterr()
    code = main(["validate", str(recipe)])
    captured = capsys.readouterr()
    return code, captured.out if code == 0 else captured.err


def _laughs(levels: int, use: str = "sequences") -> str:
    """A billion-laughs document: each anchor is a list of nine aliases of the one before (9**levels values)."""
    lines = ["name: lol", 'a0: &a0 ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    lines += [f"a{i}: &a{i} [{', '.join([f'*a{i - 1}'] * 9)}]" for i in range(1, levels + 1)]
    return "\n".join(lines + [f"{use}: *a{levels}"]) + "\n"


@pytest.mark.parametrize("levels", [5, 12])
def test_alias_bombs_are_one_line_errors_in_bounded_memory(tmp_path, capsys, levels):
    code, err = _validate(tmp_path, _laughs(levels), capsys)
    assert code == 2 and len(err.strip().splitlines()) == 1 and len(err) < 300, err
    assert "aliases" in err and "100,000" in err
    # 9**12 (2.8e11) values if expanded; refused having built only the node graph of the file
    tracemalloc.start()
    with pytest.raises(InputError, match="more than 100,000 values"):
        strict_yaml.load(_laughs(levels), "bomb")
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < 5_000_000, f"{peak} bytes to refuse a {levels}-level alias bomb"


def test_aliases_within_the_limit_and_merge_keys_still_load():
    data = strict_yaml.load("base: &b {spp: 4, width: 32}\nrender: {<<: *b, spp: 8}\nother: *b\n", "t")
    assert data["render"] == {"spp": 8, "width": 32} and data["other"] == {"spp": 4, "width": 32}
    with pytest.raises(InputError, match="refers to a node that contains it"):
        strict_yaml.load("x: &a [1, *a]\n", "t")


@pytest.mark.parametrize("text, key, line", [
    ("name: d\nsequences: 2\nrender: {spp: 4}\nsequences: 3\n", "sequences", 4),
    ("name: d\nscene:\n  ranges: {yaw_deg: [1, 2], yaw_deg: [3, 4]}\n", "yaw_deg", 3),
    ("name: d\nrender:\n  spp: 4\n  width: 64\n  spp: 8\n", "spp", 5),
])
def test_duplicate_keys_are_errors_naming_key_and_line(tmp_path, capsys, text, key, line):
    code, err = _validate(tmp_path, text, capsys)
    assert code == 2 and f"duplicate key {key!r}" in err and f"line {line}" in err, err
    with pytest.raises(InputError, match=f"duplicate key '{key}'"):
        strict_yaml.load(text, "t")


@pytest.mark.parametrize("value", ["1e12", "1000001", "2e6"])
def test_too_many_sequences_says_the_limit_and_why(tmp_path, capsys, value):
    code, err = _validate(tmp_path, f"name: big\nsequences: {value}\n", capsys)
    assert code == 2 and "sequences" in err and "at most 1,000,000" in err and "six digits" in err, err
    assert "Value error" not in err


def test_whole_numbers_in_exponent_form_are_counts(tmp_path, capsys):
    code, out = _validate(tmp_path, "name: k\nsequences: 1e3\n", capsys)
    assert code == 0 and "1000 sequence(s)" in out, out
    code, err = _validate(tmp_path, "name: k\nsequences: 2.5\n", capsys)
    assert code == 2 and "sequences" in err


@pytest.mark.parametrize("field, value, expect", [
    ("yaw_deg", [10, -10], "reversed"), ("yaw_deg", [-1000, 1000], "[-180, 180]"),
    ("pitch_deg", [5, -5], "reversed"), ("kelvin", [100, 200], "[1000, 40000]"),
    ("distance_scale", [0, 1], "[0.1, 10]"), ("ev_jitter", -1.0, "[0, 5]"), ("light_orbit_deg", 720.0, "[0, 180]"),
])
def test_reversed_and_absurd_scene_ranges_name_the_field(tmp_path, capsys, field, value, expect):
    code, err = _validate(tmp_path, yaml.safe_dump({"name": "r", "scene": {"ranges": {field: value}}}), capsys)
    assert code == 2 and f"scene.ranges: {field}: " in err and expect in err, err


def test_huge_values_are_cut_in_messages(tmp_path, capsys):
    blob = "z" * 1_000_000
    for text in (yaml.safe_dump({"name": blob}), yaml.safe_dump({"name": "h", "scene": {"template": blob}}),
                 yaml.safe_dump({"name": "h", "scene": {"ranges": {"yaw_deg": blob}}}),
                 yaml.safe_dump({"name": "h", "performance": {"source": blob}}),
                 yaml.safe_dump({"name": "h", blob: 1})):
        code, err = _validate(tmp_path, text, capsys)
        assert code == 2 and len(err) < 2000 and "characters" in err, err[:300]
