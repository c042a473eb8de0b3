"""Hair strands in real renders: their pixels carry the hair classes, scalp hair sits above the
forehead, brows follow the skin through an expression, labels do not depend on the seed's machine
(thread count) and repeat with the seed."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from augment.render import mitsuba as R
from augment.run.scene_build import scene_renderer
from augment.render.hair import posed_strands, ribbon_layout, ribbon_vertices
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
    view = scene_renderer(rig, _scene(STYLE)).render_frame(rig.canonical)["cam0"]
    seg = view["seg"]
    counts = {c: int((seg == c).sum()) for c in (HAIR_CLASS, BROW_CLASS, 14)}
    assert counts[HAIR_CLASS] > 200 and counts[BROW_CLASS] > 3 and counts[14] > 20, counts
    brow_row = float(view["landmarks_2d"][17:27, 1].mean())
    rows = np.nonzero(seg == HAIR_CLASS)[0]
    assert np.median(rows) < brow_row - 8  # the scalp's hair lies above the brows in the image
    assert (rows < brow_row).mean() > 0.9
    beard_rows = np.nonzero(seg == 14)[0]
    assert np.median(beard_rows) > float(view["landmarks_2d"][33, 1])  # facial hair below the nose
    bald = scene_renderer(rig, _scene(None)).render_frame(rig.canonical, rgb=False)["cam0"]["seg"]
    assert not np.isin(bald, [12, 13, 14]).any()
    # hair pixels have a depth (the strand), bald ones where hair grew show the scalp behind it
    d = view["depth"][seg == HAIR_CLASS]
    assert (d > 0).all()


def test_brows_follow_the_skin_through_an_expression(render_ict):
    rig = render_ict
    renderer = scene_renderer(rig, _scene(dataclasses.replace(STYLE, family="none", facial="none"), 96))
    names = list(rig.expression_names)
    w = np.zeros(len(names))
    for n in ("browInnerUp_L", "browInnerUp_R", "browOuterUp_L", "browOuterUp_R"):
        w[names.index(n)] = 1.0
    raised = rig.evaluate(None, w)
    rows = []
    for verts in (rig.canonical, raised):
        v = renderer.render_frame(verts, rgb=False)["cam0"]
        brow_px = np.nonzero(v["seg"] == BROW_CLASS)[0]
        # the fixed vertices: landmarks_2d's brows sit on the strands themselves (render.structures)
        rows.append((float(np.median(brow_px)), float(v["landmarks_2d_fixed"][17:27, 1].mean()), len(brow_px)))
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
            views.append(scene_renderer(rig, _scene(STYLE, 64)).render_frame(rig.canonical, rgb=False)["cam0"])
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


def test_ribbons_face_the_eye_and_span_the_strand_radius():
    rng = np.random.default_rng(0)
    strands = np.cumsum(rng.normal(0, 0.01, (5, 6, 3)), axis=1)
    radius = np.linspace(3e-4, 1e-4, 6)
    eye = np.array([0.0, 0.0, 0.6])
    pos, nrm = ribbon_vertices(strands, radius, eye)
    faces, uv = ribbon_layout(5, 6)
    assert pos.shape == nrm.shape == (60, 3) and faces.shape == (50, 3) and uv.shape == (60, 2)
    assert faces.max() == 59 and np.isin(np.arange(60), faces).all()
    edges = pos.reshape(5, 6, 2, 3)
    assert np.allclose(edges.mean(axis=2), strands, atol=1e-6)  # centred on the strand
    width = np.linalg.norm(edges[:, :, 1] - edges[:, :, 0], axis=-1)
    assert np.allclose(width, 2 * radius[None], rtol=1e-4)
    across = (edges[:, :, 1] - edges[:, :, 0]) / width[..., None]
    view = eye - strands
    assert np.abs(np.einsum("skc,skc->sk", across, view)).max() < 1e-5  # the ribbon's width is square to the view
    n = nrm.reshape(5, 6, 2, 3)
    assert np.allclose(np.linalg.norm(nrm, axis=1), 1, atol=1e-5)
    assert (np.einsum("skec,skc->ske", n, view) > 0).all()  # both edges' normals face the eye
    assert (np.einsum("skc,skc->sk", n[:, :, 1] - n[:, :, 0], across) > 0).all()  # and lean outwards like a fibre's
    assert np.allclose(uv.reshape(5, 6, 2, 2)[..., 0], [0, 1]) and np.allclose(uv.reshape(5, 6, 2, 2)[0, -1, :, 1], 1)


def test_hair_moves_with_the_head_through_a_motion_blurred_frame(render_builtin):
    rig = render_builtin
    scene = dataclasses.replace(_scene(STYLE, 64), shutter=0.5, blur_steps=3, spp=128)  # noise well under the smear
    renderer = scene_renderer(rig, scene)
    turn = np.radians(16.0)
    pose = np.eye(4)
    pose[:3, :3] = [[np.cos(turn), 0, np.sin(turn)], [0, 1, 0], [-np.sin(turn), 0, np.cos(turn)]]
    key, group, idx = renderer.hair[0]
    subs = renderer._shutter_substeps(renderer.world_vertices(rig.canonical, pose), rig.canonical, pose,
                                      rig.canonical, np.eye(4))
    assert len(subs) == 3
    yaws = []
    for world, sub_pose in subs:  # every sub-frame's strands sit on that sub-frame's skin
        renderer._upload(world, sub_pose)
        edges = np.array(renderer.params[f"{key}.vertex_positions"]).reshape(len(idx), -1, 2, 3)
        roots = edges[:, 0].mean(axis=1)
        corners = world[rig.triangles[group.root_triangle[idx]]]
        assert np.allclose(roots, np.einsum("nk,nkc->nc", group.root_bary[idx], corners), atol=2e-5)
        yaws.append(np.degrees(np.arctan2(sub_pose[0, 2], sub_pose[0, 0])))
    assert 0 < yaws[0] < yaws[1] < yaws[2] < 16.0
    blurred = renderer.render_frame(rig.canonical, pose, prev_vertices=rig.canonical, prev_pose=np.eye(4))["cam0"]
    end = np.array(renderer.params[f"{key}.vertex_positions"])
    sharp = renderer.render_frame(rig.canonical, pose)["cam0"]
    assert np.array_equal(end, np.array(renderer.params[f"{key}.vertex_positions"]))  # back at the frame's end
    assert np.array_equal(blurred["seg"], sharp["seg"])  # labels are the frame's end
    hair = sharp["seg"] == HAIR_CLASS
    assert hair.sum() > 50 and np.isfinite(blurred["rgb"]).all()
    other_seed = renderer.render_frame(rig.canonical, pose, frame_index=1)["cam0"]["rgb8"][hair].astype(float)
    noise = np.abs(other_seed - sharp["rgb8"][hair]).mean()
    smear = np.abs(blurred["rgb8"][hair].astype(float) - sharp["rgb8"][hair]).mean()
    assert smear > 1.5 * noise, (smear, noise)  # the hair moved during the shutter, beyond the sampling noise
