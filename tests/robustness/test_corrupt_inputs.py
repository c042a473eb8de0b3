"""Corrupt and mismatched inputs through the CLI: exit code 2, one line naming the file, no traceback,
nothing written."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml

from augment.cli import main
from augment.rig.builtin import builtin_rig
from augment.rig.io import save_rig


def _fails_naming(capsys, argv: list[str], name: str) -> str:
    capsys.readouterr()
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and name in err, err
    return err


@pytest.fixture(scope="module")
def tiny_checkpoint(tmp_path_factory, perf_dir) -> Path:
    out = tmp_path_factory.mktemp("ckpt") / "run"
    assert main(["train", "--out", str(out), "--rig", "builtin", "--performances", str(perf_dir),
                 "--steps", "2", "--batch-size", "2", "--val-every", "2", "--threads", "1", "--no-progress",
                 "--set", "model.dim=16", "--set", "model.ffn_hidden=32", "--set", "model.mlp_hidden=32"]) == 0
    return out


def test_truncated_and_nan_live_link_csvs(tmp_path, perf_dir, capsys):
    src = (perf_dir / "livelinkface-alexdjulin" / "apfel.csv").read_text().splitlines()
    cut = tmp_path / "cut.csv"
    cut.write_text("\n".join(src[:50]) + "\n" + src[50][: len(src[50]) // 2] + "\n")
    _fails_naming(capsys, ["perf", "info", str(cut)], "cut.csv")
    cells = src[10].split(",")
    cells[5] = "nan"
    nan = tmp_path / "nan.csv"
    nan.write_text("\n".join(src[:10] + [",".join(cells)] + src[11:40]) + "\n")
    _fails_naming(capsys, ["perf", "info", str(nan)], "nan.csv")
    out = tmp_path / "p.npz"
    _fails_naming(capsys, ["perf", "import", str(nan), "--rig", "builtin", "--out", str(out)], "nan.csv")
    assert not out.exists()


def test_truncated_npz_files(tmp_path, capsys):
    rig_file = save_rig(builtin_rig(), tmp_path / "rig.npz")
    data = rig_file.read_bytes()
    (tmp_path / "cut_rig.npz").write_bytes(data[: len(data) // 3])
    _fails_naming(capsys, ["rig", "info", str(tmp_path / "cut_rig.npz")], "cut_rig.npz")
    (tmp_path / "cut_perf.npz").write_bytes(data[:1000])
    _fails_naming(capsys, ["perf", "info", str(tmp_path / "cut_perf.npz")], "cut_perf.npz")
    np.savez(tmp_path / "alien.npz", x=np.zeros(3))
    _fails_naming(capsys, ["rig", "info", str(tmp_path / "alien.npz")], "alien.npz")


def test_wrong_vertex_count_for_the_rig(tmp_path, capsys):
    rig = builtin_rig()
    verts = np.repeat(rig.canonical[None, :-5], 3, axis=0)
    np.savez(tmp_path / "seq.npz", vertices=verts)
    out = tmp_path / "w.npz"
    _fails_naming(capsys, ["fit", str(tmp_path / "seq.npz"), "--rig", "builtin", "--out", str(out)], "vertices")
    assert not out.exists()


def _recipe(tmp: Path, **kw) -> Path:
    data = {"name": "bad", "sequences": 1, "timing": {"duration_s": 0.1, "fps": 10},
            "render": {"width": 32, "height": 32, "spp": 1}, **kw}
    path = tmp / "r.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_truncated_checkpoint_and_another_rigs_checkpoint(tmp_path, tiny_checkpoint, capsys, ict_env):
    broken = tmp_path / "broken"
    shutil.copytree(tiny_checkpoint, broken)
    weights = (broken / "weights.safetensors").read_bytes()
    (broken / "weights.safetensors").write_bytes(weights[: len(weights) // 2])
    out = tmp_path / "out"
    _fails_naming(capsys, ["run", str(_recipe(tmp_path, checkpoint=str(broken))), "--out", str(out)], "broken")
    assert not out.exists()
    err = _fails_naming(capsys, ["run", str(_recipe(tmp_path, rig="ict", checkpoint=str(tiny_checkpoint))),
                                 "--out", str(out)], str(tiny_checkpoint))
    assert "made for rig 'builtin'" in err
    assert not out.exists()


def test_recipe_take_that_is_corrupt(tmp_path, perf_dir, capsys):
    src = (perf_dir / "livelinkface-alexdjulin" / "facial.csv").read_text().splitlines()
    (tmp_path / "take.csv").write_text("\n".join(src[:20]) + "\n1,2,3\n")
    recipe = _recipe(tmp_path, decoder="rig", performance={"source": "take", "takes": ["take.csv"]})
    out = tmp_path / "out"
    _fails_naming(capsys, ["run", str(recipe), "--out", str(out)], "take.csv")
    assert not out.exists()
