"""The iris on real renders of both rigs: texture, colour, the cornea's catchlight and where the
iris centre label lands (close-ups of both eyes, 96 px)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from augment.run.scene_build import scene_renderer
from augment.render.materials import LUMA
from augment.scene.model import Camera, Light, Material, Scene
from augment.scene.templates import load_scene

SIZE = 96
CENTROID_TOL = 0.3
"""Tolerance of the iris centre label against the centroid of the rendered iris (class 4) pixels, in
iris radii (about 2.5 px here): the lids hide the top of the iris, which pulls the centroid down."""
LOOK_TOL = 0.5
"""The same with the eyes turned (about 4 px): the lids and the eye corner hide more of the iris (looking
down 0.8, the upper lid moves the centroid 0.43 radii), so the sequence also checks that the rendered
iris lies inside the labelled disc."""
BLUE = Material(iris_color=(0.20, 0.29, 0.40), iris_collarette=(0.17, 0.21, 0.25))
BROWN = Material(iris_color=(0.105, 0.058, 0.028), iris_collarette=(0.070, 0.036, 0.016))


@pytest.fixture(scope="module", params=["builtin", "ict"])
def rig(request):
    return request.getfixturevalue(f"render_{request.param}")


def _eyes_camera(rig, yaw: float = 0.0, pitch: float = 3.0) -> Camera:
    """A camera framing both eyes (the face centre is the world origin)."""
    lm = rig.canonical[rig.landmarks].astype(np.float64)
    eyes = lm[36:48].mean(axis=0) - lm.mean(axis=0)
    return Camera.orbit(0.2, yaw, pitch, tuple(float(x) for x in eyes), width=SIZE, height=SIZE, fov_deg=22.0)


def _render(rig, scene: Scene, weights: dict[str, float] | None = None, seed: int = 0, rgb: bool = True):
    e = np.zeros(rig.n_expressions, np.float32)
    for name, w in (weights or {}).items():
        e[rig.expression_index(name)] = w
    r = scene_renderer(rig, dataclasses.replace(scene, seed=seed), rng=np.random.default_rng(7))
    return r.render_frame(rig.evaluate(None, e), rgb=rgb)["cam0"]


def _flat(rig, material: Material, seed: int = 0, spp: int = 16):
    """Uniform white light, no denoiser: the iris pixels show the texture."""
    return _render(rig, Scene(cameras=(_eyes_camera(rig),), lights=(Light(kind="constant"),), spp=spp, seed=seed,
                              material=material, denoise=False), seed=seed)


def _iris_pixels(view) -> np.ndarray:
    return view["rgb"][..., :3][view["seg"] == 4]


def test_iris_is_textured_and_its_colour_follows_the_drawn_colour(rig):
    a, b = _flat(rig, BLUE, seed=1), _flat(rig, BLUE, seed=2)
    pa, pb = _iris_pixels(a) @ LUMA, _iris_pixels(b) @ LUMA
    assert len(pa) > 150, len(pa)
    # a fixed pattern: two renders with independent noise agree pixel by pixel (noise alone: r ~ 0)
    assert np.corrcoef(pa, pb)[0, 1] > 0.6, np.corrcoef(pa, pb)[0, 1]
    assert pa.std() > 0.25 * pa.mean(), (pa.std(), pa.mean())
    brown = _flat(rig, BROWN, seed=1)
    chroma = {}
    for name, view in (("blue", a), ("brown", brown)):
        m = _iris_pixels(view).mean(axis=0)
        chroma[name] = m / m.sum()
    want = {n: np.asarray(c.iris_color) / sum(c.iris_color) for n, c in (("blue", BLUE), ("brown", BROWN))}
    for name in chroma:  # nearer its own drawn colour than the other one, channels in the same order
        other = "brown" if name == "blue" else "blue"
        assert np.abs(chroma[name] - want[name]).sum() < 0.5 * np.abs(chroma[name] - want[other]).sum(), chroma
        assert (np.argsort(chroma[name]) == np.argsort(want[name])).all(), (name, chroma[name])


def test_cornea_catchlight_under_the_studio_template(rig):
    sc = dataclasses.replace(load_scene("studio"), cameras=(_eyes_camera(rig),), spp=64, denoise=False)
    v = _render(rig, sc)
    lum = v["rgb"][..., :3] @ LUMA
    half = int(round(v["iris_center_2d"][:, 0].mean()))
    for eye, cols in ((0, slice(0, half)), (1, slice(half, SIZE))):
        iris = lum[:, cols][v["seg"][:, cols] == 4]
        # a bright spot: the brightest iris pixel far above the iris's median (the pupil counts too)
        assert iris.max() > 4.0 * np.median(iris), (eye, iris.max(), np.median(iris))


def test_iris_render_is_deterministic_for_a_seed(render_builtin):
    a, b = _flat(render_builtin, BLUE, seed=3, spp=4), _flat(render_builtin, BLUE, seed=3, spp=4)
    assert np.array_equal(a["rgb"], b["rgb"])


def _centroid_errors(view) -> tuple[np.ndarray, np.ndarray]:
    """Per eye: distance (iris radii) from the iris centre label to the centroid of the class-4 pixels
    about it, and the share of those pixels inside 1.2 labelled radii ((2,), (2,))."""
    seg, centre, radius = view["seg"], view["iris_center_2d"], view["iris_radius_2d"]
    ys, xs = np.nonzero(seg == 4)
    err, inside = [], []
    half = centre[:, 0].mean()
    for e in range(2):
        mine = (xs + 0.5 < half) if centre[e, 0] < half else (xs + 0.5 >= half)
        d = np.hypot(xs[mine] + 0.5 - centre[e, 0], ys[mine] + 0.5 - centre[e, 1])
        c = np.array([xs[mine].mean() + 0.5, ys[mine].mean() + 0.5])
        err.append(np.linalg.norm(c - centre[e]) / radius[e])
        inside.append(float((d < 1.2 * radius[e]).mean()))
    return np.array(err), np.array(inside)


@pytest.mark.parametrize("yaw", [0.0, 25.0])
def test_iris_centre_label_lands_on_the_rendered_iris(rig, yaw):
    sc = Scene(cameras=(_eyes_camera(rig, yaw=yaw),), lights=(Light(kind="constant"),), spp=1)
    err, inside = _centroid_errors(_render(rig, sc, rgb=False))
    assert (err < CENTROID_TOL).all() and (inside > 0.95).all(), (err, inside)


def test_iris_centre_label_follows_eye_look_on_the_builtin_head(render_builtin):
    """A short gaze sequence (eyeLook weights) on the built-in head: the label stays on the iris."""
    sc = Scene(cameras=(_eyes_camera(render_builtin),), lights=(Light(kind="constant"),), spp=1)
    frames = [{}, {"eyeLookOut_L": 1.0, "eyeLookIn_R": 1.0}, {"eyeLookUp_L": 0.7, "eyeLookUp_R": 0.7},
              {"eyeLookDown_L": 0.8, "eyeLookDown_R": 0.8}, {"eyeLookIn_L": 0.6, "eyeLookOut_R": 0.6}]
    centres = []
    for w in frames:
        v = _render(render_builtin, sc, w, rgb=False)
        err, inside = _centroid_errors(v)
        assert (err < LOOK_TOL).all() and (inside > 0.95).all(), (w, err, inside)
        centres.append(v["iris_center_2d"])
    assert np.ptp(np.array(centres)[:, :, 0], axis=0).min() > 2.0  # the irises did move in the image


def _iris_centroids(view) -> np.ndarray:
    """(2, 2) centroid of the rendered iris (class 4) pixels on each eye's side, in the label's eye order."""
    seg, centre = view["seg"], view["iris_center_2d"]
    ys, xs = np.nonzero(seg == 4)
    half = centre[:, 0].mean()
    out = []
    for e in range(2):
        mine = (xs + 0.5 < half) if centre[e, 0] < half else (xs + 0.5 >= half)
        out.append([xs[mine].mean() + 0.5, ys[mine].mean() + 0.5])
    return np.array(out)


def test_ict_eyes_turned_by_eye_look_move_the_rendered_iris_and_its_label(render_ict):
    """ICT's eyeLook shapes move only the lids; ``rig.eye_rotation`` turns the eyeballs. On renders the
    iris moves the way each look says (the subject's left is the image's right, up is up), by more than
    2 px, and the label stays on the rendered iris within the tolerance of the built-in head's test."""
    from augment.rig.eye_rotation import turn_eyes

    rig = render_ict
    sc = Scene(cameras=(_eyes_camera(rig),), lights=(Light(kind="constant"),), spp=1)
    looks = [({}, (0, 0)), ({"eyeLookOut_L": 1.0, "eyeLookIn_R": 1.0}, (1, 0)),
             ({"eyeLookIn_L": 0.6, "eyeLookOut_R": 0.6}, (-1, 0)),
             ({"eyeLookUp_L": 0.7, "eyeLookUp_R": 0.7}, (0, -1)), ({"eyeLookDown_L": 0.8, "eyeLookDown_R": 0.8}, (0, 1))]
    w = np.zeros((len(looks), rig.n_expressions), np.float32)
    for t, (look, _) in enumerate(looks):
        for name, value in look.items():
            w[t, rig.expression_index(name)] = value
    meshes, _ = turn_eyes(rig, rig.evaluate(None, w), w, "test")
    r = scene_renderer(rig, sc, rng=np.random.default_rng(7))
    labels, rendered = [], []
    for t, (look, _) in enumerate(looks):
        v = r.render_frame(meshes[t], rgb=False)["cam0"]
        err, inside = _centroid_errors(v)
        assert (err < LOOK_TOL).all() and (inside > 0.95).all(), (look, err, inside)
        labels.append(v["iris_center_2d"])
        rendered.append(_iris_centroids(v))
    for t, (look, (dx, dy)) in enumerate(looks[1:], start=1):
        for name, track in (("label", labels), ("render", rendered)):
            move = track[t] - track[0]  # (2 eyes, 2)
            axis, sign = (0, dx) if dx else (1, dy)
            assert (sign * move[:, axis] > 2.0).all(), (look, name, move)
