"""Golden images: both real rigs under three templates, 64 px, 36 spp (multijitter), a real Live Link frame.

Tolerance (stated): after a 4x4 box filter, the 8-bit sRGB image may differ from the reference by
a mean of 2 levels and at most 30 levels at any filtered pixel. Sized for independent noise (another
seed, variant or CPU): renders at other seeds differ from each other by means of 0.4-1.0 levels
and maxima of 4-17 (measured over the six cases), while 0.3 EV more light fails (tested);
the exact segmentation may differ on at most 0.5 % of pixels.
``AUGMENT_UPDATE_GOLDEN=1`` rewrites the references; on failure the actual images are written to a
temporary folder named in the message.
"""

from __future__ import annotations

import dataclasses
import os
import tempfile
from pathlib import Path

import numpy as np
import pytest

from augment.io.files import read_image, read_json, write_json, write_png
from augment.run.scene_build import scene_renderer
from augment.rig.compat import compatibility_problem, rig_signature
from augment.scene.templates import load_scene

GOLDEN = Path(__file__).resolve().parents[1] / "golden"
TEMPLATES = ("studio", "outdoor", "hdri")
MEAN_TOL, MAX_TOL, SEG_TOL = 2.0, 30.0, 0.005


def _small(name: str):
    sc = load_scene(name)
    cams = tuple(dataclasses.replace(c, width=64, height=64) for c in sc.cameras[:1])
    return dataclasses.replace(sc, cameras=cams, spp=36, seed=11, denoise=False)  # test the renderer, not OIDN


def _box4(img: np.ndarray) -> np.ndarray:
    h, w = img.shape[0] // 4 * 4, img.shape[1] // 4 * 4
    x = img[:h, :w].astype(np.float64)
    return x.reshape(h // 4, 4, w // 4, 4, -1).mean(axis=(1, 3))


@pytest.fixture(scope="module")
def builtin_weights(perf_dir, render_builtin, talking_frames, apfel_take):
    from augment.perf.livelink import import_take

    take = import_take(perf_dir / "livelinkface-alexdjulin" / "apfel.csv", render_builtin, 30.0)
    f = int(np.argmax(apfel_take.weights[:, apfel_take.names.index("jawOpen")]))
    return take.weights[f]


@pytest.mark.parametrize("template", TEMPLATES)
@pytest.mark.parametrize("rig_name", ("ict", "builtin"))
def test_golden_render(rig_name, template, request, talking_frames):
    rig = request.getfixturevalue("render_ict" if rig_name == "ict" else "render_builtin")
    weights = talking_frames[1] if rig_name == "ict" else request.getfixturevalue("builtin_weights")
    view = scene_renderer(rig, _small(template)).render_frame(rig.evaluate(None, weights))["cam0"]
    stem = GOLDEN / f"render_{rig_name}_{template}"
    rgb_path, seg_path, meta_path = stem.with_suffix(".png"), Path(f"{stem}_seg.png"), stem.with_suffix(".json")
    if os.environ.get("AUGMENT_UPDATE_GOLDEN") == "1" or not rgb_path.exists():
        if os.environ.get("AUGMENT_UPDATE_GOLDEN") != "1":
            pytest.fail(f"no golden image {rgb_path}; run with AUGMENT_UPDATE_GOLDEN=1 to create it")
        write_png(rgb_path, view["rgb8"])
        write_png(seg_path, view["seg"])
        write_json(meta_path, {"spp": 36, "size": 64})
        write_json(GOLDEN / f"rig_{rig_name}.json", rig_signature(rig))
        return
    # the rig check of rig.compat: last-bit differences of another CPU pass, a changed head does not
    problem = compatibility_problem(read_json(GOLDEN / f"rig_{rig_name}.json"), rig)
    if problem is not None:
        pytest.fail(f"the {rig_name} rig changed since {rgb_path.name} was made ({problem}); look at a new render "
                    f"and rerun with AUGMENT_UPDATE_GOLDEN=1")
    ref_rgb, _ = read_image(rgb_path)
    ref_seg, _ = read_image(seg_path)
    diff = np.abs(_box4(view["rgb8"]) - _box4(ref_rgb))
    seg_bad = float((view["seg"] != ref_seg[..., 0]).mean())
    if diff.mean() > MEAN_TOL or diff.max() > MAX_TOL or seg_bad > SEG_TOL:
        dump = Path(tempfile.mkdtemp(prefix=f"golden_{rig_name}_{template}_"))
        write_png(dump / "actual.png", view["rgb8"])
        write_png(dump / "actual_seg.png", view["seg"])
        pytest.fail(f"{rig_name}/{template}: filtered mean diff {diff.mean():.2f} (tol {MEAN_TOL}), max {diff.max():.1f} "
                    f"(tol {MAX_TOL}), seg mismatch {seg_bad:.4f} (tol {SEG_TOL}); actual images in {dump}")
    # the render is a face, not an empty frame: the reference is meaningful
    assert (view["seg"] > 0).mean() > 0.2 and view["rgb8"].std() > 10


def test_golden_tolerance_catches_a_small_lighting_change(render_ict, talking_frames):
    """The tolerance is not so loose that a real change passes: 0.3 EV more light on every lamp."""
    sc = _small("studio")
    brighter = dataclasses.replace(sc, lights=tuple(dataclasses.replace(x, ev=x.ev + 0.3) for x in sc.lights))
    view = scene_renderer(render_ict, brighter).render_frame(render_ict.evaluate(None, talking_frames[1]))["cam0"]
    ref, _ = read_image(GOLDEN / "render_ict_studio.png")
    assert np.abs(_box4(view["rgb8"]) - _box4(ref)).mean() > 2 * MEAN_TOL
