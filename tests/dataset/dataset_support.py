"""Helpers of the dataset tests (a module of its own: test files cannot import a conftest by name)."""

from __future__ import annotations

from pathlib import Path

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
