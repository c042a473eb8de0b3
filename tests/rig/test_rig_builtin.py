"""The procedural built-in head: sizes, names, determinism, landmarks, shapes, parts, native round trip."""

from __future__ import annotations

import hashlib

import numpy as np
import pytest

from augment.rig.builtin import REGENERATE_TOL_M, builtin_rig, generate_builtin_rig, mirror_map
from augment.rig.compat import compatibility_problem, rig_signature
from augment.rig.io import fingerprint, load_rig, save_rig
from augment.rig.model import PART_ID, PART_NAMES

REQUIRED = (
    ["jawOpen", "eyeBlink_L", "eyeBlink_R", "mouthFunnel", "mouthPucker", "mouthClose"]
    + [f"eyeLook{d}_{s}" for d in ("Up", "Down", "In", "Out") for s in "LR"]
    + [f"{n}_{s}" for n in ("mouthSmile", "mouthFrown", "browInnerUp", "browDown", "browOuterUp", "cheekPuff") for s in "LR"]
)


@pytest.fixture(scope="module")
def rig():
    return builtin_rig()


def _expr(rig, **weights):
    e = np.zeros(rig.n_expressions, np.float32)
    for k, v in weights.items():
        e[rig.expression_index(k)] = v
    return e


def test_sizes_and_names(rig):
    assert 3000 <= rig.n_vertices <= 8000
    assert rig.n_expressions >= 20 and rig.n_identity >= 10
    missing = [n for n in REQUIRED if n not in rig.expression_names]
    assert not missing
    assert rig.metadata["source"] == "augment builtin"
    assert rig.source_units == "m"


def test_proportions_in_metres(rig):
    v = rig.canonical[rig.part_vertices("skin", "lips")]
    lm = rig.canonical[rig.landmarks]
    crown_to_chin = v[:, 1].max() - lm[8, 1]
    assert 0.21 < crown_to_chin < 0.25
    face_width = lm[16, 0] - lm[0, 0]
    assert 0.12 < face_width < 0.16
    head_width = v[:, 0].max() - v[:, 0].min()   # includes the ears
    assert 0.15 < head_width < 0.22
    assert np.abs(rig.canonical.mean(0)).max() < 0.06       # origin near the head centre
    assert lm[30, 2] > 0.09                                  # the face looks down +z


SHIPPED_SHA256 = {  # first 12 hex digits of each array's bytes in augment/assets/builtin_rig.npz
    "canonical": "2dc9fc9c3e42", "identity_basis": "5b2903dc9d3b", "expression_basis": "4d295790bef1",
    "triangles": "26bcbadaa4ff", "triangle_uvs": "10c096e41903", "landmarks": "1558d908f51a",
    "vertex_parts": "643acc422410", "triangle_parts": "f04de903d051",
}


def test_the_head_is_the_shipped_file_on_every_machine(rig):
    for name, want in SHIPPED_SHA256.items():
        got = hashlib.sha256(np.ascontiguousarray(getattr(rig, name)).tobytes()).hexdigest()[:12]
        assert got == want, f"{name}: {got} != {want}"
    assert fingerprint(rig) == "7a96295dad9bfbf1"
    builtin_rig.cache_clear()
    assert fingerprint(builtin_rig()) == fingerprint(rig)


def test_the_generator_remakes_the_shipped_file(rig):
    made = generate_builtin_rig()
    for name in ("canonical", "identity_basis", "expression_basis", "triangle_uvs"):
        np.testing.assert_allclose(getattr(made, name), getattr(rig, name), rtol=0, atol=REGENERATE_TOL_M, err_msg=name)
    for name in ("triangles", "landmarks", "vertex_parts", "triangle_parts", "polygon_offsets", "polygon_vertices"):
        np.testing.assert_array_equal(getattr(made, name), getattr(rig, name), err_msg=name)
    assert made.expression_names == rig.expression_names and made.metadata == rig.metadata
    assert compatibility_problem(rig_signature(rig), made) is None


