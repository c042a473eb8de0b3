"""Mesh sequences → blend weights on the real ICT rig with weights from a real Live Link take."""

from __future__ import annotations

import json

import numpy as np
import pytest
import scipy.optimize
import scipy.sparse

from augment.cli import main
from augment.errors import InputError
from augment.perf import boxqp
from augment.perf.fit import build_blendshapes_from_extremes, fit_weights, solve_weights
from augment.perf.livelink import import_take
from augment.perf.performance import load_performances


@pytest.fixture(scope="module")
def apfel(perf_dir, ict_rig):
    return import_take(perf_dir / "livelinkface-alexdjulin" / "apfel.csv", ict_rig, fps=30.0)


@pytest.fixture(scope="module")
def actor(ict_rig, apfel):
    """60 frames of apfel (a stretch of speech) on a random ICT identity drawn from the prior."""
    rng = np.random.default_rng(2024)
    identity = rng.standard_normal(ict_rig.n_identity).astype(np.float32)
    weights = apfel.weights[600:660]
    return identity, weights, ict_rig.evaluate(identity, weights)  # (60, 26719, 3) metres


def _rmse(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.sqrt(np.mean((a.astype(np.float64) - b) ** 2)))


def test_fit_recovers_real_take_known_identity(ict_rig, actor):
    identity, weights, vertices = actor
    assert weights.max() > 0.5 and np.count_nonzero(weights == 0) > 0  # real motion, with weights on bounds
    fitted, report = fit_weights(ict_rig, vertices, identity=identity)
    assert fitted.shape == weights.shape
    assert _rmse(fitted, weights) < 0.02
    assert report.max_error_mm < 0.1 and report.mean_error_mm < 0.01
    assert fitted.min() >= 0.0 and fitted.max() <= 1.0
    assert report.solver["fallback_frames"] == 0 and report.solver["kkt_violation"] < 1e-8
    assert report.condition_number > 1e3  # eyeLookIn/Out and jawLeft/Right are nearly collinear


def test_fit_identity_from_neutral_frame(ict_rig, actor):
    identity, weights, vertices = actor
    neutral = ict_rig.evaluate(identity, None)[None]
    fitted, report = fit_weights(ict_rig, np.concatenate([neutral, vertices]), neutral_frame=0)
    assert np.abs(report.identity_weights - identity).max() < 1e-3
    assert report.identity_error_mm < 0.01
    assert _rmse(fitted[1:], weights) < 0.02 and report.max_error_mm < 0.1
    assert np.abs(fitted[0]).max() < 1e-3


def test_fit_without_identity_is_far_off(ict_rig, actor):
    _, _, vertices = actor
    _, report = fit_weights(ict_rig, vertices[:5])
    assert report.mean_error_mm > 0.5  # the identity is not something expressions can absorb


def test_noisy_scans_and_smoothing(ict_rig, actor):
    identity, weights, vertices = actor
    rng = np.random.default_rng(5)
    noisy = vertices + rng.normal(0.0, 3e-4, vertices.shape).astype(np.float32)  # 0.3 mm per coordinate
    raw, rep_raw = fit_weights(ict_rig, noisy, identity=identity)
    smooth, rep_smooth = fit_weights(ict_rig, noisy, identity=identity, smooth=0.01)
    assert rep_smooth.solver["coupled"]["kkt_violation"] < 1e-8
    roughness = lambda w: float(np.abs(np.diff(w.astype(np.float64), 2, axis=0)).mean())  # noqa: E731
    assert roughness(smooth) < roughness(raw)
    assert _rmse(raw, weights) < 0.02 and _rmse(smooth, weights) < 0.02
    assert rep_raw.mean_error_mm == pytest.approx(0.3 * np.sqrt(8 / np.pi), rel=0.1)  # noise level, not worse


def test_smoothed_solve_matches_generic_solver(ict_rig, apfel):
    """The coupled box QP equals scipy's bounded least squares on the stacked (data; smoothness) system."""
    names = ["jawOpen", "jawLeft", "jawRight", "mouthClose", "mouthFunnel", "eyeLookIn_L", "eyeLookOut_L",
             "eyeBlink_L", "mouthSmile_L", "browInnerUp_L"]  # with the nearly collinear pairs
    cols = [ict_rig.expression_index(n) for n in names]
    A = ict_rig.expression_basis[cols].reshape(len(cols), -1)[:, ::20].astype(np.float64)
    H = A @ A.T
    truth = apfel.weights[200:212][:, cols].astype(np.float64)
    rng = np.random.default_rng(1)
    targets = truth @ A + rng.normal(0, 5e-4, (12, A.shape[1]))
    smooth = 0.05
    ours, stats = solve_weights(H, targets @ A.T, smooth, (0.0, 1.0))
    lam = smooth * np.diag(H).mean()
    t, e = truth.shape
    D = scipy.sparse.diags([np.ones(t - 2), -2 * np.ones(t - 2), np.ones(t - 2)], [0, 1, 2], shape=(t - 2, t))
    # |A^T e - r|^2 = |L^T e - L^-1 A r|^2 + const with H = L L^T: the same minimiser, far fewer rows
    L = np.linalg.cholesky(H)
    stacked = scipy.sparse.vstack([scipy.sparse.kron(scipy.sparse.identity(t), L.T),
                                   np.sqrt(lam) * scipy.sparse.kron(D, scipy.sparse.identity(e))]).toarray()
    rhs = np.concatenate([np.linalg.solve(L, A @ targets.T).T.ravel(), np.zeros((t - 2) * e)])
    ref = scipy.optimize.lsq_linear(stacked, rhs, bounds=(0, 1), method="bvls", tol=1e-14).x.reshape(t, e)
    assert (ref <= 1e-9).any() and ((ref > 0.01) & (ref < 0.99)).any()  # bounds active and inactive
    np.testing.assert_allclose(ours, ref, atol=1e-6)
    assert not stats["coupled"]["fallback"]


