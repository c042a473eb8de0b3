"""`augment export webdataset` read back by the real `webdataset` package, a torch DataLoader and
Hugging Face `datasets`: one sample per frame and camera, every label, re-exports that replace."""

from __future__ import annotations

import json
import shutil
import tarfile
from pathlib import Path

import numpy as np
import pytest
import torch

from augment.cli import main
from augment.dataset.layout import DatasetLayout
from augment.dataset.shards import decode_depth_png
from augment.io.files import read_image

from augment.dataset.sequence import LABEL_KEYS  # noqa: E402

wds = pytest.importorskip("webdataset", reason="the 'webdataset' extra is not installed")

IMAGE_FIELDS = {"rgb.png", "depth.png", "normal.png", "seg.png"}
NPY_FIELDS = {f"{'intrinsics' if k == 'K' else k}.npy" for k in LABEL_KEYS + ("time_s",)}  # every label array


def _export(root: Path, out: Path, *args: str) -> list[Path]:
    assert main(["export", "webdataset", str(root), "--out", str(out), *args]) == 0
    return sorted(out.glob("shard-*.tar"))


def _expected_keys(root: Path) -> set[str]:
    return {f"seq_{int(r['id']):06d}_{cam}_{f:05d}" for r in DatasetLayout(root).read_manifest()
            for cam in r["cameras"] for f in range(r["n_frames"])}


def _as_tensors(sample: dict) -> dict:
    """A decoded WebDataset sample → tensors and the strings a training loop keys on."""
    meta = sample["json"]
    return {"key": sample["__key__"], "sequence": meta["sequence"], "camera": meta["camera"], "frame": meta["frame"],
            "rgb": torch.from_numpy(np.array(sample["rgb.png"])).permute(2, 0, 1),
            "depth": torch.from_numpy(np.array(sample["depth.png"])),
            "seg": torch.from_numpy(np.array(sample["seg.png"][..., 0])),
            "landmarks_2d": torch.from_numpy(sample["landmarks_2d.npy"]),
            "landmarks_2d_json": torch.tensor(meta["landmarks_2d"]),
            "K": torch.from_numpy(sample["intrinsics.npy"]), "extrinsics": torch.from_numpy(sample["extrinsics.npy"])}