def test_landmarks_anatomically_ordered(rig):
    lm = rig.canonical[rig.landmarks]
    x, y, z = lm.T
    assert len(set(rig.landmarks.tolist())) == 68
    assert x[36] < x[39] < x[42] < x[45]                     # eye corners, image left to right
    assert np.argmax(z) == 30                               # nose tip sticks out furthest
    assert np.argmin(y) == 8                                # chin lowest
    assert x[0] < -0.05 and x[16] > 0.05 and abs(x[8]) < 0.003
    assert np.all(np.diff(y[:9]) < 0) and np.all(np.diff(y[8:17]) > 0)   # jaw runs down to the chin and up
    # ... and from the right side to the left; at the top, on the face's nearly vertical outline, within 1 mm
    assert np.all(np.diff(x[:9]) > -0.001) and np.all(np.diff(x[8:17]) > -0.001)
    assert np.all(np.diff(x[1:9]) > 0) and np.all(np.diff(x[8:16]) > 0)
    assert np.all(np.diff(x[17:22]) > 0) and np.all(np.diff(x[22:27]) > 0)
    assert np.all(np.diff(y[27:31]) < 0)                   # nose bridge runs down to the tip
    assert np.all(np.diff(x[31:36]) > 0)
    assert y[48] < y[30] and y[57] < y[51] < y[33] < y[30]
    assert y[19] > y[37] > y[41] and y[24] > y[44] > y[46]  # brows over upper lids over lower lids
    assert x[48] < x[51] < x[54] and x[60] < x[62] < x[64]
    assert y[62] > y[66] - 1e-3 and y[51] > y[62] and y[66] > y[57]
    assert np.all(np.isin(rig.vertex_parts[rig.landmarks], [PART_ID["skin"], PART_ID["lips"]]))


def test_jaw_open_drops_chin(rig):
    v = rig.evaluate(None, _expr(rig, jawOpen=1.0))
    drop = rig.canonical[rig.landmarks[8], 1] - v[rig.landmarks[8], 1]
    assert drop > 0.01
    lower_teeth_drop = rig.canonical[:, 1] - v[:, 1]
    teeth = rig.part_vertices("teeth")
    assert lower_teeth_drop[teeth].max() > 0.008 and lower_teeth_drop[teeth].min() < 1e-6   # upper row stays
    gap = v[rig.landmarks[62], 1] - v[rig.landmarks[66], 1]   # inner lips part
    assert gap > 0.012


def test_blink_closes_left_lid_only(rig):
    lm = rig.landmarks
    blink_l = rig.evaluate(None, _expr(rig, eyeBlink_L=1.0))
    # upper lid (43, 44) comes down to the lower lid (47, 46)
    for up, lo in ((43, 47), (44, 46)):
        assert rig.canonical[lm[up], 1] - blink_l[lm[up], 1] > 0.006
        assert abs(blink_l[lm[up], 1] - blink_l[lm[lo], 1]) < 0.0015
    blink_r = rig.evaluate(None, _expr(rig, eyeBlink_R=1.0))
    left_side = rig.canonical[:, 0] > 0.005
    assert np.abs(blink_r[left_side] - rig.canonical[left_side]).max() < 1e-6
    assert rig.canonical[lm[37], 1] - blink_r[lm[37], 1] > 0.006


def test_closed_lid_covers_eyeball(rig):
    v = rig.evaluate(None, _expr(rig, eyeBlink_L=1.0))
    pupil = rig.part_vertices("pupil")
    pupil_l = pupil[rig.canonical[pupil, 0] > 0]
    front = v[pupil_l].mean(0)
    skin = rig.part_vertices("skin")
    near = skin[np.hypot(v[skin, 0] - front[0], v[skin, 1] - front[1]) < 0.002]
    assert v[near, 2].max() > front[2] + 0.0005          # lid skin lies in front of the pupil