def test_batched_qp_matches_bvls_on_ict_normal_equations(ict_rig):
    A = ict_rig.expression_basis.reshape(ict_rig.n_expressions, -1).astype(np.float64)
    H = A @ A.T
    rng = np.random.default_rng(0)
    B = np.clip(rng.normal(0.2, 0.4, (40, 53)), 0, 1) @ H + rng.normal(0, 0.02, (40, 53))
    x, stats = boxqp.solve_frames(H, B)
    ref = np.stack([boxqp._bvls(H, b, 0.0, 1.0) for b in B])
    np.testing.assert_allclose(x, ref, atol=1e-8)
    assert stats["fallback_frames"] == 0


def test_blendshapes_from_extremes(ict_rig, apfel):
    """An actor without a rig: blend shapes from chosen extreme frames, then the sequence fitted with them."""
    names = ["jawOpen", "mouthSmile_L", "eyeBlink_R", "mouthPucker"]
    cols = [ict_rig.expression_index(n) for n in names]
    identity = np.random.default_rng(9).standard_normal(ict_rig.n_identity).astype(np.float32)
    w = np.zeros((45, ict_rig.n_expressions), np.float32)
    w[5:45, cols] = apfel.weights[900:940][:, cols]  # real curves of those channels
    for k, c in enumerate(cols):  # frames 1..4: each shape at its extreme
        w[1 + k] = 0
        w[1 + k, c] = 1.0
    vertices = ict_rig.evaluate(identity, w)
    basis = build_blendshapes_from_extremes(vertices, {n: 1 + k for k, n in enumerate(names)}, neutral_frame=0)
    assert basis.expression_names == tuple(names) and basis.identity_basis.shape[0] == 0
    fitted, report = fit_weights(basis, vertices)
    np.testing.assert_allclose(fitted, w[:, cols], atol=1e-3)
    assert report.max_error_mm < 0.1
    with pytest.raises(InputError, match="linearly dependent"):
        build_blendshapes_from_extremes(vertices, {"a": 1, "b": 1}, neutral_frame=0)
    with pytest.raises(InputError, match="not in 0..44"):
        build_blendshapes_from_extremes(vertices, {"a": 99})


def test_bad_vertices(ict_rig):
    with pytest.raises(InputError, match=r"vertices must be \(T, 26719, 3\)"):
        fit_weights(ict_rig, np.zeros((3, 100, 3), np.float32))
    bad = np.repeat(ict_rig.canonical[None], 2, axis=0)
    bad[1, 7, 0] = np.nan
    with pytest.raises(InputError, match="NaN"):
        fit_weights(ict_rig, bad)


