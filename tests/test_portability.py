"""The same product on every machine: portable arithmetic, rig compatibility, and datasets that do
not change with the thread count or the CPU's instruction set.

Another CPU is emulated on this one: numpy's SIMD dispatch is switched off down to its baseline
(``NPY_DISABLE_CPU_FEATURES``), OpenBLAS runs its oldest kernels without FMA (``OPENBLAS_CORETYPE``)
and torch its scalar ones (``ATEN_CPU_CAPABILITY=default``). Each of these changed the last bits of
datasets before their math was made portable.
"""

from __future__ import annotations

import json
import math
import os
import platform
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import yaml

from augment import portable as P
from augment.cli import main
from augment.errors import RigMismatchError
from augment.rig.builtin import builtin_rig
from augment.rig.compat import check_compatible, compatibility_problem, rig_signature

REPO = Path(__file__).resolve().parents[1]


def other_cpu_env(threads: int | None = None) -> dict[str, str]:
    """Environment that makes this machine compute like a plainer CPU (and, with ``threads``, with
    that many BLAS threads)."""
    try:
        from numpy._core._multiarray_umath import __cpu_baseline__, __cpu_dispatch__, __cpu_features__
    except ImportError:  # numpy 1.x
        from numpy.core._multiarray_umath import __cpu_baseline__, __cpu_dispatch__, __cpu_features__
    extra = [f for f in __cpu_dispatch__ if __cpu_features__.get(f) and f not in __cpu_baseline__]
    env = {**os.environ, "ATEN_CPU_CAPABILITY": "default", "PYTHONPATH": str(REPO)}
    if extra:
        env["NPY_DISABLE_CPU_FEATURES"] = " ".join(extra)
    if platform.machine() in ("x86_64", "AMD64"):
        env["OPENBLAS_CORETYPE"] = "Prescott"
    if threads is not None:
        env.update(OPENBLAS_NUM_THREADS=str(threads), OMP_NUM_THREADS=str(threads), MKL_NUM_THREADS=str(threads))
    return env


# ---- portable arithmetic ----------------------------------------------------------------------
def test_portable_functions_match_the_libm_within_a_few_ulp():
    x = np.linspace(-40.0, 40.0, 20001)
    for ours, ref in ((P.sin, math.sin), (P.cos, math.cos), (P.atan, math.atan)):
        want = np.array([ref(v) for v in x])
        assert np.max(np.abs(ours(x) - want)) <= 4 * np.spacing(1.0), ours.__name__
    e = np.linspace(-30.0, 30.0, 20001)
    assert np.max(np.abs(P.exp(e) / np.exp(e) - 1)) < 4e-16
    pos = np.exp(np.linspace(-20, 20, 20001))
    assert np.max(np.abs(P.log(pos) - np.log(pos))) < 1e-15
    y, z = np.meshgrid(np.linspace(-2, 2, 41), np.linspace(-2, 2, 41))
    np.testing.assert_allclose(P.atan2(y, z), np.arctan2(y, z), rtol=0, atol=1e-15)
    np.testing.assert_allclose(P.asin(np.linspace(-1, 1, 101)), np.arcsin(np.linspace(-1, 1, 101)), rtol=0, atol=1e-15)


def test_portable_products_and_factor():
    rng = np.random.default_rng(3)
    a, b = rng.normal(size=(6, 4, 3)), rng.normal(size=(3, 5))
    np.testing.assert_allclose(P.matmul(a, b), a @ b, rtol=0, atol=1e-14)
    assert P.matmul(a[0, 0], b).shape == (5,) and P.matmul(a[0], b[:, 0]).shape == (4,)
    w, basis = rng.normal(size=(7, 9)).astype(np.float32), rng.normal(size=(9, 11, 3)).astype(np.float32)
    np.testing.assert_allclose(P.lincomb(w, basis), np.einsum("tk,kvc->tvc", w, basis), rtol=0, atol=1e-5)
    m = rng.normal(size=(8, 5))
    cov = m.T @ m / 8
    low = P.cholesky_psd(cov)
    np.testing.assert_allclose(low @ low.T, cov, rtol=0, atol=1e-12)
    assert np.all(np.triu(low, 1) == 0)
    rank2 = m[:, :2] @ m[:, :2].T  # rank-deficient (8, 8)
    low2 = P.cholesky_psd(rank2)
    np.testing.assert_allclose(low2 @ low2.T, rank2, rtol=0, atol=1e-10)


