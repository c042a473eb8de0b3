"""`FaceDataset` on real renders: transform=, EXR passes, 3D landmarks, batches of mixed image sizes,
and a clear error for windows no sequence can hold."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from torch.utils.data import ConcatDataset, DataLoader, default_collate

from augment.cli import main
from augment.dataset.layout import DatasetLayout
from augment.dataset.loader import FaceDataset, collate
from augment.errors import InputError

from dataset_support import regression_recipe


def _project(points: torch.Tensor, K: torch.Tensor, E: torch.Tensor) -> np.ndarray:
    p = points.double().numpy() @ E[:3, :3].numpy().T + E[:3, 3].numpy()
    pix = p @ K.numpy().T
    return pix[:, :2] / pix[:, 2:3]


def test_transform_is_applied_to_every_item(tiny_dataset):
    plain = FaceDataset(tiny_dataset, passes=("rgb",))
    flipped = FaceDataset(tiny_dataset, passes=("rgb",), transform=lambda s: {**s, "rgb": s["rgb"].flip(-1)})
    assert len(plain) == len(flipped) > 0
    for i in (0, len(plain) - 1):
        assert torch.equal(flipped[i]["rgb"], plain[i]["rgb"].flip(-1))
        assert not torch.equal(flipped[i]["rgb"], plain[i]["rgb"])
    with pytest.raises(InputError, match="transform"):
        FaceDataset(tiny_dataset, transform="flip")


def test_exr_passes_and_3d_landmarks_agree_with_the_png_labels(tiny_dataset):
    ds = FaceDataset(tiny_dataset, passes=("depth", "seg"), exr=tuple(["rgb", "alpha", "depth", "seg", "normal",
                                                                          "uv", "position"]))
    item = ds[1]
    assert item["exr_rgb"].shape == (3, 48, 48) and item["exr_rgb"].dtype == torch.float32
    assert item["exr_uv"].shape == (2, 48, 48) and item["exr_position"].shape == (3, 48, 48)
    assert torch.equal(item["exr_seg"], item["seg"])
    hit = item["seg"] > 0
    # alpha is the path tracer's pixel coverage, seg the hit at the pixel centre: they differ on the outline only.
    assert 0 <= float(item["exr_alpha"].min()) and float(item["exr_alpha"].max()) <= 1
    assert float((item["exr_alpha"] - hit.float()).abs().mean()) < 0.05
    # The 16-bit PNG depth is the EXR depth rounded to 0.1 mm.
    assert float((item["depth"] - item["exr_depth"]).abs().max()) <= 0.5e-4 + 1e-6
    # position is the world point seen through each pixel centre.
    ys, xs = torch.nonzero(hit, as_tuple=True)
    uv = _project(item["exr_position"][:, ys, xs].T, item["K"], item["extrinsics"])
    assert np.abs(uv - np.stack([xs.numpy() + 0.5, ys.numpy() + 0.5], 1)).max() < 1e-2
    # The 3D landmarks project onto the 2D ones.
    assert item["landmarks_3d_world"].shape == (68, 3)
    uv = _project(item["landmarks_3d_world"], item["K"], item["extrinsics"])
    assert np.abs(uv - item["landmarks_2d_fixed"].numpy()).max() < 1e-2
    assert item["image_size"].tolist() == [48, 48]


def test_dense_landmarks_are_carried_and_lie_on_the_written_meshes(tiny_dataset):
    """recipes/regression.yaml asks for 32 dense points: each one is its triangle's barycentric point of
    the frame's mesh (geometry.npz, through rig_to_world) and projects onto its 2D label."""
    ds = FaceDataset(tiny_dataset, passes=("seg",), vertices=True)
    item = ds[len(ds) - 1]
    with np.load(tiny_dataset / item["sequence"] / "geometry.npz") as g:
        tri, bary, faces = g["dense_landmarks_triangle"], g["dense_landmarks_barycentric"], g["triangles"]
    assert tri.shape == (32,) and bary.shape == (32, 3)
    for k, shape in (("dense_landmarks_2d", (32, 2)), ("dense_landmarks_3d_world", (32, 3)),
                     ("dense_landmarks_3d_camera", (32, 3)), ("dense_landmarks_visible", (32,)),
                     ("dense_landmarks_in_frame", (32,)), ("dense_landmarks_occluded_by", (32,))):
        assert tuple(item[k].shape) == shape, k
    v = item["vertices"].double().numpy()
    rig_space = np.einsum("nk,nkc->nc", bary, v[faces[tri]])
    T = item["rig_to_world"].numpy()
    world = rig_space @ T[:3, :3].T + T[:3, 3]
    assert np.abs(world - item["dense_landmarks_3d_world"].numpy()).max() < 1e-6
    uv = _project(item["dense_landmarks_3d_world"], item["K"], item["extrinsics"])
    assert np.abs(uv - item["dense_landmarks_2d"].numpy()).max() < 1e-2
    assert bool(item["dense_landmarks_visible"].any()) and not bool(item["dense_landmarks_visible"].all())


@pytest.fixture(scope="module")
def small_dataset(tmp_path_factory, perf_dir):
    """One 32 x 40 sequence of the regression recipe: a second image size."""
    tmp = tmp_path_factory.mktemp("small")
    recipe = regression_recipe(tmp, perf_dir, name="small", sequences=1,
                               render={"width": 32, "height": 40, "spp": 1, "denoise": False})
    assert main(["run", str(recipe), "--out", str(tmp / "out"), "--no-progress"]) == 0
    return tmp / "out" / "small"


def test_collate_batches_mixed_image_sizes(tiny_dataset, small_dataset):
    big, small = (FaceDataset(d, passes=("rgb", "depth", "seg"), exr=("depth",)) for d in (tiny_dataset, small_dataset))
    batch_items = [big[0], small[0], big[1]]
    with pytest.raises(RuntimeError):
        default_collate(batch_items)  # what a DataLoader does without our collate
    both = ConcatDataset([big, small])
    loader = DataLoader(both, batch_size=len(both), collate_fn=collate)
    batch = next(iter(loader))
    n = len(both)
    assert batch["rgb"].shape == (n, 3, 48, 48) and batch["seg"].shape == (n, 48, 48)
    assert batch["image_size"][len(big):].tolist() == [[32, 40]] * len(small)
    s = small[0]
    first_small = batch["rgb"][len(big)]
    assert torch.equal(first_small[:, :40, :32], s["rgb"]) and float(first_small[:, 40:, :].abs().max()) == 0
    assert torch.equal(batch["exr_depth"][len(big)][:40, :32], s["exr_depth"])
    assert float(batch["seg"][len(big)][:, 32:].abs().max()) == 0
    assert torch.equal(batch["landmarks_2d"][len(big)], s["landmarks_2d"])  # pixel labels unchanged
    same = collate([big[0], big[1]])
    assert torch.equal(same["rgb"], default_collate([big[0], big[1]])["rgb"])


def test_window_longer_than_every_sequence_is_an_error(tiny_dataset):
    longest = max(r["n_frames"] for r in DatasetLayout(tiny_dataset).read_manifest())
    assert len(FaceDataset(tiny_dataset, window=longest, passes=())) == 3
    with pytest.raises(InputError, match=f"window {longest + 1} is longer than every sequence"):
        FaceDataset(tiny_dataset, window=longest + 1)
    with pytest.raises(InputError, match="cam7"):
        FaceDataset(tiny_dataset, cameras=["cam7"])
    with pytest.raises(InputError, match="exr passes"):
        FaceDataset(tiny_dataset, exr=("albedo",))