def test_fit_cli(ict_rig, ict_dir, apfel, tmp_path, capsys, monkeypatch):
    from augment.rig.obj import write_obj

    monkeypatch.setenv("AUGMENT_ICT_PATH", str(ict_dir))
    weights = apfel.weights[300:304]
    frames = tmp_path / "frames"
    for i, v in enumerate(ict_rig.evaluate(None, weights)):  # canonical identity, centimetre OBJs
        write_obj(frames / f"frame_{i:03d}.obj", v, ict_rig, scale=100.0)
    out = tmp_path / "fitted.npz"
    assert main(["fit", str(frames), "--rig", "ict", "--units", "cm", "--out", str(out), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["max_error_mm"] < 0.1 and report["n_frames"] == 4
    (perf,) = load_performances(out)
    assert perf.rig_fingerprint == ict_rig.fingerprint() and _rmse(perf.weights, weights) < 0.02
    extremes = tmp_path / "extremes.json"
    extremes.write_text(json.dumps({"jawOpen": 1, "mouthSmile_L": 2}))
    assert main(["fit", str(frames), "--extremes", str(extremes), "--units", "cm", "--out", str(out),
                 "--rig-out", str(tmp_path / "actor.npz")]) == 0
    capsys.readouterr()
    assert main(["fit", str(frames), "--rig", str(tmp_path / "actor.npz"), "--units", "cm", "--out", str(out),
                 "--json"]) == 0  # the built blend shapes fit the sequence again
    again = json.loads(capsys.readouterr().out)
    assert again["rig"] == "frames" and again["n_frames"] == 4
    (perf,) = load_performances(out)
    assert perf.names == ("jawOpen", "mouthSmile_L")
    np.testing.assert_allclose(perf.weights[:3], [[0, 0], [1, 0], [0, 1]], atol=1e-4)  # frames 0-2 by construction
    assert main(["fit", str(tmp_path / "nothing"), "--rig", "ict", "--out", str(out)]) == 2


def test_fit_cli_npz_with_neutral_frame(ict_rig, ict_dir, actor, tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("AUGMENT_ICT_PATH", str(ict_dir))
    identity, weights, vertices = actor
    seq = tmp_path / "scan.npz"
    np.savez(seq, vertices=np.concatenate([ict_rig.evaluate(identity, None)[None], vertices[:8]]) * 1000.0)
    out = tmp_path / "fitted.npz"
    assert main(["fit", str(seq), "--rig", "ict", "--units", "mm", "--neutral-frame", "0", "--out", str(out),
                 "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["max_error_mm"] < 0.1 and np.abs(np.array(report["identity_weights"]) - identity).max() < 1e-2
    (perf,) = load_performances(out)
    assert _rmse(perf.weights[1:], weights[:8]) < 0.02
    assert main(["fit", str(seq), "--extremes", str(seq), "--neutral-frame", "0", "--out", str(out)]) == 2


def test_mesh_sequence_ply_and_errors(ict_rig, tmp_path):
    import trimesh

    from augment.perf.meshseq import read_mesh_sequence

    frames = tmp_path / "ply"
    frames.mkdir()
    verts = ict_rig.evaluate(None, np.eye(ict_rig.n_expressions, dtype=np.float32)[:3])
    for i, v in enumerate(verts):
        trimesh.Trimesh(v, ict_rig.triangles, process=False).export(frames / f"f{i}.ply")
    seq, tris = read_mesh_sequence(frames, "m", with_triangles=True)
    np.testing.assert_allclose(seq, verts, atol=1e-6)
    np.testing.assert_array_equal(tris, ict_rig.triangles)
    trimesh.Trimesh(verts[0][:100], [[0, 1, 2]], process=False).export(frames / "f9.ply")
    with pytest.raises(InputError, match=r"f9.ply: has 100 vertices, the first frame has 26719"):
        read_mesh_sequence(frames)
    with pytest.raises(InputError, match="no .obj or .ply files"):
        read_mesh_sequence(tmp_path)  # holds only the ply/ folder


def test_mesh_sequence_obj_with_colours_and_polygons(tmp_path):
    from augment.perf.meshseq import read_mesh_sequence

    frames = tmp_path / "obj"
    frames.mkdir()
    for i in range(2):  # a quad and a triangle, vertex colours after the positions, slash-separated corners
        (frames / f"f{i}.obj").write_text("".join(f"v {x + i} {y} 0.5 0.1 0.2 0.3\n" for x, y in
                                                  [(0, 0), (1, 0), (1, 1), (0, 1), (2, 2)])
                                          + "vt 0 0\nf 1/1 2/1 3/1 4/1\nf 3 -2 5\n")
    seq, tris = read_mesh_sequence(frames, "cm", with_triangles=True)
    assert seq.shape == (2, 5, 3) and seq.dtype == np.float32
    np.testing.assert_allclose(seq[1, :, 0], (np.array([0, 1, 1, 0, 2]) + 1) * 0.01, atol=1e-9)
    np.testing.assert_allclose(seq[:, :, 2], 0.005, atol=1e-9)
    np.testing.assert_array_equal(tris, [[0, 1, 2], [0, 2, 3], [2, 3, 4]])
    (frames / "f2.obj").write_text("vt 0 0\n")
    with pytest.raises(InputError, match=r"f2.obj: no vertices"):
        read_mesh_sequence(frames)


def test_fit_with_linearly_dependent_shapes_on_the_builtin_head():
    # The built-in head's eye-look shapes are exact opposites (linearised rotations), so the normal
    # equations are singular; the fit must still reproduce the geometry (weights are then not unique).
    from augment.rig.builtin import builtin_rig

    rig = builtin_rig()
    basis = rig.expression_basis.reshape(rig.n_expressions, -1).astype(np.float64)
    assert np.linalg.svd(basis, compute_uv=False)[-1] < 1e-9  # the premise: a dependent set
    rng = np.random.default_rng(3)
    weights = (rng.random((20, rig.n_expressions)) * 0.5).astype(np.float32)
    meshes = rig.evaluate(None, weights)
    fitted, report = fit_weights(rig, meshes)
    assert fitted.shape == weights.shape and fitted.min() >= 0 and fitted.max() <= 1
    assert np.linalg.norm(rig.evaluate(None, fitted) - meshes, axis=-1).max() < 1e-7  # < 0.1 µm
