import json

import pytest

from augment.dataset.layout import DatasetLayout
from augment.errors import InputError
from augment.io.paths import atomic_path, inside


def test_sequence_commit_is_all_or_nothing(tmp_path):
    layout = DatasetLayout(tmp_path / "ds")
    with layout.sequence_writer(0) as d:
        (d / "meta.json").write_text(json.dumps({"id": 0}))
    with pytest.raises(RuntimeError):
        with layout.sequence_writer(1) as d:
            (d / "frame.png").write_bytes(b"x")
            raise RuntimeError("killed mid-sequence")
    assert layout.committed() == [0]
    assert not [p for p in layout.root.iterdir() if p.name.startswith(".tmp-")]
    assert layout.rebuild_manifest() == 1
    assert layout.read_manifest() == [{"id": 0}]
    with pytest.raises(InputError, match="exists already"):
        with layout.sequence_writer(0):
            pass


def test_remove_partial_cleans_leftovers(tmp_path):
    layout = DatasetLayout(tmp_path)
    (tmp_path / ".tmp-seq_000003-abc").mkdir()
    (tmp_path / ".tmp-seq_000003-abc" / "x").write_text("half")
    assert layout.remove_partial() == 1
    assert layout.committed() == []


def test_atomic_path_leaves_nothing_on_failure(tmp_path):
    target = tmp_path / "out.json"
    with pytest.raises(ValueError):
        with atomic_path(target) as tmp:
            tmp.write_text("partial")
            raise ValueError
    assert list(tmp_path.iterdir()) == []


def test_inside_refuses_escapes(tmp_path):
    assert inside(tmp_path, "a/b") == (tmp_path / "a" / "b").resolve()
    for bad in ("../x", "/etc/passwd", "a/../../x"):
        with pytest.raises(InputError, match="escapes"):
            inside(tmp_path, bad)


def test_written_files_get_the_usual_permissions(tmp_path):
    import os
    import stat

    from augment.io.paths import DIR_MODE, FILE_MODE

    with atomic_path(tmp_path / "f.txt") as tmp:
        tmp.write_text("x")
    assert stat.S_IMODE(os.stat(tmp_path / "f.txt").st_mode) == FILE_MODE
    layout = DatasetLayout(tmp_path / "ds")
    with layout.sequence_writer(0) as d:
        (d / "meta.json").write_text("{}")
    assert stat.S_IMODE(os.stat(layout.sequence_dir(0)).st_mode) == DIR_MODE
    assert FILE_MODE & 0o044  # readable by others under the usual umask 022