def test_the_approximate_sine_and_the_power_are_close_to_numpy():
    """``sin_approx`` (for noise over millions of texels) is within 2e-11 of the libm sine over its
    range (1e-6 in float32) and refuses beyond it; ``power`` is within a few ulp of numpy's, with 0 ** e handled."""
    x = np.linspace(-1e5, 1e5, 400001)
    assert np.max(np.abs(P.sin_approx(x) - np.sin(x))) < 2e-11
    single = x[::7].astype(np.float32)
    assert P.sin_approx(single).dtype == np.float32
    assert np.max(np.abs(P.sin_approx(single) - np.sin(single.astype(np.float64)))) < 1e-6
    with pytest.raises(ValueError, match="sin_approx"):
        P.sin_approx(np.array([2e6]))
    base = np.exp(np.linspace(-20, 20, 4001))
    for e in (2.6, -1 / 2.6, 0.5, 3.0):
        assert np.max(np.abs(P.power(base, e) / base**e - 1)) < 1e-13, e
    assert P.power(np.array([0.0]), 2.6)[0] == 0.0 and P.power(np.array([0.0]), -1.0)[0] == np.inf
    with pytest.raises(ValueError, match="power"):
        P.power(np.array([-1.0]), 2.0)


_PORTABLE_PROBE = """
import hashlib, numpy as np
from augment import portable as P
rng = np.random.default_rng(5)
x = rng.uniform(-20, 20, 4096); pos = rng.uniform(1e-3, 1e3, 4096)
a, b = rng.normal(size=(300, 3)), rng.normal(size=(3, 3))
w, basis = rng.normal(size=(5, 60)).astype(np.float32), rng.normal(size=(60, 500, 3)).astype(np.float32)
outs = [P.sin(x), P.cos(x), P.exp(x), P.log(pos), P.atan2(x, x[::-1]), P.matmul(a, b), P.lincomb(w, basis),
        P.cholesky_psd(P.matmul(a.T, a)), P.norm(a), P.mean_axis(a), P.sin_approx(50 * x), P.sin_approx(x.astype(np.float32)),
        P.power(pos, -0.3846)]
print(" ".join(hashlib.sha256(np.ascontiguousarray(o).tobytes()).hexdigest()[:8] for o in outs))
"""


def test_portable_results_are_the_same_bits_on_another_cpu_and_thread_count():
    runs = {name: subprocess.run([sys.executable, "-c", _PORTABLE_PROBE], env=env, capture_output=True, text=True,
                                 check=True).stdout.strip()
            for name, env in (("here", {**os.environ, "PYTHONPATH": str(REPO)}), ("other cpu", other_cpu_env(1)))}
    assert len(set(runs.values())) == 1, runs


_WEIGHT_LAYER_PROBE = """
import hashlib, numpy as np
from augment.rig.builtin import builtin_rig
from augment.run.weight_layer import apply_weight_layer, dynamics_filter
rig = builtin_rig()
rng = np.random.default_rng(3)
t = np.arange(45) / 30.0
w = 0.3 + 0.5 * np.sin(t[:, None] * rng.uniform(1, 9, rig.n_expressions)) + 0.05 * rng.normal(size=(45, rig.n_expressions))
rest = rig.evaluate(None, None)
verts = rig.evaluate(None, w) + rng.normal(scale=2e-4, size=(45, rig.n_vertices, 3)).astype(np.float32)
out = apply_weight_layer(rig, verts, rest, True, dynamics_filter(rig), 30.0)
print(" ".join(hashlib.sha256(np.ascontiguousarray(o).tobytes()).hexdigest()[:8] for o in (out.vertices, out.weights)))
"""


