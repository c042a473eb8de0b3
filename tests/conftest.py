"""Shared fixtures: the real data in ../shared, unpacked into a cache outside the repository."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SHARED = Path(os.environ.get("AUGMENT_SHARED", REPO.parent / "shared"))
ICT_ARCHIVE = SHARED / "ict-facekit" / "ICT-FaceKit-FaceXModel.tar.xz"
PERF_DIR = SHARED / "performances"
HDRI_DIR = SHARED / "hdri"
TEST_CACHE = Path(os.environ.get("AUGMENT_TEST_CACHE", Path.home() / ".cache" / "augment-tests"))


def _need(path: Path) -> Path:
    if not path.exists():
        pytest.skip(f"real data not found at {path} (set AUGMENT_SHARED)")
    return path


@pytest.fixture(scope="session")
def ict_archive() -> Path:
    """The shared ICT-FaceKit archive (read-only)."""
    return _need(ICT_ARCHIVE)


@pytest.fixture(scope="session")
def ict_dir(ict_archive: Path) -> Path:
    """The unpacked ``FaceXModel`` folder, unpacked once into the test cache."""
    out = TEST_CACHE / "ict"
    model = out / "FaceXModel"
    if not (model / "vertex_indices.json").exists():
        out.mkdir(parents=True, exist_ok=True)
        tmp = out / ".unpacking"
        subprocess.run(["rm", "-rf", str(tmp)], check=True)
        tmp.mkdir()
        subprocess.run(f"xz -dc '{ict_archive}' | tar x -C '{tmp}'", shell=True, check=True)
        os.replace(tmp / "FaceXModel", model)
        subprocess.run(["rm", "-rf", str(tmp)], check=True)
    return model


@pytest.fixture(scope="session")
def perf_dir() -> Path:
    """The shared Live Link Face takes (read-only)."""
    return _need(PERF_DIR)


@pytest.fixture(scope="session")
def hdri_dir() -> Path:
    """The shared HDR environment maps (read-only)."""
    return _need(HDRI_DIR)


@pytest.fixture(scope="session")
def live_link_csvs(perf_dir: Path) -> list[Path]:
    return sorted(perf_dir.glob("*/*.csv"))


@pytest.fixture(scope="session")
def ict_env(ict_archive: Path) -> dict[str, str]:
    """Environment that points ICT resolution at the shared archive (no download in tests)."""
    os.environ["AUGMENT_ICT_PATH"] = str(ict_archive)
    return {**os.environ, "AUGMENT_ICT_PATH": str(ict_archive)}


REAL_FACES_DIR = SHARED / "real-faces"


@pytest.fixture(scope="session")
def real_faces() -> Path:
    """The shared real photographs with 300-W annotations (read-only; research use only: tests and
    benchmarks, never committed or shipped)."""
    return _need(REAL_FACES_DIR / "helen_test")


def pytest_collection_modifyitems(config, items):
    """Tests that need the ICT archive carry the ``ict`` marker (``-m "not ict"`` runs without it)."""
    for item in items:
        if "ict_archive" in getattr(item, "fixturenames", ()):
            item.add_marker(pytest.mark.ict)
