"""Recipe fuzzing: random mutations of a valid recipe are either valid or rejected with exit code 2,
a message naming the field, and nothing written — never a traceback."""

from __future__ import annotations

import copy
import csv
from pathlib import Path

import yaml
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from augment.cli import main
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


@settings(max_examples=250, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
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
        # The message names the mutated field or the section that holds it.
        assert any(str(p) in err for p in path if isinstance(p, str)) or "(top level)" in err, (path, err)
        out = tmp / "out"
        assert main(["run", str(recipe), "--out", str(out), "--no-progress"]) == 2
        assert not out.exists(), "a rejected recipe wrote output"