def test_the_weight_layer_is_the_same_bits_on_another_cpu_and_thread_count():
    """``run.weight_layer`` (normal equations, Cholesky, box QP, dynamics filter, mesh update) on
    meshes that leave the box, here, on an emulated plainer CPU, and with two BLAS threads."""
    runs = {name: subprocess.run([sys.executable, "-c", _WEIGHT_LAYER_PROBE], env=env, capture_output=True, text=True,
                                 check=True).stdout.strip()
            for name, env in (("here", {**os.environ, "PYTHONPATH": str(REPO)}), ("other cpu", other_cpu_env(1)),
                              ("two threads", other_cpu_env(2)))}
    assert len(set(runs.values())) == 1, runs


_EYE_ROTATION_PROBE = """
import dataclasses, hashlib, numpy as np
from augment.rig.builtin import builtin_rig
from augment.rig.eye_rotation import eye_vertices, turn_eyes
from augment.run.eye_layer import apply_eye_rotation
rig = builtin_rig()
basis = rig.expression_basis.copy()  # eyeLook shapes that leave the eyes still, as ICT's
looks = [i for i, n in enumerate(rig.expression_names) if n.startswith("eyeLook")]
basis[np.ix_(looks, np.concatenate(eye_vertices(rig)))] = 0.0
rig = dataclasses.replace(rig, expression_basis=basis)
rng = np.random.default_rng(5)
w = rng.uniform(0.0, 1.0, (40, rig.n_expressions))
rest = rig.evaluate(rng.standard_normal(rig.n_identity), None)
verts = rig.evaluate(None, w) + rng.normal(scale=2e-4, size=(40, rig.n_vertices, 3)).astype(np.float32)
given, _ = turn_eyes(rig, verts, w, "probe")
fitted, _ = apply_eye_rotation(rig, verts, rest, None, "probe")
print(" ".join(hashlib.sha256(np.ascontiguousarray(o).tobytes()).hexdigest()[:8] for o in (given, fitted)))
"""


def test_eye_rotation_is_the_same_bits_on_another_cpu_and_thread_count():
    """``rig.eye_rotation`` (sphere fits, rotations) and the eye layer's weight fit, here, on an
    emulated plainer CPU, and with two BLAS threads."""
    runs = {name: subprocess.run([sys.executable, "-c", _EYE_ROTATION_PROBE], env=env, capture_output=True, text=True,
                                 check=True).stdout.strip()
            for name, env in (("here", {**os.environ, "PYTHONPATH": str(REPO)}), ("other cpu", other_cpu_env(1)),
                              ("two threads", other_cpu_env(2)))}
    assert len(set(runs.values())) == 1, runs


_DENSE_PROBE = """
import hashlib, numpy as np
from augment.rig.builtin import builtin_rig
from augment.render.landmarks_dense import dense_landmarks
d = dense_landmarks(builtin_rig(), 300)
print(hashlib.sha256(d.triangle.tobytes() + d.barycentric.tobytes()).hexdigest()[:16])
"""


def test_dense_landmarks_are_the_same_points_on_another_cpu():
    runs = {name: subprocess.run([sys.executable, "-c", _DENSE_PROBE], env=env, capture_output=True, text=True,
                                 check=True).stdout.strip()
            for name, env in (("here", {**os.environ, "PYTHONPATH": str(REPO)}), ("other cpu", other_cpu_env(1)))}
    assert len(set(runs.values())) == 1 and len(runs["here"]) == 16, runs


_APPEARANCE_PROBE = """
import dataclasses, hashlib, numpy as np
from augment.rig.builtin import builtin_rig
from augment.render.backgrounds import background_image
from augment.scene.assets.appearance import head_appearance
from augment.scene.assets.body import body_attachments
from augment.scene.assets.garments import BodyRanges
from augment.scene.model import Background, Material
from augment.scene.randomize import SceneRanges, sample_hair_style, sample_material
def digest(*arrays):
    h = hashlib.sha256()
    for a in arrays:
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()[:8]
def arrays(obj):
    return [v for v in (getattr(obj, f.name) for f in dataclasses.fields(obj)) if isinstance(v, np.ndarray)]
rig = builtin_rig()
mat = sample_material(Material(), np.random.default_rng(9))
hair = next(h for h in (sample_hair_style(np.random.default_rng([s, 7]), SceneRanges().hair) for s in range(99)) if h)
look = head_appearance(rig, rig.canonical, mat, np.random.default_rng(3), skin_texels=256, hair=hair)
meshes, _ = body_attachments(rig, rig.canonical, mat, BodyRanges(), np.random.default_rng(4))
print(digest(look.vertex_color, look.vertex_cornea, look.vertex_roughness), digest(*arrays(look.skin)),
      digest(*arrays(look.iris)), digest(*[a for m in meshes for a in arrays(m)]),
      digest(background_image(Background(kind="noise", noise_seed=5), 48, 40)), len(meshes))
"""


