"""A finished dataset carries its card (README.md) and a sha256 manifest; `augment verify` checks it."""

from __future__ import annotations

import shutil

import pytest

from augment.cli import main
from augment.dataset.checksums import MANIFEST, parse
from augment.dataset.layout import DatasetLayout


def test_dataset_card_states_recipe_counts_classes_and_licences(tiny_dataset):
    card = (tiny_dataset / "README.md").read_text()
    rows = DatasetLayout(tiny_dataset).read_manifest()
    frames = sum(r["n_frames"] for r in rows)
    assert card.startswith("# regression\n")
    assert f"sequences: {len(rows)}; frames: {frames}; images per pass: {frames} (cameras: cam0)" in card
    assert "48 x 48 px, 2 spp" in card and "root seed 7" in card
    assert "| 9 | eyelashes |" in card and "| 0 | background |" in card
    assert "OpenCV" in card and "rig_to_world" in card
    assert "built-in procedural head: the same licence as augment (MIT)" in card
    assert "Live Link Face takes" in card and "apfel.csv" in card


def test_manifest_lists_every_file_and_is_written_last(tiny_dataset):
    entries = dict(parse((tiny_dataset / MANIFEST).read_text(), MANIFEST))
    files = {p.relative_to(tiny_dataset).as_posix() for p in tiny_dataset.rglob("*") if p.is_file()}
    assert set(entries) == files - {MANIFEST}
    assert "README.md" in entries and "seq_000001/cam0/rgb_00002.png" in entries
    newest = max(p.stat().st_mtime_ns for p in tiny_dataset.rglob("*") if p.is_file() and p.name != MANIFEST)
    assert (tiny_dataset / MANIFEST).stat().st_mtime_ns >= newest


@pytest.fixture
def copy(tiny_dataset, tmp_path):
    root = tmp_path / "copy"
    shutil.copytree(tiny_dataset, root)
    return root


def test_verify_passes_an_intact_dataset(copy, capsys):
    assert main(["verify", str(copy)]) == 0
    assert "intact" in capsys.readouterr().out


@pytest.mark.parametrize("damage", ["flip", "truncate", "delete", "extra"])
def test_verify_names_the_damaged_file(copy, capsys, damage):
    target = copy / "seq_000001" / "cam0" / "rgb_00002.png"
    if damage == "flip":
        data = bytearray(target.read_bytes())
        data[len(data) // 2] ^= 0x01  # one bit of one byte
        target.write_bytes(bytes(data))
    elif damage == "truncate":
        target.write_bytes(target.read_bytes()[:-1])
    elif damage == "delete":
        target.unlink()
    else:
        target = copy / "seq_000001" / "cam0" / "rgb_00099.png"
        target.write_bytes(b"stray")
    assert main(["verify", str(copy)]) == 2
    err = capsys.readouterr().err
    assert str(target) in err and "Traceback" not in err and len(err.strip().splitlines()) == 1


def test_verify_without_a_manifest_is_a_clear_error(copy, capsys):
    (copy / MANIFEST).unlink()
    assert main(["verify", str(copy)]) == 2
    assert MANIFEST in capsys.readouterr().err
