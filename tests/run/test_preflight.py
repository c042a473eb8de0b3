"""`augment validate` is a pre-flight, and `augment run` runs it before writing anything: missing
takes, globs that match nothing, missing HDRIs, an unknown rig, a missing or corrupt checkpoint and
an unknown scene template are exit 2 naming the field and the value, with nothing written."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
import yaml

from augment.cli import main
from augment.dataset.layout import DatasetLayout
from augment.motion.training.checkpoint import shipped_checkpoint

REGRESSION = Path(__file__).resolve().parents[2] / "recipes" / "regression.yaml"


def _recipe(tmp: Path, perf_dir: Path, **changes) -> Path:
    """recipes/regression.yaml (rig decoder, two takes), one sequence, named 'pre'."""
    data = yaml.safe_load(REGRESSION.read_text())
    data.update(name="pre", sequences=1)
    data["performance"]["takes"] = [str(perf_dir / "livelinkface-alexdjulin" / "apfel.csv"),
                                    str(perf_dir / "livelinkface-alexdjulin" / "facial.csv")]
    for key, value in changes.items():
        section, _, leaf = key.rpartition(".")
        (data.setdefault(section, {}) if section else data)[leaf] = value
    path = tmp / "recipe.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def _corrupt_checkpoint(tmp: Path) -> Path:
    folder = tmp / "corrupt_ckpt"
    shutil.copytree(shipped_checkpoint("builtin"), folder)
    weights = folder / "weights.safetensors"
    data = bytearray(weights.read_bytes())
    data[-4096:] = bytes(b ^ 0xFF for b in data[-4096:])  # 4 KiB of the weights, as in the issue
    weights.write_bytes(bytes(data))
    return folder


MODEL = {"decoder": "model", "performance.source": "sample", "performance.takes": []}
CASES = {
    "missing take": ({"performance.takes": ["/no/such/take.csv"]}, "performance.takes", "/no/such/take.csv"),
    "take glob matches nothing": ({"performance.takes": ["takes/*.csv"]}, "performance.takes", "takes/*.csv"),
    "take of unknown kind": ({"performance.takes": [str(REGRESSION)]}, "performance.takes", "regression.yaml"),
    "missing hdri name": ({"scene.hdri": ["no_such_map_1k.hdr"]}, "scene.hdri", "no_such_map_1k.hdr"),
    "hdri glob matches nothing": ({"scene.hdri": ["maps/*.hdr"]}, "scene.hdri", "maps/*.hdr"),
    "unknown rig": ({"rig": "biultin"}, "rig", "biultin"),
    "missing checkpoint": ({**MODEL, "checkpoint": "no_such_run"}, "checkpoint", "no_such_run"),
    "corrupt checkpoint": ({**MODEL, "checkpoint": "corrupt_ckpt"}, "checkpoint", "weights.safetensors"),
    "unknown template": ({"scene.template": "stuido"}, "scene.template", "stuido"),
    "unknown template in a choice": ({"scene.template": {"dist": "choice", "values": ["studio", "ofice"]}},
                                     "scene.template", "ofice"),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_missing_or_bad_inputs_fail_validate_and_run_before_anything_is_written(tmp_path, perf_dir, capsys, case):
    changes, field, value = CASES[case]
    if "checkpoint" in case:
        _corrupt_checkpoint(tmp_path)
    recipe = _recipe(tmp_path, perf_dir, **changes)
    assert main(["validate", str(recipe)]) == 2
    err = capsys.readouterr().err
    assert field in err and value in err and "Traceback" not in err, err
    assert len(err.strip().splitlines()) == 1, err
    out = tmp_path / "out"
    for extra in ([], ["--dry-run"], ["--workers", "2"]):
        assert main(["run", str(recipe), "--out", str(out), "--no-progress", *extra]) == 2
        assert field in capsys.readouterr().err
        assert not out.exists(), f"{case}: run {extra} wrote {sorted(p.name for p in out.rglob('*'))}"


def test_a_corrected_template_typo_then_runs(tmp_path, perf_dir, capsys):
    """The issue's sequence: a typo is refused up front, so the corrected recipe is not "made from a
    different recipe" and renders."""
    out = tmp_path / "out"
    typo = _recipe(tmp_path, perf_dir, **{"scene.template": "stuido"})
    assert main(["run", str(typo), "--out", str(out), "--no-progress"]) == 2
    assert "'stuido'" in capsys.readouterr().err and not out.exists()
    fixed = _recipe(tmp_path, perf_dir, **{"scene.template": "studio"})
    assert main(["validate", str(fixed)]) == 0
    assert main(["run", str(fixed), "--out", str(out), "--no-progress"]) == 0
    assert DatasetLayout(out / "pre").committed() == [0]


def test_a_folder_with_no_committed_sequence_takes_any_recipe(tmp_path, perf_dir):
    """A run that failed after writing its recipe but before its first commit leaves nothing to
    keep: another recipe of the same name may start there."""
    root = tmp_path / "out" / "pre"
    root.mkdir(parents=True)
    (root / "resolved.yaml").write_text("name: pre\nseed: 99\n")
    recipe = _recipe(tmp_path, perf_dir)
    assert main(["run", str(recipe), "--out", str(tmp_path / "out"), "--no-progress"]) == 0
    assert DatasetLayout(root).committed() == [0]
    assert "seed: 7" in (root / "resolved.yaml").read_text()