def test_eye_look_rotates_eyeball(rig):
    pupil = rig.part_vertices("pupil")
    pupil_l = pupil[rig.canonical[pupil, 0] > 0]
    c0 = rig.canonical[pupil_l].mean(0)
    for name, axis, sign in (("eyeLookUp_L", 1, 1), ("eyeLookDown_L", 1, -1), ("eyeLookIn_L", 0, -1), ("eyeLookOut_L", 0, 1)):
        c = rig.evaluate(None, _expr(rig, **{name: 1.0}))[pupil_l].mean(0)
        assert sign * (c[axis] - c0[axis]) > 0.003, name
    iris = rig.part_vertices("sclera", "iris", "pupil")
    d = rig.expression_basis[rig.expression_index("eyeLookOut_R")]
    assert np.abs(d[iris][rig.canonical[iris, 0] > 0]).max() == 0.0   # the other eye does not move
    assert d[iris][rig.canonical[iris, 0] < 0, 0].min() < -0.003         # right eye looks to -x


@pytest.mark.parametrize("left", ["mouthSmile_L", "eyeBlink_L", "browOuterUp_L", "cheekPuff_L", "eyeLookIn_L", "jawLeft"])
def test_left_right_mirror_symmetry(rig, left):
    right = left[:-2] + "_R" if left.endswith("_L") else left.replace("Left", "Right")
    m = mirror_map(rig.canonical.astype(np.float64))
    np.testing.assert_allclose(rig.canonical[m] * [-1, 1, 1], rig.canonical, atol=1e-6)
    dl = rig.expression_basis[rig.expression_index(left)]
    dr = rig.expression_basis[rig.expression_index(right)]
    np.testing.assert_allclose(dl[m] * [-1, 1, 1], dr, atol=1e-6)
    assert np.abs(dl).max() > 0.002


def test_shapes_are_smooth_and_bounded(rig):
    tri = rig.triangles
    for i, name in enumerate(rig.expression_names):
        d = rig.expression_basis[i]
        assert 0.001 < np.abs(d).max() < 0.05, name
        skin = tri[np.isin(rig.triangle_parts, [PART_ID["skin"], PART_ID["lips"]])]
        edge_change = np.linalg.norm(d[skin[:, 0]] - d[skin[:, 1]], axis=1)
        # the jaw stretches the long under-chin edges; elsewhere neighbours move nearly alike
        assert edge_change.max() < (0.035 if name in ("jawOpen", "mouthClose") else 0.012), name


def test_identity_modes_plausible(rig):
    assert rig.identity_basis.shape == (rig.n_identity, rig.n_vertices, 3)
    rest = np.linalg.norm(rig.canonical[rig.triangles[:, 1]] - rig.canonical[rig.triangles[:, 0]], axis=1)
    for k in range(rig.n_identity):
        assert np.abs(rig.identity_basis[k]).max() > 0.001
        for s in (-2.0, 2.0):
            a = np.zeros(rig.n_identity, np.float32)
            a[k] = s
            v = rig.evaluate(a, None)
            e = np.linalg.norm(v[rig.triangles[:, 1]] - v[rig.triangles[:, 0]], axis=1)
            ratio = e[rest > 1e-4] / rest[rest > 1e-4]
            assert ratio.min() > 0.5 and ratio.max() < 2.0, (k, s)