def test_webdataset_gives_one_sample_per_frame_with_its_labels(tiny_dataset, tmp_path):
    shards = _export(tiny_dataset, tmp_path / "wds", "--shard-size", "5")
    expected = _expected_keys(tiny_dataset)
    assert len(shards) == -(-len(expected) // 5)
    raw = wds.WebDataset([str(s) for s in shards], shardshuffle=False, empty_check=False)
    fields = {k for s in raw for k in s if not k.startswith("__")}
    assert fields == IMAGE_FIELDS | NPY_FIELDS | {"json"}
    pipeline = (wds.WebDataset([str(s) for s in shards], shardshuffle=False)
                .decode(wds.handle_extension("depth.png", decode_depth_png), "rgb8").map(_as_tensors))
    loader = torch.utils.data.DataLoader(pipeline, batch_size=4, num_workers=0)
    seen: list[str] = []
    for batch in loader:
        for i, key in enumerate(batch["key"]):
            seen.append(key)
            seq, cam, f = batch["sequence"][i], batch["camera"][i], int(batch["frame"][i])
            assert key == f"{seq}_{cam}_{f:05d}"
            folder = tiny_dataset / seq / cam
            rgb, _ = read_image(folder / f"rgb_{f:05d}.png")
            depth, _ = read_image(folder / f"depth_{f:05d}.png")
            seg, _ = read_image(folder / f"seg_{f:05d}.png")
            assert np.array_equal(batch["rgb"][i].permute(1, 2, 0).numpy(), rgb)
            assert np.array_equal(batch["depth"][i].numpy(), depth[..., 0] * np.float32(1e-4))
            assert np.array_equal(batch["seg"][i].numpy(), seg[..., 0])
            with np.load(tiny_dataset / seq / "labels.npz") as lab:
                assert np.array_equal(batch["landmarks_2d"][i].numpy(), lab[f"{cam}.landmarks_2d"][f])
                assert np.array_equal(batch["K"][i].numpy(), lab[f"{cam}.K"][f])
                assert np.array_equal(batch["extrinsics"][i].numpy(), lab[f"{cam}.extrinsics"][f])
            assert torch.allclose(batch["landmarks_2d_json"][i].float(), batch["landmarks_2d"][i], atol=1e-4)
    assert len(seen) == len(set(seen)) and set(seen) == expected
    marker = json.loads((tmp_path / "wds" / "export.json").read_text())
    assert marker["samples"] == len(expected) and marker["shards"] == [s.name for s in shards]


def test_webdataset_windows_of_frames(tiny_dataset, tmp_path):
    shards = _export(tiny_dataset, tmp_path / "wds", "--window", "2")
    rows = DatasetLayout(tiny_dataset).read_manifest()
    expected = {f"seq_{int(r['id']):06d}_{cam}_{s:05d}" for r in rows for cam in r["cameras"]
                for s in range(0, r["n_frames"] - 1, 2)}
    samples = list(wds.WebDataset([str(s) for s in shards], shardshuffle=False).decode())
    assert {s["__key__"] for s in samples} == expected and len(samples) == len(expected)
    s = samples[1]
    seq, start = s["json"]["sequence"], s["json"]["start"]
    assert {"rgb_000.png", "rgb_001.png", "seg_001.png"} <= set(s)
    assert [fr["frame"] for fr in s["json"]["frames"]] == [start, start + 1]
    with np.load(tiny_dataset / seq / "labels.npz") as lab:
        assert np.array_equal(s["landmarks_2d.npy"], lab["cam0.landmarks_2d"][start:start + 2])
    assert main(["export", "webdataset", str(tiny_dataset), "--out", str(tmp_path / "w9"), "--window", "99"]) == 2


def test_huggingface_datasets_loads_the_shards(tiny_dataset, tmp_path):
    datasets = pytest.importorskip("datasets", reason="Hugging Face 'datasets' is not installed")
    shards = _export(tiny_dataset, tmp_path / "wds", "--shard-size", "4")
    ds = datasets.load_dataset("webdataset", data_files={"train": [str(s) for s in shards]}, split="train",
                               cache_dir=str(tmp_path / "hf_cache"))
    expected = _expected_keys(tiny_dataset)
    assert len(ds) == len(expected) and set(ds["__key__"]) == expected
    row = ds[0]
    seq, f = row["json"]["sequence"], row["json"]["frame"]
    rgb, _ = read_image(tiny_dataset / seq / "cam0" / f"rgb_{f:05d}.png")
    assert np.array_equal(np.asarray(row["rgb.png"]), rgb)
    with np.load(tiny_dataset / seq / "labels.npz") as lab:
        assert np.allclose(np.asarray(row["landmarks_2d.npy"]), lab["cam0.landmarks_2d"][f], atol=0)


def _keys_in(folder: Path) -> list[str]:
    names = [m for s in sorted(folder.glob("shard-*.tar")) for m in tarfile.open(s).getnames()]
    return [n.split(".", 1)[0] for n in names if n.endswith(".json")]


def test_reexport_replaces_the_previous_export(tiny_dataset, tmp_path):
    out = tmp_path / "wds"
    first = _export(tiny_dataset, out, "--shard-size", "2")
    second = _export(tiny_dataset, out, "--shard-size", "5")
    assert len(first) > len(second)
    assert sorted(out.glob("shard-*.tar")) == second, "shards of the first export are left behind"
    keys = _keys_in(out)
    assert len(keys) == len(set(keys)) == len(_expected_keys(tiny_dataset))
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")], "temporary folders left behind"


def test_failed_export_keeps_the_previous_one_and_foreign_folders_are_refused(tiny_dataset, tmp_path, capsys):
    root = tmp_path / "copy"
    shutil.copytree(tiny_dataset, root)
    out = tmp_path / "wds"
    before = {p.name: p.read_bytes() for p in _export(root, out, "--shard-size", "3")}
    missing = root / "seq_000002" / "cam0" / "seg_00003.png"
    missing.unlink()
    assert main(["export", "webdataset", str(root), "--out", str(out), "--shard-size", "2"]) == 2
    assert str(missing) in capsys.readouterr().err
    assert {p.name: p.read_bytes() for p in out.glob("shard-*.tar")} == before
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("keep me")
    assert main(["export", "webdataset", str(tiny_dataset), "--out", str(mine)]) == 2
    assert "notes.txt" in capsys.readouterr().err and (mine / "notes.txt").read_text() == "keep me"
