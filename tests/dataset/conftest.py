"""A tiny real dataset shared by the dataset tests: recipes/regression.yaml (3 sequences of 4 frames,
48 px, 2 spp) on the shared Live Link takes, with PNG and EXR images and NPZ + PLY geometry."""

from __future__ import annotations

from pathlib import Path

import pytest

from dataset_support import regression_recipe


@pytest.fixture(scope="session")
def tiny_dataset(tmp_path_factory, perf_dir) -> Path:
    """Folder of a finished regression dataset (read it, never change it: copy it first)."""
    from augment.cli import main

    tmp = tmp_path_factory.mktemp("tiny")
    recipe = regression_recipe(tmp, perf_dir)
    assert main(["run", str(recipe), "--out", str(tmp / "out"), "--no-progress"]) == 0
    return tmp / "out" / "regression"
