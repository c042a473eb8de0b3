"""The weight layer on real decodes (``performance.bounded`` / ``dynamics``): what it writes fits to
bounded weights, it moves the mesh by fractions of a millimetre, it reaches the real per-band RMS (and
so the real RMS velocity), the switches off leave the decode as it was, and meta.json records it."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml

from augment.cli import main
from augment.motion.apps.chain import decode_segments
from augment.motion.apps.edit import encode_identities
from augment.motion.training.checkpoint import load_checkpoint, shipped_checkpoint
from augment.perf import boxqp
from augment.perf.fit import fit_weights
from augment.recipe.load import validate
from augment.recipe.schema import Recipe
from augment.rig.builtin import builtin_rig
from augment.run import weight_layer as wl
from augment.run.blink_layer import apply_blinks
from augment.run.decode import decode_plan
from augment.run.plan import plan_sequence
from augment.sampling import dynamics as sd
from augment.sampling.dynamics import SKIP, load_dynamics_statistics


def _recipe(rig: str, bounded: bool, dynamics: bool, source: str = "sample", **extra) -> Recipe:
    return validate(Recipe, {"name": "w", "seed": 7, "rig": rig, "identity": {"source": "prior"},
                             "performance": {"source": source, "bounded": bounded, "dynamics": dynamics, **extra},
                             "timing": {"duration_s": 4.0, "fps": 30}}, "test")


def _inside(w: np.ndarray) -> float:
    return float(np.mean((w >= -0.02) & (w <= 1.02)))


@pytest.fixture(scope="module")
def builtin():
    rig = builtin_rig()
    return rig, load_checkpoint(shipped_checkpoint("builtin"), rig)


def test_ict_decodes_fit_to_bounded_weights(ict_env):
    from augment.rig.resolve import resolve_rig

    rig = resolve_rig("ict")
    ck = load_checkpoint(shipped_checkpoint("ict"), rig)
    for bounded, dynamics, floor in ((False, False, 0.0), (True, False, 0.999), (True, True, 0.999)):
        plan = plan_sequence(_recipe("ict", bounded, dynamics), 0, rig, [], ck.latents, ck.window_s)
        seq = decode_plan(plan, rig, ck)
        w = fit_weights(rig, seq.vertices, identity=plan.identity_weights, bounds=(-10.0, 10.0))[0]
        if not bounded:
            decoded_inside = _inside(w)
            assert decoded_inside < 0.99 and seq.weight_layer is None  # the decode itself leaves the box
            continue
        assert _inside(w) >= floor, (dynamics, _inside(w))
        layer = seq.weight_layer
        assert layer["decoded_inside_m0_02_1_02"] == pytest.approx(decoded_inside, abs=2e-3)  # float32 fit at the edge
        assert 0.0 < layer["change_mm_mean"] < (0.5 if dynamics else 0.05), layer


def test_the_box_qp_matches_the_exact_solver(builtin):
    rig, _ = builtin
    rng = np.random.default_rng(0)
    target = rng.normal(0.2, 0.4, (40, rig.n_expressions))
    h = wl.normal_matrix(rig)
    got = wl.box_project(h, target)
    assert got.min() >= 0.0 and got.max() <= 1.0
    exact, _ = boxqp.solve_frames(h, target @ h, 0.0, 1.0)
    a = rig.expression_basis.reshape(rig.n_expressions, -1).astype(np.float64)
    gap_mm = np.linalg.norm(((got - exact) @ a).reshape(len(target), -1, 3), axis=-1).mean() * 1e3
    cost_mm = np.linalg.norm(((exact - target) @ a).reshape(len(target), -1, 3), axis=-1).mean() * 1e3
    assert gap_mm < 0.01 * cost_mm, (gap_mm, cost_mm)
    g = target @ h
    np.testing.assert_allclose(wl.solve_normal(h, g) @ h, g, rtol=0, atol=1e-9 * np.abs(g).max())


def test_the_layer_keeps_what_lies_outside_the_expression_space(builtin):
    rig, ck = builtin
    plan = plan_sequence(_recipe("builtin", False, False), 1, rig, [], ck.latents, ck.window_s)
    seq = decode_plan(plan, rig, ck)
    out = wl.apply_weight_layer(rig, seq.vertices, seq.rest, True)
    assert out.weights.min() >= 0.0 and out.weights.max() <= 1.0
    # the output minus the bounded weights' mesh is the decode minus its least-squares mesh
    resid_in = seq.vertices - rig.evaluate(plan.identity_weights, out.decoded_weights)
    resid_out = out.vertices - rig.evaluate(plan.identity_weights, out.weights)
    assert np.abs(resid_in).max() > 1e-4  # the decode does hold something outside the rig's shapes
    np.testing.assert_allclose(resid_out, resid_in, rtol=0, atol=2e-6)


def test_the_box_ridge_keeps_unclipped_channels_near_their_target(builtin):
    """Without ``BOX_RIDGE`` the box QP moves channels inside the box to make up for clipped ones."""
    rig, _ = builtin
    rng = np.random.default_rng(1)
    target = rng.normal(0.2, 0.4, (40, rig.n_expressions))
    h = wl.normal_matrix(rig)
    inside = (target > 0.0) & (target < 1.0)
    moved = {name: float(np.abs(wl.box_project(m, target) - target)[inside].mean())
             for name, m in (("plain", h), ("ridge", wl.box_matrix(h)))}
    assert moved["ridge"] < 0.5 * moved["plain"], moved
    np.testing.assert_allclose(wl.box_matrix(h) - h, wl.BOX_RIDGE * np.mean(np.diag(h)) * np.eye(len(h)), rtol=1e-12)


def test_dynamics_reach_the_real_band_rms_and_leave_the_eyelids(builtin):
    rig, ck = builtin
    names = list(rig.expression_names)
    stats = load_dynamics_statistics()
    plan = plan_sequence(_recipe("builtin", False, False), 2, rig, [], ck.latents, ck.window_s)
    seq = decode_plan(plan, rig, ck)
    filt = wl.dynamics_filter(rig)
    out = wl.apply_weight_layer(rig, seq.vertices, seq.rest, False, filt, plan.fps)
    target, active = filt.targets()
    caps = np.array([sd.MAX_GAIN] * len(sd.BANDS_S) + [sd.MAX_SLOW_GAIN])[:, None]
    assert out.gains.shape == target.shape and np.all(out.gains[:, active] >= 0)
    assert np.all(out.gains <= caps + 1e-12)
    ratio = sd.band_rms(sd.split_bands(out.weights, plan.fps)[0]) / target
    before = sd.band_rms(sd.split_bands(out.decoded_weights, plan.fps)[0]) / target
    free = active[None, :] & (out.gains > 0) & (out.gains < 0.9 * caps)  # no gain at its cap
    assert free.sum() >= 150
    assert np.median(ratio[free]) == pytest.approx(1.0, abs=0.03)
    assert 0.6 < ratio[free].min() and ratio[free].max() < 1.4, (ratio[free].min(), ratio[free].max())
    assert np.median(np.abs(np.log(before[free]))) > 3 * np.median(np.abs(np.log(ratio[free])))
    vel_real = np.array([stats.velocity_rms[n] for n in names])
    vel = np.sqrt(np.mean((np.diff(out.weights, axis=0) * plan.fps) ** 2, axis=0)) / vel_real
    vel_before = np.sqrt(np.mean((np.diff(out.decoded_weights, axis=0) * plan.fps) ** 2, axis=0)) / vel_real
    assert np.median(vel_before[active]) < 0.7 and 0.9 < np.median(vel[active]) < 1.1
    assert np.mean((vel[active] > 1 / 1.5) & (vel[active] < 1.5)) >= 0.9
    for n in SKIP:
        assert np.array_equal(out.weights[:, names.index(n)], out.decoded_weights[:, names.index(n)])


def test_switches_off_leave_the_decode_as_it_was(builtin):
    rig, ck = builtin
    plan = plan_sequence(_recipe("builtin", False, False), 0, rig, [], ck.latents, ck.window_s)
    perf = plan.performance
    assert not perf.bounded and not perf.dynamics
    z_id = encode_identities(ck.inference, plan.identity_weights)[0]
    raw = decode_segments(ck.inference, z_id, np.asarray(perf.z_perf, np.float32), plan.times,
                          np.asarray(perf.segment_starts, np.float64), ck.window_s, perf.segment_overlap_s)
    raw = apply_blinks(rig, raw, rig.evaluate(plan.identity_weights, None), plan.times, perf.blinks)
    assert np.array_equal(decode_plan(plan, rig, ck).vertices, raw)


def test_take_is_kept_and_meta_json_records_the_layer(tmp_path, builtin, perf_dir):
    from augment.perf.livelink import import_take

    rig, ck = builtin
    take = import_take(perf_dir / "livelinkface-alexdjulin" / "apfel.csv", rig, fps=60.0)
    kept = plan_sequence(_recipe("builtin", True, True, "take", takes=["x.csv"]), 0, rig, [take], ck.latents,
                         ck.window_s)
    assert not kept.performance.bounded and not kept.performance.dynamics
    recipe = {"name": "m", "seed": 3, "sequences": 1, "rig": "builtin", "performance": {"source": "sample"},
              "timing": {"duration_s": 2.0, "fps": 10}, "render": {"width": 32, "height": 32, "spp": 1, "denoise": False}}
    for on in (True, False):
        recipe["performance"].update(bounded=on, dynamics=on)
        path = tmp_path / f"{on}.yaml"
        path.write_text(yaml.safe_dump(recipe))
        assert main(["run", str(path), "--out", str(tmp_path / str(on)), "--no-progress"]) == 0
        meta = json.loads((tmp_path / str(on) / "m" / "seq_000000" / "meta.json").read_text())
        layer = meta["performance"]["weights"]
        if on:
            assert layer["bounded"] is True and layer["change_mm_mean"] > 0
            assert layer["dynamics"]["bands_s"] == list(sd.BANDS_S)
            gains = layer["dynamics"]["gains"]
            assert set(gains) == set(rig.expression_names) - set(SKIP)
            assert all(len(g) == len(sd.BANDS_S) + 1 and min(g) >= 0 for g in gains.values())
            assert len({tuple(g) for g in gains.values()}) > 10  # per channel, not one setting
        else:
            assert layer is None
