"""Eyeball rotation from the eyeLook weights (``rig.eye_rotation``) on the real ICT geometry: which rigs
need it, the angle each shape turns the gaze by and in which direction, rigidity, and that nothing but
the turned eyeball moves."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from augment.render.landmarks_eyes import eye_rings, limbus_frame
from augment.rig import eye_rotation as E
from augment.rig.builtin import builtin_rig

GAZE_TOL_DEG = 0.05
"""The limbus normal of the float32 mesh against the exact rotation (the ring is 7.5 mm across)."""


@pytest.fixture(scope="module")
def ict(ict_env):
    from augment.rig.resolve import resolve_rig

    return resolve_rig("ict")


def _posed(rig, looks: list[dict[str, float]], seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """((T, E) weights, (T, V, 3) meshes of a random identity) for one weight dict per frame."""
    w = np.zeros((len(looks), rig.n_expressions), np.float32)
    for t, look in enumerate(looks):
        for name, value in look.items():
            w[t, rig.expression_index(name)] = value
    ident = np.random.default_rng(seed).standard_normal(rig.n_identity)
    return w, rig.evaluate(ident[None], w)


def _gaze(rig, vertices: np.ndarray) -> np.ndarray:
    """(2, 3) gaze of the (V, 3) mesh, eye 0 = the subject's left (the module's order)."""
    rings = eye_rings(rig)  # its order: 0 = right eye, 1 = left eye
    return np.stack([limbus_frame(rings, vertices.astype(np.float64), e)[1] for e in (1, 0)])


def _azimuth_elevation(g: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Degrees about +y (towards +x) and about x (towards +y) of (..., 3) directions."""
    return np.degrees(np.arctan2(g[..., 0], g[..., 2])), np.degrees(np.arctan2(g[..., 1], g[..., 2]))


def test_ict_needs_it_and_the_builtin_head_does_not(ict):
    assert E.needs_eye_rotation(ict)
    assert not E.needs_eye_rotation(builtin_rig())  # its eyeLook shapes turn the eyeballs themselves
    stated = dataclasses.replace(ict, metadata={**ict.metadata, E.METADATA_KEY: True})
    assert not E.needs_eye_rotation(stated)
    left, right = E.eye_vertices(ict)
    assert len(left) == len(right) == 1570  # ICT's eyeball ranges: sclera (with the cornea), iris, pupil
    assert np.array_equal(np.sort(left), np.arange(21451, 23021))
    assert np.array_equal(np.sort(right), np.arange(23021, 24591))


@pytest.mark.parametrize("shape, eye, d_azimuth, d_elevation", [
    ("eyeLookOut_L", 0, 1.0, 0.0), ("eyeLookIn_L", 0, -1.0, 0.0), ("eyeLookOut_R", 1, -1.0, 0.0),
    ("eyeLookIn_R", 1, 1.0, 0.0), ("eyeLookUp_L", 0, 0.0, 1.0), ("eyeLookDown_R", 1, 0.0, -1.0)])
def test_one_eye_look_turns_that_gaze_by_the_stated_angle(ict, shape, eye, d_azimuth, d_elevation):
    """Out turns the left eye towards +x (the subject's left) and the right eye towards −x, up turns it up;
    by ``YAW_PER_UNIT`` and ``PITCH_PER_UNIT`` radians; the other eye and every other vertex keep their bits."""
    w, v = _posed(ict, [{}, {shape: 1.0}])
    out, record = E.turn_eyes(ict, v, w, "test")
    assert record["applied"] and record["yaw_rad_per_unit"] == E.YAW_PER_UNIT
    az0, el0 = _azimuth_elevation(_gaze(ict, v[1]))  # ICT's shapes leave the gaze where it was
    az1, el1 = _azimuth_elevation(_gaze(ict, out[1]))
    want_az, want_el = np.degrees(E.YAW_PER_UNIT) * d_azimuth, np.degrees(E.PITCH_PER_UNIT) * d_elevation
    if d_azimuth:  # a turn about y changes the angle about y (x over z) by exactly the yaw
        assert az1[eye] - az0[eye] == pytest.approx(want_az, abs=GAZE_TOL_DEG)
        assert el1[eye] * el0[eye] > 0  # and leaves the gaze on the same side of the horizontal
    else:  # a turn about x changes the angle about x (y over z) by exactly the pitch
        assert el1[eye] - el0[eye] == pytest.approx(want_el, abs=GAZE_TOL_DEG)
    moved = np.zeros(ict.n_vertices, bool)
    moved[E.eye_vertices(ict)[eye]] = True
    assert np.array_equal(out[:, ~moved], v[:, ~moved])  # the other eye, the lids, the face: same bits
    assert np.array_equal(out[0], v[0])  # no weight, no turn
    assert np.abs(out[1, moved] - v[1, moved]).max() > 5e-3  # the front of the ball moved millimetres


