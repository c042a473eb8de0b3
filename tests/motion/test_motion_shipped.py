"""The checkpoints shipped for the built-in head and ICT: load on a fresh install, reconstruct a
held-out take better than a still face, and sample plausible motion."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from augment.motion.training.checkpoint import load_checkpoint, resolve_checkpoint
from augment.motion.training.data import identity_batches
from augment.motion.training.train import evaluate_mm, mean_errors_mm, still_face
from augment.rig.resolve import resolve_rig
from augment.rig.torch_rig import RigLayer

# Measured on windows of the whole held-out take "facial" (never trained on), 8 windows of 120
# frames x 2 prior identities. The bounds leave room for float differences between machines, not
# for a worse model. "Motion" is the error of the motion inside each window (each window's mean mesh
# removed); a still face (each window's mean weights on every frame) scores the motion's own size.
SHIPPED = {  # rig: face-mm bound. Measured: builtin 0.347 face / 0.262 whole (eighth session's checkpoint,
    "builtin": 0.40,  # blink-weighted loss; the seventh session's 0.358 / 0.284); ict 0.390 / 0.303, motion
    "ict": 0.43,  # 0.321 (ninth session's average of three fine-tunes; the seventh session's 0.417 / 0.322,
}  # motion 0.334; still face 0.502 / 0.442, motion 0.502). Before them: 0.422 and 0.435
MOTION_SHARE = 0.8  # the motion error must stay below this share of a still face's


def _rig(name: str, request):
    if name == "ict":
        request.getfixturevalue("ict_env")
    return resolve_rig(name)


def _shipped(name: str, request):
    """(rig, shipped checkpoint) for ``name``."""
    rig = _rig(name, request)
    return rig, load_checkpoint(resolve_checkpoint(name), rig)


@pytest.mark.parametrize("name", sorted(SHIPPED))
def test_shipped_checkpoint_is_small_and_complete(name):
    folder = resolve_checkpoint(name)
    sizes = sum(p.stat().st_size for p in folder.iterdir())
    assert sizes < 25e6
    assert (folder / "latents.safetensors").is_file() and (folder / "val_curve.json").is_file()
    assert not (folder / "train_state.safetensors").exists()  # optimizer state stays out of the package


@pytest.mark.parametrize("name", sorted(SHIPPED))
def test_shipped_checkpoint_reconstructs_a_held_out_take(name, perf_dir, request):
    from augment.perf.livelink import import_take

    rig, ckpt = _shipped(name, request)
    facial = import_take(perf_dir / "livelinkface-alexdjulin" / "facial.csv", rig, 30.0)
    windows = [facial.window(s, 120) for s in range(0, facial.n_frames - 120, 240)][:8]
    ident = np.random.default_rng(123).standard_normal((2, rig.n_identity))
    batches = identity_batches(windows, ident)
    layer, face, cpu = RigLayer(rig), rig.face_region(), torch.device("cpu")
    res = evaluate_mm(ckpt.model, layer, batches, face, cpu)
    assert res["face_mm"] < SHIPPED[name], res
    motion = evaluate_mm(ckpt.model, layer, batches, face, cpu, within_window=True)["face_mm"]
    motion_size = mean_errors_mm(layer, batches, face, cpu, still_face(layer), within_window=True)["face_mm"]
    assert motion < MOTION_SHARE * motion_size, (motion, motion_size)  # it reproduces motion, not a still face


# The other performer's held-out take (164 frames, as two windows of 82) x 2 prior identities: bounds
# over the measured builtin 1.147 / ict 1.448 mm face (the checkpoints they replaced: 1.197 / 1.462)
OTHER_PERFORMER = {"builtin": 1.22, "ict": 1.52}


@pytest.mark.parametrize("name", sorted(OTHER_PERFORMER))
def test_shipped_checkpoint_reconstructs_another_performers_take(name, perf_dir, request):
    from augment.perf.livelink import import_take

    rig, ckpt = _shipped(name, request)
    take = import_take(perf_dir / "livelinkface-jmtechart" / "MySlate_3_Jason_Millers_iPhone.csv", rig, 30.0)
    half = take.n_frames // 2
    windows = [take.window(0, half), take.window(half, take.n_frames - half)]
    ident = np.random.default_rng(321).standard_normal((2, rig.n_identity))
    res = evaluate_mm(ckpt.model, RigLayer(rig), identity_batches(windows, ident), rig.face_region(),
                      torch.device("cpu"))
    assert res["face_mm"] < OTHER_PERFORMER[name], res


@pytest.mark.parametrize("name", sorted(SHIPPED))
def test_shipped_latents_sample_plausible_motion(name, request):
    rig, ckpt = _shipped(name, request)
    rng = np.random.default_rng(0)
    z_perf = torch.from_numpy(ckpt.latents["z_perf"].sample(rng, 3, temperature=1.0))
    z_id = torch.from_numpy(ckpt.latents["z_id"].sample(rng, 3, temperature=1.0))
    times = torch.arange(90, dtype=torch.float32).expand(3, -1) / 30.0
    with torch.no_grad():
        verts = ckpt.model.decode(z_id, z_perf, times)
    offsets = verts - torch.from_numpy(rig.canonical)
    assert torch.isfinite(verts).all()
    assert float(offsets.norm(dim=-1).max()) < 0.05  # no blow-up: the rigs' largest shapes move a few cm
    speed = (verts[:, 1:] - verts[:, :-1]).norm(dim=-1).mean()
    assert 0 < float(speed) < 2e-3  # moving, and smoothly (< 2 mm per frame on average)
    assert float((verts[0] - verts[1]).norm(dim=-1).mean()) > 1e-4  # different samples differ


def test_shipped_long_samples_are_chained_inside_the_trained_window_and_stay_bounded():
    """12 s samples (3× the 4 s training window) from the shipped built-in model, made as datasets
    make them: no decoded time leaves the window, and the motion neither blows up nor freezes."""
    from augment.motion.apps.chain import decode_segments
    from augment.motion.apps.edit import encode_identities, frame_times
    from augment.sampling.segments import segment_frames, segment_starts

    rig = resolve_rig("builtin")
    ckpt = load_checkpoint(resolve_checkpoint("builtin"), rig)
    assert ckpt.window_s == pytest.approx(4.0)
    times = frame_times(121, 10.0)
    starts = segment_starts(float(times[-1]), ckpt.window_s, 1.0)
    assert len(starts) == 4
    assert all((times[f] - s).max() <= ckpt.window_s + 1e-5 for s, f in zip(starts, segment_frames(times, starts, 4.0)))
    rng = np.random.default_rng(3)
    z_id = encode_identities(ckpt.model, rng.standard_normal((1, rig.n_identity)).astype(np.float32))[0]
    verts = decode_segments(ckpt.model, z_id, ckpt.latents["z_perf"].sample(rng, len(starts)), times, starts,
                            ckpt.window_s, 1.0)
    offsets = np.linalg.norm(verts - rig.canonical, axis=-1)
    assert np.isfinite(verts).all() and offsets.max() < 0.05
    speed = np.linalg.norm(np.diff(verts, axis=0), axis=-1).mean(1)  # (T-1,) mean metres per frame at 10 fps
    # No faster than real captures get: the shared takes' fastest frame on this rig at 10 fps moves the mesh
    # 1.8-4.7 mm on average (per take; median frames 0.03-0.28 mm). Measured 2.60 max, 0.275 median (the
    # seventh session's checkpoint: 0.82, 0.19; its eyelids barely moved)
    assert speed.max() < 5e-3 and np.median(speed) > 3e-5, (speed.max(), np.median(speed))


# One code of a held-out window decoded for 4x the training window (16 s): the share of vertex
# coordinates whose offset from the model's own neutral (``edit.rest_face``) leaves the range of every
# training mesh by more than 1 mm (2 windows of "facial" x 1 prior identity). Measured: builtin 0.009 /
# 0.001 %, ict 0.041 / 0.037 % (the seventh session's ict checkpoint 0.107 / 0.101 %). With the rest face
# decoded from a two-frame zero performance, as before the ninth session, the same decodes measured
# builtin 0.10 / 0.13 % and ict 1.3 / 1.3 %; the checkpoints before random window starts 8.6 % and 18 %.
EXTRAPOLATION_OUTSIDE = {"builtin": 0.001, "ict": 0.002}


@pytest.mark.parametrize("name", sorted(EXTRAPOLATION_OUTSIDE))
def test_shipped_checkpoint_extrapolates_one_code_4x_inside_the_training_range(name, perf_dir, request):
    from augment.motion.apps import edit
    from augment.perf.livelink import import_take, load_shared_takes

    rig, ckpt = _shipped(name, request)
    held = set(ckpt.train_config["validation_takes"])
    train = [t for t in load_shared_takes(perf_dir, rig, 30.0) if Path(t.source).name not in held]
    assert len(train) == 5
    lo, hi = edit.expression_offset_range(rig, train)
    facial = import_take(perf_dir / "livelinkface-alexdjulin" / "facial.csv", rig, 30.0)
    times = edit.frame_times(121, 30.0)
    z_id = edit.encode_identities(ckpt.model, np.random.default_rng(7).standard_normal((1, rig.n_identity)))[0]
    rest = edit.rest_face(ckpt.model, z_id, ckpt.window_s)
    outside = []
    for start in (300, 1200):
        z_perf = edit.encode_performance(ckpt.model, facial.window(start, 121).weights, times)
        _, verts = edit.extrapolate(ckpt.model, z_id, z_perf, 4.0, 4.0, 30.0)
        outside.append(edit.range_excess(rest, verts, lo, hi)[0])
        assert np.isfinite(verts).all() and len(verts) == 481
    assert float(np.mean(outside)) < EXTRAPOLATION_OUTSIDE[name], outside


# The model's own neutral face of a prior identity (``edit.rest_face``: a zero performance of one
# training window, averaged over its frames), against the rig's neutral of that identity: mean
# per-vertex distance over the whole mesh, 8 prior identities. Datasets use it for materials and the
# face anchor when the identity is drawn as a code. Measured: builtin 0.210, ict 0.389 mm; decoding a
# two-frame zero performance instead (the rest face until the ninth session) gave 0.471 and 0.844
# (ict: the seventh session's checkpoint, 0.405 with the window).
REST_FACE_MM = {"builtin": 0.30, "ict": 0.50}


@pytest.mark.parametrize("name", sorted(REST_FACE_MM))
def test_shipped_checkpoint_rest_face_is_the_identitys_neutral(name, request):
    from augment.motion.apps import edit

    rig, ckpt = _shipped(name, request)
    idents = np.random.default_rng(0).standard_normal((8, rig.n_identity)).astype(np.float32)
    z_ids = edit.encode_identities(ckpt.model, idents)
    errors = [np.linalg.norm(edit.rest_face(ckpt.model, z, ckpt.window_s) - rig.evaluate(i, None), axis=-1).mean()
              for z, i in zip(z_ids, idents)]
    assert 1e3 * float(np.mean(errors)) < REST_FACE_MM[name], errors


# Blinks of the held-out take "facial": the 120-frame windows in which the captured eyes close (the mean
# of eyeBlink_L/R crosses 0.5), each reconstructed on a prior identity, weights recovered from the
# decoded meshes. Bound on the mean over those windows of the reconstruction's highest blink value.
# Measured: builtin 0.371 (real 0.77; the checkpoint shipped before loss_emphasis, 0.090); ict 0.280 (the
# ninth session's average, part of it blink-weighted; the seventh session's checkpoint 0.226).
BLINK_PEAK = {"builtin": 0.30, "ict": 0.25}


@pytest.mark.parametrize("name", sorted(BLINK_PEAK))
def test_shipped_checkpoint_reconstructs_the_blinks_of_a_held_out_take(name, perf_dir, request):
    from augment.motion.apps import edit
    from augment.motion.apps.edit_project import fit_expression_weights
    from augment.perf.livelink import import_take

    rig, ckpt = _shipped(name, request)
    facial = import_take(perf_dir / "livelinkface-alexdjulin" / "facial.csv", rig, 30.0)
    names = list(rig.expression_names)
    eyes = [names.index("eyeBlink_L"), names.index("eyeBlink_R")]
    windows = [facial.window(s, 120) for s in range(0, facial.n_frames - 119, 120)]
    blinking = [w for w in windows if w.weights[:, eyes].mean(axis=1).max() >= 0.5]
    assert len(blinking) >= 4  # the take blinks about 9 times a minute
    idents = np.random.default_rng(123).standard_normal((len(blinking), rig.n_identity)).astype(np.float32)
    times = edit.frame_times(120, 30.0)
    peaks = []
    for w, ident, z_id in zip(blinking, idents, edit.encode_identities(ckpt.model, idents)):
        verts = edit.retarget(ckpt.model, w.weights, times, z_id[None])[0]  # encode, decode on this identity
        recovered = fit_expression_weights(rig, verts, ident, np.arange(rig.n_vertices))
        peaks.append(float(recovered[:, eyes].mean(axis=1).max()))
    assert np.mean(peaks) > BLINK_PEAK[name], peaks