def test_appearance_is_the_same_bits_on_another_cpu_and_thread_count():
    """What the scene layer draws for the renderer (vertex colours, skin and iris maps with painted
    hair, the body and its fabric, a noise backdrop) here, on an emulated plainer CPU, and with two
    BLAS threads. Their noise was a BLAS product and SIMD sines; now elementwise ``portable`` math."""
    runs = {name: subprocess.run([sys.executable, "-c", _APPEARANCE_PROBE], env=env, capture_output=True, text=True,
                                 check=True).stdout.strip()
            for name, env in (("here", {**os.environ, "PYTHONPATH": str(REPO)}), ("other cpu", other_cpu_env(1)),
                              ("two threads", other_cpu_env(2)))}
    assert len(set(runs.values())) == 1 and int(runs["here"].split()[-1]) >= 1, runs


# ---- rig compatibility -----------------------------------------------------------------------
def test_compatibility_passes_last_bit_noise_and_names_real_differences():
    rig = builtin_rig()
    stored = rig_signature(rig)
    assert json.loads(json.dumps(stored)) == stored
    rng = np.random.default_rng(0)

    def ulp_noise(a):  # every value one ulp up or down, as another CPU's arithmetic might give
        return np.where(rng.random(a.shape) < 0.5, np.nextafter(a, np.inf), np.nextafter(a, -np.inf)).astype(a.dtype)
    noisy = replace(rig, canonical=ulp_noise(rig.canonical), expression_basis=ulp_noise(rig.expression_basis),
                    identity_basis=ulp_noise(rig.identity_basis))
    assert noisy.fingerprint() != rig.fingerprint()
    check_compatible(stored, noisy, "test")

    moved = rig.canonical.copy()
    moved[rig.landmarks[30], 2] += 2e-4  # the nose tip, 0.2 mm
    assert "the canonical face" in compatibility_problem(stored, replace(rig, canonical=moved))
    expr = rig.expression_basis.copy()
    expr[rig.expression_index("jawOpen")] *= 1.01
    assert "'jawOpen'" in compatibility_problem(stored, replace(rig, expression_basis=expr))
    names = list(rig.expression_names)
    names[0], names[1] = names[1], names[0]
    assert "order" in compatibility_problem(stored, replace(rig, expression_names=tuple(names)))
    tris = rig.triangles.copy()
    tris[0] = tris[0, ::-1]
    with pytest.raises(RigMismatchError, match="triangles"):
        check_compatible(stored, replace(rig, triangles=tris), "test")


# ---- datasets --------------------------------------------------------------------------------
_SOURCES = {"rig": ["take"], "model": ["sample", "take", "interpolate"], "keyframes": ["keyframes"]}


def _recipe(tmp: Path, perf_dir: Path, name: str) -> Path:
    """A small recipe: ``rig`` (the rig decodes takes), ``model`` (the network: sampled, encoded and
    interpolated codes) or ``keyframes`` (codes projected onto every other frame of a take)."""
    perf = {"source": {"dist": "choice", "values": _SOURCES[name]},
            "takes": [str(perf_dir / "livelinkface-alexdjulin" / n) for n in ("apfel.csv", "facial.csv")]}
    if name == "keyframes":
        perf.update(keyframe_every=2, projection_steps=12)
    data = {"name": name, "seed": 4, "sequences": 3 if name != "keyframes" else 2, "rig": "builtin",
            "decoder": "rig" if name == "rig" else "model", "performance": perf,
            "timing": {"duration_s": 0.4, "fps": 10},
            "scene": {"template": {"dist": "choice", "values": ["studio", "office"]},
                      "ranges": {"yaw_deg": [-30, 30]}},
            "render": {"width": 32, "height": 32, "spp": 1, "denoise": False}, "output": {"dense_landmarks": 64}}
    path = tmp / f"{name}.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def _arrays(root: Path) -> dict[str, np.ndarray]:
    out = {}
    for seq in sorted(root.glob("seq_*")):
        for name in ("geometry.npz", "labels.npz"):
            with np.load(seq / name) as z:
                out.update({f"{seq.name}/{name}:{k}": z[k] for k in z.files})
    return out


