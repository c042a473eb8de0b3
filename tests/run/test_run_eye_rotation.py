"""``performance.eye_rotation`` in the motion decode on ICT: which weights turn the eyes (the weight
layer's, the take's for ``decoder: rig``, a fit of the decode otherwise), the switch off leaves the
decode as it was, meta.json records it, and datasets are the same bits with 1 and 2 threads."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from augment.errors import InputError
from augment.motion.apps.chain import decode_segments
from augment.motion.apps.edit import encode_identities
from augment.motion.training.checkpoint import load_checkpoint, shipped_checkpoint
from augment.recipe.load import validate
from augment.recipe.schema import Recipe
from augment.rig import eye_rotation as E
from augment.run import weight_layer as wl
from augment.run.blink_layer import apply_blinks
from augment.run.decode import decode_plan, evaluate_plan
from augment.run.plan import plan_sequence

REPO = Path(__file__).resolve().parents[2]


def _recipe(on: bool, source: str = "sample", decoder: str = "model", **perf) -> Recipe:
    return validate(Recipe, {"name": "e", "seed": 5, "rig": "ict", "identity": {"source": "prior"}, "decoder": decoder,
                             "performance": {"source": source, "eye_rotation": on, **perf},
                             "timing": {"duration_s": 2.0, "fps": 15}}, "test")


def test_the_switch_is_on_by_default_and_a_misspelt_key_errors():
    base = {"name": "e", "rig": "ict"}
    assert validate(Recipe, base, "test").performance.eye_rotation is True
    with pytest.raises(InputError, match="performance.eye_rotations: unknown key"):
        validate(Recipe, {**base, "performance": {"eye_rotations": False}}, "test")


@pytest.fixture(scope="module")
def ict(ict_env):
    from augment.rig.resolve import resolve_rig

    rig = resolve_rig("ict")
    return rig, load_checkpoint(shipped_checkpoint("ict"), rig)


@pytest.fixture(scope="module")
def take(ict, perf_dir):
    from augment.perf.livelink import import_take

    return import_take(perf_dir / "livelinkface-alexdjulin" / "alex_rom_3.csv", ict[0], fps=60.0)


def _outside_eyes(rig) -> np.ndarray:
    keep = np.ones(rig.n_vertices, bool)
    keep[np.concatenate(E.eye_vertices(rig))] = False
    return keep


def test_rig_decoder_turns_the_eyes_by_the_take_and_off_is_the_rig(ict, take):
    rig, _ = ict
    on, off = (plan_sequence(_recipe(s, "take", takes=["x.csv"], decoder="rig"), 0, rig, [take], None, None)
               for s in (True, False))
    seq_on, seq_off = evaluate_plan(on, rig), evaluate_plan(off, rig)
    assert seq_off.eye_rotation is None
    assert np.array_equal(seq_off.vertices, rig.evaluate(off.identity_weights[None], seq_off.weights))
    assert seq_on.eye_rotation["weights"] == "source" and seq_on.eye_rotation["yaw_deg_max_abs"] > 1.0
    keep = _outside_eyes(rig)
    assert np.array_equal(seq_on.vertices[:, keep], seq_off.vertices[:, keep])
    want, _ = E.turn_eyes(rig, seq_off.vertices, seq_off.weights, "source")
    assert np.array_equal(seq_on.vertices, want)


def test_model_decode_turns_the_eyes_by_the_weight_layer_or_a_fit(ict):
    rig, ck = ict
    plan_off = plan_sequence(_recipe(False), 0, rig, [], ck.latents, ck.window_s)
    perf = plan_off.performance
    assert perf.bounded and perf.dynamics and not perf.eye_rotation
    # off: exactly the decode, blinks and weight layer, as before the eye layer existed
    z_id = encode_identities(ck.inference, plan_off.identity_weights)[0]
    rest = rig.evaluate(plan_off.identity_weights, None)
    raw = decode_segments(ck.inference, z_id, np.asarray(perf.z_perf, np.float32), plan_off.times,
                          np.asarray(perf.segment_starts, np.float64), ck.window_s, perf.segment_overlap_s)
    raw = apply_blinks(rig, raw, rest, plan_off.times, perf.blinks)
    layer = wl.apply_weight_layer(rig, raw, rest, True, wl.dynamics_filter(rig), plan_off.fps)
    off = decode_plan(plan_off, rig, ck)
    assert off.eye_rotation is None and np.array_equal(off.vertices, layer.vertices)
    on = decode_plan(plan_sequence(_recipe(True), 0, rig, [], ck.latents, ck.window_s), rig, ck)
    assert on.eye_rotation["weights"] == "weight_layer"
    assert np.array_equal(on.vertices, E.turn_eyes(rig, layer.vertices, layer.weights, "weight_layer")[0])
    # without the weight layer: a fit of the decode, which a fit of the output reads back (the turn
    # is orthogonal to every ICT shape)
    free = {s: decode_plan(plan_sequence(_recipe(s, bounded=False, dynamics=False), 0, rig, [], ck.latents,
                                         ck.window_s), rig, ck) for s in (True, False)}
    assert free[True].eye_rotation["weights"] == "fitted"
    fit = {s: wl.solve_normal(wl.normal_matrix(rig), wl.projections(rig, free[s].vertices, rest)) for s in free}
    assert np.array_equal(free[True].vertices, E.turn_eyes(rig, free[False].vertices, fit[False], "fitted")[0])
    np.testing.assert_allclose(fit[True], fit[False], rtol=0, atol=1e-5)


def _run(recipe: Path, out: Path, threads: int) -> Path:
    env = {**os.environ, "PYTHONPATH": str(REPO), "OPENBLAS_NUM_THREADS": str(threads),
           "OMP_NUM_THREADS": str(threads), "MKL_NUM_THREADS": str(threads)}
    subprocess.run([sys.executable, "-m", "augment.cli", "run", str(recipe), "--out", str(out), "--no-progress",
                    "--threads", str(threads)], env=env, check=True, capture_output=True)
    return out / recipe.stem / "seq_000000"


def test_meta_json_records_it_and_datasets_are_the_same_bits_with_two_threads(tmp_path, ict, perf_dir):
    data = {"name": "gaze", "seed": 2, "sequences": 1, "rig": "ict", "decoder": "rig",
            "performance": {"source": "take", "takes": [str(perf_dir / "livelinkface-alexdjulin" / "alex_rom_3.csv")]},
            "timing": {"duration_s": 0.4, "fps": 10},
            "render": {"width": 32, "height": 32, "spp": 1, "denoise": False}}
    recipe = tmp_path / "gaze.yaml"
    recipe.write_text(yaml.safe_dump(data))
    one, two = _run(recipe, tmp_path / "t1", 1), _run(recipe, tmp_path / "t2", 2)
    meta = json.loads((one / "meta.json").read_text())
    record = meta["performance"]["eye_rotation"]
    assert record["applied"] and record["weights"] == "source"
    assert record["yaw_rad_per_unit"] == E.YAW_PER_UNIT and record["pitch_rad_per_unit"] == E.PITCH_PER_UNIT
    for name in ("geometry.npz", "labels.npz"):
        with np.load(one / name) as a, np.load(two / name) as b:
            assert a.files == b.files
            for k in a.files:
                assert np.array_equal(a[k], b[k]), (name, k)
    with np.load(one / "labels.npz") as z:
        assert "gaze_camera" in "".join(z.files)
