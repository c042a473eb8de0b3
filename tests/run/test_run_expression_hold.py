"""A held smile (``performance.expression_hold``): the offset's arithmetic, the draw, and real decoded
sequences of both decoders whose mouth corners rise and whose weights stay inside [0, 1]."""

from __future__ import annotations

import numpy as np
import pytest

from augment.errors import InputError
from augment.motion.training.checkpoint import load_checkpoint, shipped_checkpoint
from augment.recipe.load import validate
from augment.recipe.schema import Recipe
from augment.rig.builtin import builtin_rig
from augment.run.decode import decode_plan, evaluate_plan
from augment.run.plan import plan_sequence
from augment.sampling.expression_hold import OPEN_SMILE, SMILE, hold_offset, sample_hold


@pytest.fixture(scope="module")
def rig():
    return builtin_rig()


def _recipe(probability: float, source: str = "sample", decoder: str = "model", takes: tuple = (), **hold) -> Recipe:
    perf = {"source": source, "expression_hold": {"probability": probability, **hold}}
    return validate(Recipe, {"name": "h", "seed": 5, "rig": "builtin", "decoder": decoder,
                             "performance": perf | ({"takes": list(takes)} if takes else {}),
                             "timing": {"duration_s": 1.0, "fps": 10}}, "test")


def _corner_lift(rig, vertices: np.ndarray) -> np.ndarray:
    """(T,) height (m) of the mouth corners above the midpoint of the lips' centres, per frame."""
    lm = vertices[:, rig.landmarks]
    return ((lm[:, 48] + lm[:, 54]) / 2 - (lm[:, 51] + lm[:, 57]) / 2)[:, 1]


def test_offset_follows_the_smile_shape(rig):
    names = rig.expression_names
    w = hold_offset(names, 0.5, open_mouth=False, asymmetry=0.2)
    assert w[names.index("mouthSmile_L")] == pytest.approx(0.5) and w[names.index("mouthSmile_R")] == pytest.approx(0.6)
    assert w[names.index("cheekSquint_L")] == pytest.approx(0.5 * SMILE["cheekSquint"])
    assert w[names.index("jawOpen")] == 0.0
    opened = hold_offset(names, 0.5, open_mouth=True, asymmetry=0.0)
    assert opened[names.index("jawOpen")] == pytest.approx(0.5 * OPEN_SMILE["jawOpen"])
    assert np.count_nonzero(w) == 6 and np.count_nonzero(opened) == 6 + 5
    # ARKit's long spelling is found too
    long = [n.replace("_L", "Left").replace("_R", "Right") for n in names]
    assert np.array_equal(hold_offset(long, 0.5, False, 0.2), w)


def test_draw_respects_probability_and_ranges(rig):
    names = rig.expression_names
    assert all(sample_hold(names, np.random.default_rng(s), 0.0, (0.3, 1.0), 0.4, 0.2) is None for s in range(50))
    drawn = [sample_hold(names, np.random.default_rng(s), 1.0, (0.3, 1.0), 0.4, 0.2) for s in range(200)]
    amps = np.array([d[1]["amplitude"] for d in drawn])
    assert amps.min() >= 0.3 and amps.max() <= 1.0
    assert 0.3 < np.mean([d[1]["kind"] == "open_smile" for d in drawn]) < 0.5
    share = np.mean([sample_hold(names, np.random.default_rng(s), 0.6, (0.3, 1.0), 0.4, 0.2) is not None
                     for s in range(2000)])
    assert share == pytest.approx(0.6, abs=0.035)  # 3 binomial sd
    with pytest.raises(InputError, match="amplitude"):
        _recipe(0.5, amplitude=[0.8, 0.2])


@pytest.mark.parametrize("source", ["sample", "take"])
def test_model_decoded_sequences_smile_and_stay_bounded(rig, perf_dir, source):
    from augment.perf.livelink import import_take

    ck = load_checkpoint(shipped_checkpoint("builtin"), rig)
    takes = [import_take(perf_dir / "livelinkface-alexdjulin" / "apfel.csv", rig, fps=60.0)]
    extra = {"takes": ("x.csv",)} if source == "take" else {}
    plain, smiling = (plan_sequence(_recipe(p, source, amplitude=[0.8, 0.8], **extra), 0, rig, takes, ck.latents,
                                    ck.window_s) for p in (0.0, 1.0))
    assert plain.performance.hold is None and smiling.summary()["performance"]["expression_hold"]["amplitude"] == 0.8
    a, b = decode_plan(plain, rig, ck), decode_plan(smiling, rig, ck)
    lift = _corner_lift(rig, b.vertices) - _corner_lift(rig, a.vertices)
    assert lift.min() > 2e-3  # every frame's corners rise millimetres
    assert b.weight_layer["bounded"]
    if source == "take":
        assert b.weights.min() >= 0.0 and b.weights.max() <= 1.0
        assert b.weights[:, rig.expression_names.index("mouthSmile_L")].min() >= 0.8 - 1e-6


def test_rig_decoded_sequences_hold_the_weights(rig, perf_dir):
    from augment.perf.livelink import import_take

    takes = [import_take(perf_dir / "livelinkface-alexdjulin" / "apfel.csv", rig, fps=60.0)]
    plans = [plan_sequence(_recipe(p, "take", "rig", takes=("x.csv",), amplitude=[0.5, 0.5], asymmetry=0.0), 0, rig,
                           takes, None, None) for p in (0.0, 1.0)]
    a, b = (evaluate_plan(p, rig) for p in plans)
    i = rig.expression_names.index("mouthSmile_R")
    assert np.allclose(b.weights[:, i], np.clip(a.weights[:, i] + 0.5, 0, 1), atol=1e-6)
    assert (_corner_lift(rig, b.vertices) - _corner_lift(rig, a.vertices)).min() > 1e-3