def _run_elsewhere(recipe: Path, out: Path, env: dict[str, str], threads: int) -> Path:
    subprocess.run([sys.executable, "-m", "augment.cli", "run", str(recipe), "--out", str(out), "--no-progress",
                    "--threads", str(threads)], env=env, check=True, capture_output=True)
    return out / recipe.stem


@pytest.mark.slow
@pytest.mark.parametrize("name", ["rig", "model", "keyframes"])
def test_datasets_do_not_depend_on_threads_or_the_cpu(tmp_path, perf_dir, name):
    """Geometry and every label bit for bit across 1 and 2 threads (BLAS and render) and an emulated
    plainer CPU, through the rig, through the motion network (``PortableForward``) and through the
    key-frame projection (``project_portable``)."""
    recipe = _recipe(tmp_path, perf_dir, name)
    assert main(["run", str(recipe), "--out", str(tmp_path / "here"), "--no-progress"]) == 0
    here = _arrays(tmp_path / "here" / name)
    one_thread = _arrays(_run_elsewhere(recipe, tmp_path / "t1", {**os.environ, "OPENBLAS_NUM_THREADS": "1",
                                                                  "OMP_NUM_THREADS": "1", "PYTHONPATH": str(REPO)}, 1))
    other_cpu = _arrays(_run_elsewhere(recipe, tmp_path / "cpu", other_cpu_env(), 2))
    assert here.keys() == one_thread.keys() == other_cpu.keys()
    for key, value in here.items():
        assert np.array_equal(value, one_thread[key]), f"{key} differs with one thread"
        assert np.array_equal(value, other_cpu[key]), f"{key} differs on another CPU"


def test_portable_forward_matches_the_torch_model():
    import torch

    from augment.motion.training.checkpoint import load_checkpoint, resolve_checkpoint
    from augment.motion.network.portable_forward import PortableForward

    rig = builtin_rig()
    model = load_checkpoint(resolve_checkpoint("builtin"), rig).model
    fast = PortableForward(model)
    rng = np.random.default_rng(1)
    coeffs = torch.from_numpy(rng.normal(size=(2, rig.n_identity)).astype(np.float32)) @ model.space.identity_coeffs
    weights = torch.from_numpy(rng.uniform(0, 0.7, (1, 40, rig.n_expressions)).astype(np.float32))
    times = torch.arange(40, dtype=torch.float32)[None] / 30
    with torch.no_grad():
        z_id, z_perf = model.encode_identity(coeffs), model.encode_performance(weights, times)
        np.testing.assert_allclose(fast.encode_identity(coeffs), z_id, rtol=0, atol=1e-5)
        np.testing.assert_allclose(fast.encode_performance(weights, times), z_perf, rtol=0, atol=1e-5)
        np.testing.assert_allclose(fast.decode(z_id[:1], z_perf, times), model.decode(z_id[:1], z_perf, times),
                                   rtol=0, atol=2e-7)  # metres


@pytest.fixture(scope="module")
def builtin_checkpoint():
    from augment.motion.training.checkpoint import load_checkpoint, resolve_checkpoint

    return load_checkpoint(resolve_checkpoint("builtin"), builtin_rig())


def pulled_back(gradient_class, fwd):
    """A portable decoder gradient on random codes and 24 frames: (24, dim) time encoding, the decoded
    coefficients (checked to be ``fwd``'s bit for bit), a random cotangent, its pull-back onto both codes
    and the codes."""
    grad = gradient_class(fwd)
    rng = np.random.default_rng(2)
    z_id, z_perf = rng.normal(size=(2, fwd.config.dim))
    times = (np.arange(24) / 30).astype(np.float32)
    gamma = grad.time_encoding(times)
    coeffs, back = grad.coeffs(z_id, z_perf, gamma)
    assert np.array_equal(coeffs, fwd._decode_coeffs(z_id[None], z_perf[None], times.astype(np.float64)[None])[0])
    cot = rng.normal(size=coeffs.shape)
    d_id, d_perf = back(cot)
    return gamma, coeffs, cot, d_id, d_perf, (z_id, z_perf)


