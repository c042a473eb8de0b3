"""A tiny real dataset shared by the dataset tests: recipes/regression.yaml (3 sequences of 4 frames,
48 px, 2 spp) on the shared Live Link takes, with PNG and EXR images and NPZ + PLY geometry."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

REGRESSION = Path(__file__).resolve().parents[2] / "recipes" / "regression.yaml"


def regression_recipe(folder: Path, perf_dir: Path, **changes) -> Path:
    """recipes/regression.yaml with its takes pointed at ``perf_dir``, written into ``folder``."""
    data = yaml.safe_load(REGRESSION.read_text())
    data["performance"]["takes"] = [str(perf_dir / "livelinkface-alexdjulin" / "apfel.csv"),
                                    str(perf_dir / "livelinkface-alexdjulin" / "facial.csv")]
    data["output"]["geometry"] = ["npz", "ply"]
    data.update(changes)
    path = folder / "recipe.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.fixture(scope="session")
def tiny_dataset(tmp_path_factory, perf_dir) -> Path:
    """Folder of a finished regression dataset (read it, never change it: copy it first)."""
    from augment.cli import main

    tmp = tmp_path_factory.mktemp("tiny")
    recipe = regression_recipe(tmp, perf_dir)
    assert main(["run", str(recipe), "--out", str(tmp / "out"), "--no-progress"]) == 0
    return tmp / "out" / "regression"