def test_parts_present_and_orientation(rig):
    present = {PART_NAMES[i] for i in np.unique(rig.triangle_parts)}
    for p in ("skin", "lips", "sclera", "iris", "pupil", "teeth", "gums_tongue", "mouth_interior", "eyelashes"):
        assert p in present
    assert set(np.unique(rig.vertex_parts)) <= set(np.unique(rig.triangle_parts))
    v, t = rig.canonical.astype(np.float64), rig.triangles
    n = np.cross(v[t[:, 1]] - v[t[:, 0]], v[t[:, 2]] - v[t[:, 0]])
    cen = v[t].mean(1)
    skin = np.isin(rig.triangle_parts, [PART_ID["skin"], PART_ID["lips"]])
    area = np.linalg.norm(n, axis=1)
    outward = (n * cen).sum(1) > 0
    assert area[skin & outward].sum() / area[skin].sum() > 0.97
    for part in ("sclera", "teeth"):
        sel = rig.triangle_parts == PART_ID[part]
        vol = (np.cross(v[t[sel, 0]], v[t[sel, 1]]) * v[t[sel, 2]]).sum() / 6.0
        assert vol > 0, part
    assert rig.triangle_uvs.shape == (len(t), 3, 2) and np.isfinite(rig.triangle_uvs).all()
    assert rig.polygon_offsets[-1] == len(rig.polygon_vertices)


def test_face_region(rig):
    region = rig.face_region()
    assert 1500 < len(region) < rig.n_vertices
    assert set(rig.landmarks.tolist()) <= set(region.tolist())


def test_native_round_trip(rig, tmp_path):
    path = save_rig(rig, tmp_path / "builtin.npz")
    back = load_rig(path)
    assert back.fingerprint() == rig.fingerprint()
    assert back.expression_names == rig.expression_names
    np.testing.assert_array_equal(back.triangle_parts, rig.triangle_parts)
    assert back.metadata["face_region"] == rig.metadata["face_region"]


def test_lids_stay_outside_eyeball_in_combinations(rig):
    """Eyelid skin never sinks into the eyeball for pairs of eye-area shapes (as real takes mix them)."""
    from itertools import combinations

    from augment.rig.builtin_skin import EYE_CENTRE, EYE_RADIUS, make_grid

    lid_skin = np.arange(make_grid().n_vertices)
    names = ["eyeBlink_L", "eyeLookDown_L", "eyeLookUp_L", "eyeLookOut_L", "eyeSquint_L", "eyeWide_L",
             "browDown_L", "browInnerUp_L", "cheekSquint_L"]
    for a, b in combinations(names, 2):
        for wa, wb in ((1.0, 1.0), (0.5, 1.0), (1.0, 0.5)):
            v = rig.evaluate(None, _expr(rig, **{a: wa, b: wb}))
            gap = np.linalg.norm(v[lid_skin] - EYE_CENTRE, axis=1).min() - EYE_RADIUS
            assert gap > 0.0003, (a, wa, b, wb, gap)


def test_identity_extremes_keep_lids_off_the_eyeball(rig):
    from augment.rig.builtin_skin import EYE_CENTRE, EYE_RADIUS, make_grid

    lid_skin = np.arange(make_grid().n_vertices)
    sclera = rig.part_vertices("sclera", "iris", "pupil")
    left_eye = sclera[rig.canonical[sclera, 0] > 0]
    blink = _expr(rig, eyeBlink_L=1.0)
    for k in range(rig.n_identity):
        for s in (-2.0, 2.0):
            a = np.zeros(rig.n_identity, np.float32)
            a[k] = s
            for e in (None, blink):
                v = rig.evaluate(a, e)
                centre = EYE_CENTRE + (v[left_eye] - rig.canonical[left_eye]).mean(0)   # eyeballs move rigidly
                gap = np.linalg.norm(v[lid_skin] - centre, axis=1).min() - EYE_RADIUS
                assert gap > 0.0005, (rig.metadata["identity_names"][k], s, gap)


def test_torch_and_numpy_agree(rig):
    import torch

    from augment.rig.torch_rig import RigLayer

    rng = np.random.default_rng(0)
    a = rng.standard_normal((2, 1, rig.n_identity)).astype(np.float32)
    e = rng.uniform(0.0, 1.0, (2, 3, rig.n_expressions)).astype(np.float32)
    ref = rig.evaluate(a, e)
    out = RigLayer(rig)(torch.from_numpy(a), torch.from_numpy(e)).numpy()
    assert out.shape == (2, 3, rig.n_vertices, 3)
    np.testing.assert_allclose(out, ref, atol=2e-6)
