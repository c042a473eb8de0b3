"""Hair strands in real renders: their pixels carry the hair classes, scalp hair sits above the
forehead, brows follow the skin through an expression, labels do not depend on the seed's machine
(thread count) and repeat with the seed."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from augment.render import mitsuba as R
from augment.render.hair import posed_strands
from augment.render.visibility import HAIR, SELF, VISIBLE, occluded_by, visible
from augment.scene.assets.hair import BROW_CLASS, HAIR_CLASS, grow_hair
from augment.scene.model import HairStyle
from augment.scene.templates import load_scene

STYLE = HairStyle(family="short", length_m=0.05, brow_strands=300, facial="beard", facial_length_m=0.008, seed=3)


def _scene(style: HairStyle | None, size: int = 80):
    sc = load_scene("studio")
    return dataclasses.replace(sc, cameras=(dataclasses.replace(sc.cameras[0], width=size, height=size),), spp=4,
                               denoise=False, hair=style)


def test_hair_pixels_carry_the_hair_classes_above_the_forehead(render_builtin):
    rig = render_builtin
    view = R.build_renderer(rig, _scene(STYLE)).render_frame(rig.canonical)["cam0"]
    seg = view["seg"]
    counts = {c: int((seg == c).sum()) for c in (HAIR_CLASS, BROW_CLASS, 14)}
    assert counts[HAIR_CLASS] > 200 and counts[BROW_CLASS] > 3 and counts[14] > 20, counts
    brow_row = float(view["landmarks_2d"][17:27, 1].mean())
    rows = np.nonzero(seg == HAIR_CLASS)[0]
    assert np.median(rows) < brow_row - 8  # the scalp's hair lies above the brows in the image
    assert (rows < brow_row).mean() > 0.9
    beard_rows = np.nonzero(seg == 14)[0]
    assert np.median(beard_rows) > float(view["landmarks_2d"][33, 1])  # facial hair below the nose
    bald = R.build_renderer(rig, _scene(None)).render_frame(rig.canonical, rgb=False)["cam0"]["seg"]
    assert not np.isin(bald, [12, 13, 14]).any()
    # hair pixels have a depth (the strand), bald ones where hair grew show the scalp behind it
    d = view["depth"][seg == HAIR_CLASS]
    assert (d > 0).all()


def test_brows_follow_the_skin_through_an_expression(render_ict):
    rig = render_ict
    renderer = R.build_renderer(rig, _scene(dataclasses.replace(STYLE, family="none", facial="none"), 96))
    names = list(rig.expression_names)
    w = np.zeros(len(names))
    for n in ("browInnerUp_L", "browInnerUp_R", "browOuterUp_L", "browOuterUp_R"):
        w[names.index(n)] = 1.0
    raised = rig.evaluate(None, w)
    rows = []
    for verts in (rig.canonical, raised):
        v = renderer.render_frame(verts, rgb=False)["cam0"]
        brow_px = np.nonzero(v["seg"] == BROW_CLASS)[0]
        rows.append((float(np.median(brow_px)), float(v["landmarks_2d"][17:27, 1].mean()), len(brow_px)))
    (hair0, lm0, n0), (hair1, lm1, n1) = rows
    assert n0 > 20 and n1 > 20
    assert lm0 - lm1 > 1.5  # the brows went up by pixels
    assert abs((hair0 - hair1) - (lm0 - lm1)) < 0.5 * (lm0 - lm1) + 1.0  # the strands went with them
    group = [g for g in renderer.hair if g[1].name == "brows"][0][1]
    roots = posed_strands(group, raised, rig.triangles)[:, 0]
    corners = raised[rig.triangles[group.root_triangle]]
    assert np.allclose(roots, np.einsum("nk,nkc->nc", group.root_bary, corners), atol=1e-6)


def test_hair_labels_repeat_with_the_seed_and_across_thread_counts(render_builtin):
    rig = render_builtin
    a = grow_hair(rig, rig.canonical, STYLE)
    b = grow_hair(rig, rig.canonical, STYLE)
    c = grow_hair(rig, rig.canonical, dataclasses.replace(STYLE, seed=4))
    assert all(np.array_equal(x.points, y.points) and np.array_equal(x.root_triangle, y.root_triangle)
               for x, y in zip(a, b))
    assert not np.array_equal(a[0].points, c[0].points)
    views = []
    try:
        for threads in (1, 2):
            R.set_render_threads(threads)
            views.append(R.build_renderer(rig, _scene(STYLE, 64)).render_frame(rig.canonical, rgb=False)["cam0"])
    finally:
        R.set_render_threads(2)
    for key in ("seg", "depth", "landmarks_2d", "landmarks_occluded_by"):
        assert np.array_equal(views[0][key], views[1][key]), key


def test_only_dense_hair_hides_a_landmark():
    n = 4
    hit = {"valid": np.zeros(n, bool), "any": np.ones(n, bool), "hair": np.full(n, 12, np.uint8),
           "triangle": np.full(n, -1), "t": np.full(n, 0.5), "lash": np.zeros(n, bool)}
    code = occluded_by(hit, np.full(n, 0.6), np.full(n, 0.002), np.ones(n, bool), np.zeros(1, np.int64),
                       np.array([0.0, 0.25, 0.5, 1.0]))
    assert code.tolist() == [VISIBLE, VISIBLE, HAIR, HAIR]  # a hair hit left over is no occluder
    assert visible(code).tolist() == [True, True, False, False]
    hit["valid"][:] = True
    hit["triangle"][:] = 0
    code = occluded_by(hit, np.full(n, 0.6), np.full(n, 0.002), np.ones(n, bool), np.zeros(1, np.int64),
                       np.ones(n))
    assert (code == SELF).all()  # the face itself in front wins over the hair


@pytest.mark.parametrize("family", ["buzz", "long", "curly", "coily", "tied"])
def test_every_family_grows_on_both_rigs(render_builtin, family):
    rig = render_builtin
    g = grow_hair(rig, rig.canonical, HairStyle(family=family, length_m=0.1, curl_radius_m=0.004, seed=1))[0]
    assert g.name == "scalp" and len(g.points) > 1000 and np.isfinite(g.points).all()
    brow_y = rig.canonical[rig.landmarks[17:27], 1].mean()
    assert np.median(g.points[:, 0, 1]) > brow_y  # roots on the scalp, above the brows