def test_portable_decoder_gradient_matches_torch_autograd(builtin_checkpoint):
    """``DecodeGradient``: its forward is ``PortableForward``'s (same bits), its pull-back of a random
    cotangent onto both codes equals torch float64 autograd within 1e-5 of the largest entry."""
    import copy

    import torch

    from augment.motion.network.portable_backward import DecodeGradient

    gamma, coeffs, cot, d_id, d_perf, (z_id, z_perf) = pulled_back(DecodeGradient, builtin_checkpoint.inference)
    model = copy.deepcopy(builtin_checkpoint.model).double()
    zi, zp = (torch.tensor(z[None], requires_grad=True) for z in (z_id, z_perf))
    g = torch.from_numpy(gamma)
    ref = model.shape_decoder(model.decoder(zi[:, None] + g, zp[:, None] + g, torch.zeros((1, 24), dtype=torch.bool)),
                              None)[0]
    np.testing.assert_allclose(coeffs, ref.detach().numpy(), rtol=0, atol=1e-5 * float(np.abs(coeffs).max()))
    (ref * torch.from_numpy(cot)).sum().backward()
    for ours, theirs in ((d_id, zi.grad[0].numpy()), (d_perf, zp.grad[0].numpy())):
        np.testing.assert_allclose(ours, theirs, rtol=0, atol=1e-5 * float(np.abs(theirs).max()))


def keyframe_problem(rig, latents, steps: int) -> tuple[np.ndarray, np.ndarray, dict]:
    """A 21-frame rig sequence (random identity, smooth weights on 30 % of the channels) seen every 5th
    frame: the (T, V, 3) target with NaN between keys, (T,) times and ``project``'s keyword arguments."""
    from augment.motion.apps.edit_project import ProjectionConfig, keyframe_mask

    rng = np.random.default_rng(0)
    n = 21
    ident = (0.5 * rng.normal(size=rig.n_identity)).astype(np.float32)
    phase = rng.uniform(0, 6, rig.n_expressions)
    w = np.clip(0.4 + 0.3 * np.sin(np.arange(n)[:, None] / 5 + phase), 0, 1) * (rng.random(rig.n_expressions) < 0.3)
    times = (np.arange(n) / 30).astype(np.float32)
    mask = keyframe_mask(n, 5)
    target = rig.evaluate(ident, w.astype(np.float32))
    target[~mask] = np.nan
    kw = dict(frame_mask=mask, latents=latents, config=ProjectionConfig(steps=steps), identity_weights=ident,
              weights=np.where(mask[:, None], w, np.nan).astype(np.float32))
    return target, times, kw


def test_portable_projection_matches_the_torch_projection(builtin_checkpoint):
    """Key-frames of a rig sequence projected both ways land within 1e-3 mm of each other (vertices)
    with the same loss curve to 1e-6 relative; the fit itself is a millimetre or so."""
    from augment.motion.apps.edit_project import project
    from augment.motion.apps.project_portable import project_portable

    rig, ck = builtin_rig(), builtin_checkpoint
    target, times, kw = keyframe_problem(rig, ck.latents, steps=25)
    ref = project(ck.model, rig, target, times, **kw)
    ours = project_portable(ck.inference, rig, target, times, **kw)
    assert ours.losses[-1] < 0.95 * ours.losses[0] and ours.observed_rms_mm < 3.0
    np.testing.assert_allclose(ours.losses, ref.losses, rtol=1e-6, atol=0)
    assert float(np.abs(ours.vertices - ref.vertices).max()) < 1e-6  # metres
    np.testing.assert_allclose(ours.z_perf, ref.z_perf, rtol=0, atol=1e-4)
    assert abs(ours.observed_rms_mm - ref.observed_rms_mm) < 1e-3


