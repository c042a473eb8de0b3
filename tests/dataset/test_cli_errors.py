"""Clean one-line errors (exit 2) for outputs that cannot be written and for readers that go away."""

from __future__ import annotations

import subprocess
import sys

import pytest

from augment.cli import main
from dataset_support import regression_recipe


def test_out_that_is_a_file_exits_2_before_writing(tmp_path, perf_dir, capsys):
    recipe = regression_recipe(tmp_path, perf_dir)
    blocker = tmp_path / "afile"
    blocker.write_text("x")
    for out in (blocker, blocker / "below"):
        assert main(["run", str(recipe), "--out", str(out), "--no-progress"]) == 2
        err = capsys.readouterr().err
        assert str(out) in err and "expected a folder" in err and len(err.strip().splitlines()) == 1
    assert blocker.read_text() == "x"


def test_unwritable_out_exits_2_with_one_line(tmp_path, perf_dir, capsys):
    recipe = regression_recipe(tmp_path, perf_dir)
    out = "/proc/augment-cannot-write-here"  # not creatable, even by root
    assert main(["run", str(recipe), "--out", out, "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert out in err and "Traceback" not in err and len(err.strip().splitlines()) == 1


def test_export_to_a_file_exits_2(tiny_dataset, tmp_path, capsys):
    blocker = tmp_path / "afile"
    blocker.write_text("x")
    assert main(["export", "webdataset", str(tiny_dataset), "--out", str(blocker)]) == 2
    assert "expected a folder" in capsys.readouterr().err
    assert main(["export", "coco", str(tiny_dataset), "--out", str(tmp_path)]) == 2
    assert "is a folder" in capsys.readouterr().err


@pytest.mark.parametrize("command", ["validate", "inspect", "perf info"])
def test_json_into_a_closed_pipe_is_one_line_exit_2(command, tiny_dataset, perf_dir, tmp_path):
    target = {"validate": str(regression_recipe(tmp_path, perf_dir)), "inspect": str(tiny_dataset),
              "perf info": str(perf_dir / "livelinkface-alexdjulin" / "facial.csv")}[command]
    extra = ["--plot", str(tmp_path / "cov.png")] if command == "inspect" else []
    args = [sys.executable, "-m", "augment.cli", *command.split(), target, "--json", *extra]
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    proc.stdout.close()  # the reader is gone before anything is written (as `| head` after its lines)
    err = proc.stderr.read()
    assert proc.wait(timeout=120) == 2, err
    assert "broken pipe" in err and "Traceback" not in err and len(err.strip().splitlines()) == 1, err
