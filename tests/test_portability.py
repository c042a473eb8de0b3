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


_PORTABLE_PROBE = """
import hashlib, numpy as np
from augment import portable as P
rng = np.random.default_rng(5)
x = rng.uniform(-20, 20, 4096); pos = rng.uniform(1e-3, 1e3, 4096)
a, b = rng.normal(size=(300, 3)), rng.normal(size=(3, 3))
w, basis = rng.normal(size=(5, 60)).astype(np.float32), rng.normal(size=(60, 500, 3)).astype(np.float32)
outs = [P.sin(x), P.cos(x), P.exp(x), P.log(pos), P.atan2(x, x[::-1]), P.matmul(a, b), P.lincomb(w, basis),
        P.cholesky_psd(P.matmul(a.T, a)), P.norm(a), P.mean_axis(a)]
print(" ".join(hashlib.sha256(np.ascontiguousarray(o).tobytes()).hexdigest()[:8] for o in outs))
"""


def test_portable_results_are_the_same_bits_on_another_cpu_and_thread_count():
    runs = {name: subprocess.run([sys.executable, "-c", _PORTABLE_PROBE], env=env, capture_output=True, text=True,
                                 check=True).stdout.strip()
            for name, env in (("here", {**os.environ, "PYTHONPATH": str(REPO)}), ("other cpu", other_cpu_env(1)))}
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
def _recipe(tmp: Path, perf_dir: Path, decoder: str) -> Path:
    data = {"name": decoder, "seed": 4, "sequences": 3, "rig": "builtin", "decoder": decoder,
            "performance": {"source": {"dist": "choice", "values": ["sample", "take", "interpolate"] if decoder == "model"
                                       else ["take"]},
                            "takes": [str(perf_dir / "livelinkface-alexdjulin" / n) for n in ("apfel.csv", "facial.csv")]},
            "timing": {"duration_s": 0.4, "fps": 10},
            "scene": {"template": {"dist": "choice", "values": ["studio", "office"]},
                      "ranges": {"yaw_deg": [-30, 30]}},
            "render": {"width": 32, "height": 32, "spp": 1, "denoise": False}, "output": {"dense_landmarks": 64}}
    path = tmp / f"{decoder}.yaml"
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
@pytest.mark.parametrize("decoder", ["rig", "model"])
def test_datasets_do_not_depend_on_threads_or_the_cpu(tmp_path, perf_dir, decoder):
    """Geometry and every label bit for bit across 1 and 2 threads (BLAS and render) and an emulated
    plainer CPU, through the rig and through the motion network (``PortableForward``)."""
    recipe = _recipe(tmp_path, perf_dir, decoder)
    assert main(["run", str(recipe), "--out", str(tmp_path / "here"), "--no-progress"]) == 0
    here = _arrays(tmp_path / "here" / decoder)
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
