"""Fixtures of the sim2real tests: a tiny rendered dataset and 5 real photographs."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from augment.cli import main

REGRESSION = Path(__file__).resolve().parents[2] / "recipes" / "regression.yaml"


@pytest.fixture(scope="session")
def tiny_dataset(tmp_path_factory, perf_dir) -> Path:
    """Two sequences of 4 frames, 64², the built-in head (recipes/regression.yaml, smaller)."""
    tmp = tmp_path_factory.mktemp("s2r_data")
    data = yaml.safe_load(REGRESSION.read_text())
    data.update(name="s2r", sequences=2, render={"width": 64, "height": 64, "spp": 2, "denoise": False})
    data["performance"]["takes"] = [str(perf_dir / "livelinkface-alexdjulin" / "apfel.csv")]
    (tmp / "recipe.yaml").write_text(yaml.safe_dump(data))
    assert main(["run", str(tmp / "recipe.yaml"), "--out", str(tmp / "out"), "--no-progress"]) == 0
    return tmp / "out" / "s2r"


@pytest.fixture(scope="session")
def real5(tmp_path_factory, real_faces) -> Path:
    """Links to the first 5 HELEN-test photographs and their annotations."""
    out = tmp_path_factory.mktemp("real5")
    for img in sorted(real_faces.glob("*.jpg"))[:5]:
        for f in (img, img.with_suffix(".pts")):
            (out / f.name).symlink_to(f)
    return out