def test_the_eyeball_turns_rigidly_about_its_centre(ict):
    w, v = _posed(ict, [{"eyeLookOut_L": 0.8, "eyeLookUp_L": 0.6, "eyeLookIn_R": 0.8, "eyeLookUp_R": 0.6}], seed=3)
    out, _ = E.turn_eyes(ict, v, w, "test")
    for idx in E.eye_vertices(ict):
        a, b = v[0, idx].astype(np.float64), out[0, idx].astype(np.float64)
        da = np.linalg.norm(a[:, None] - a[None], axis=-1)
        db = np.linalg.norm(b[:, None] - b[None], axis=-1)
        assert np.abs(da - db).max() < 1e-6
    # the pivot is the ball's centre: on the eye's axis, about a ball radius behind the iris
    pivots = E.eye_pivots(ict)
    for e, side in enumerate(("left", "right")):
        centre = E.sphere_centres(ict.canonical[None, pivots.back[e]])[0]
        info = ict.metadata["eyes"][side]
        rel = np.asarray(info["centre"]) - centre
        depth = rel @ np.asarray(info["axis"])
        assert 0.012 < depth < 0.018, depth
        assert np.linalg.norm(rel - depth * np.asarray(info["axis"])) < 1e-3
        r = np.linalg.norm(ict.canonical[pivots.back[e]] - centre, axis=1)
        assert np.abs(r - r.mean()).max() < 1e-3  # the back of the shell is a sphere about it


def test_sphere_fit_on_a_known_sphere():
    rng = np.random.default_rng(1)
    d = rng.normal(size=(2, 300, 3))
    d[..., 2] = -np.abs(d[..., 2])  # a back half only, as the fit sees it
    centres = np.array([[0.03, 0.036, 0.078], [-0.031, 0.03, 0.08]])
    pts = centres[:, None] + 0.0154 * d / np.linalg.norm(d, axis=-1, keepdims=True)
    assert np.abs(E.sphere_centres(pts) - centres).max() < 1e-12


def test_eye_rotations_are_rotations_with_the_stated_directions():
    yaw, pitch = np.array([0.0, 0.6, -0.3, 0.2]), np.array([0.0, 0.0, 0.5, -0.4])
    r = E.eye_rotations(yaw, pitch)
    assert np.abs(np.einsum("tij,tkj->tik", r, r) - np.eye(3)).max() < 1e-15
    assert np.allclose(np.linalg.det(r), 1.0, atol=1e-15)
    gaze = r[:, :, 2]  # the rest gaze +z
    want = np.stack([np.sin(yaw) * np.cos(pitch), np.sin(pitch), np.cos(yaw) * np.cos(pitch)], axis=1)
    assert np.abs(gaze - want).max() < 1e-15


def test_a_rig_whose_eye_looks_leave_the_eyes_still_is_detected_and_turned():
    """The built-in head with its eyeLook shapes' eyeball deltas removed (an OBJ-folder rig made like
    ICT's): detected from the shapes alone, and turned by the stated yaw without the ICT archive."""
    rig = builtin_rig()
    basis = rig.expression_basis.copy()
    eyes = np.concatenate(E.eye_vertices(rig))
    looks = [i for i, n in enumerate(rig.expression_names) if n.startswith("eyeLook")]
    basis[np.ix_(looks, eyes)] = 0.0
    still = dataclasses.replace(rig, expression_basis=basis)
    assert E.needs_eye_rotation(still) and not E.needs_eye_rotation(rig)
    w, v = _posed(still, [{"eyeLookOut_R": 1.0}])
    out, _ = E.turn_eyes(still, v, w, "test")
    az0, _ = _azimuth_elevation(_gaze(still, v[0]))
    az1, _ = _azimuth_elevation(_gaze(still, out[0]))
    assert az1[1] - az0[1] == pytest.approx(-np.degrees(E.YAW_PER_UNIT), abs=GAZE_TOL_DEG)
    assert az1[0] == az0[0]