_SIMPLE_PROBE = """
import hashlib, sys, numpy as np, torch
from augment.motion.training.checkpoint import load_checkpoint
from augment.rig.builtin import builtin_rig
rig = builtin_rig()
fast = load_checkpoint(sys.argv[1], rig).inference
rng = np.random.default_rng(4)
w = torch.from_numpy(rng.uniform(0, 0.7, (1, 30, rig.n_expressions)).astype(np.float32))
t = torch.arange(30, dtype=torch.float32)[None] / 30
z_id = fast.encode_identity(torch.from_numpy(rng.normal(size=(1, rig.n_identity)).astype(np.float32))
                            @ fast.space.identity_coeffs)
outs = [z_id, fast.encode_performance(w, t), fast.decode(z_id, fast.encode_performance(w, t), t)]
print(type(fast).__name__, " ".join(hashlib.sha256(o.numpy().tobytes()).hexdigest()[:12] for o in outs))
"""


def _simple_checkpoint(folder: Path):
    """A small ``simple`` model with random weights (its shape decoder's zero-initialised read-out
    too, so the decode is not the canonical face), saved as a checkpoint."""
    import torch

    from augment.motion.network.model import MotionConfig
    from augment.motion.network.simple import build_model
    from augment.motion.training.checkpoint import save_checkpoint

    rig = builtin_rig()
    torch.manual_seed(0)
    cfg = MotionConfig(kind="simple", dim=64, n_heads=4, encoder_layers=2, decoder_layers=2, mlp_layers=2,
                       mlp_hidden=64, time_hidden=16)
    model = build_model(cfg, rig).eval()
    with torch.no_grad():
        model.shape_decoder.mlp.out.weight.normal_(0.0, 0.05)
    save_checkpoint(folder, model, rig, step=1)
    return model


def test_simple_portable_inference_matches_torch_and_is_the_same_bits_on_another_cpu(tmp_path):
    import torch

    from augment.motion.network.portable_simple import SimplePortableForward

    model = _simple_checkpoint(tmp_path / "simple")
    fast = SimplePortableForward(model)
    rig = builtin_rig()
    rng = np.random.default_rng(1)
    coeffs = torch.from_numpy(rng.normal(size=(2, rig.n_identity)).astype(np.float32)) @ model.space.identity_coeffs
    w = torch.from_numpy(rng.uniform(0, 0.7, (1, 40, rig.n_expressions)).astype(np.float32))
    t = torch.arange(40, dtype=torch.float32)[None] / 30
    with torch.no_grad():
        z_id, z_perf = model.encode_identity(coeffs), model.encode_performance(w, t)
        np.testing.assert_allclose(fast.encode_identity(coeffs), z_id, rtol=0, atol=1e-5)
        np.testing.assert_allclose(fast.encode_performance(w, t), z_perf, rtol=0, atol=1e-5)
        ref = model.decode(z_id[:1], z_perf, t)
        assert float((ref - model.space.canonical).abs().max()) > 0.05  # a real decode, not the rest face
        np.testing.assert_allclose(fast.decode(z_id[:1], z_perf, t), ref, rtol=0, atol=1e-6)  # metres
    probe = [sys.executable, "-c", _SIMPLE_PROBE, str(tmp_path / "simple")]
    runs = {name: subprocess.run(probe, env=env, capture_output=True, text=True, check=True).stdout.strip()
            for name, env in (("here", {**os.environ, "PYTHONPATH": str(REPO)}), ("other cpu", other_cpu_env(1)))}
    assert runs["here"].startswith("SimplePortableForward ") and len(set(runs.values())) == 1, runs


def test_animate_decodes_are_the_same_bits_on_another_cpu(tmp_path):
    """``augment animate sample`` (prior identities through the encoder, sampled codes, decode)
    writes the same arrays on an emulated plainer CPU with one thread."""
    def run(name, env):
        out = tmp_path / name
        subprocess.run([sys.executable, "-m", "augment.cli", "animate", "sample", "--count", "2", "--seconds", "0.5",
                        "--mesh-format", "none", "--out", str(out)], env=env, check=True, capture_output=True)
        with np.load(out / "sample_001" / "sequence.npz") as z:
            return {k: z[k] for k in z.files}
    here = run("here", {**os.environ, "PYTHONPATH": str(REPO)})
    other = run("other", other_cpu_env(1))
    assert here.keys() == other.keys() and "vertices" in here
    for key, value in here.items():
        assert np.array_equal(value, other[key]), f"{key} differs on another CPU"
