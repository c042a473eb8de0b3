"""Blinks layered on decoded motion (``performance.blinks``): the eyelids of real decoded sequences
close at every drawn blink, nothing but the eyelids moves, the recipe switches it, meta.json records it."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml

from augment.cli import main
from augment.errors import InputError
from augment.motion.training.checkpoint import load_checkpoint, shipped_checkpoint
from augment.recipe.load import validate
from augment.recipe.schema import Recipe
from augment.rig.builtin import builtin_rig
from augment.run.blink_layer import EYELIDS, eyelid_weights
from augment.run.decode import decode_plan
from augment.run.plan import plan_sequence


def _recipe(blinks: bool, source: str = "sample", **extra) -> Recipe:
    return validate(Recipe, {"name": "b", "seed": 11, "rig": "builtin", "identity": {"source": "prior"},
                             "performance": {"source": source, "blinks": blinks, "bounded": False, "dynamics": False,
                                             **extra},
                             "timing": {"duration_s": 8.0, "fps": 30}}, "test")


@pytest.fixture(scope="module")
def decoded():
    rig = builtin_rig()
    ck = load_checkpoint(shipped_checkpoint("builtin"), rig)
    out = {}
    for on in (False, True):
        plan = plan_sequence(_recipe(on), 0, rig, [], ck.latents, ck.window_s)
        out[on] = (plan, decode_plan(plan, rig, ck))
    return rig, out


def test_eyes_close_at_every_drawn_blink(decoded):
    rig, out = decoded
    plan, seq = out[True]
    track = plan.performance.blinks
    inside = track.onsets_s[(track.onsets_s > 0) & (track.onsets_s < plan.times[-1] - 0.3)]
    assert len(inside) >= 1
    lids = eyelid_weights(rig, seq.vertices, seq.rest)  # (T, 2) read back from the meshes
    for t0 in inside:
        near = (plan.times >= t0) & (plan.times <= t0 + 0.4)
        assert lids[near].max(0).min() >= 0.8 - 0.02, (t0, lids[near].max(0))
    # between blinks the eyes are open: the model's own eyelids at most BASE_MAX
    assert np.median(lids[track.closure == 0]) < 0.3


def test_only_the_eyelids_move(decoded):
    rig, out = decoded
    diff = out[True][1].vertices - out[False][1].vertices
    support = np.zeros(rig.n_vertices, bool)
    for name in EYELIDS:
        support |= np.abs(rig.expression_basis[rig.expression_names.index(name)]).max(-1) > 0
    assert np.abs(diff[:, ~support]).max() == 0.0
    assert np.abs(diff[:, support]).max() > 1e-3  # a closing eyelid moves millimetres


def test_blinks_only_for_generated_sources_and_rigs_that_have_eyelids(decoded, perf_dir):
    from augment.perf.livelink import import_take

    rig, out = decoded
    ck = load_checkpoint(shipped_checkpoint("builtin"), rig)
    take = import_take(perf_dir / "livelinkface-alexdjulin" / "apfel.csv", rig, fps=60.0)
    kept = plan_sequence(_recipe(True, "take", takes=["x.csv"]), 0, rig, [take], ck.latents, ck.window_s)
    assert kept.performance.blinks is None and kept.summary()["performance"]["blinks"] is None
    assert out[False][0].summary()["performance"]["blinks"] is None
    with pytest.raises(InputError, match="performance"):
        validate(Recipe, {"name": "b", "performance": {"blinks": "sometimes"}}, "test")


def test_meta_json_records_the_blinks(tmp_path):
    recipe = {"name": "m", "seed": 3, "sequences": 2, "rig": "builtin",
              "performance": {"source": "sample", "blinks": True},
              "timing": {"duration_s": 2.0, "fps": 10}, "render": {"width": 32, "height": 32, "spp": 1, "denoise": False}}
    for on in (True, False):
        recipe["performance"]["blinks"] = on
        path = tmp_path / f"{on}.yaml"
        path.write_text(yaml.safe_dump(recipe))
        assert main(["run", str(path), "--out", str(tmp_path / str(on)), "--no-progress"]) == 0
        for i in range(2):
            meta = json.loads((tmp_path / str(on) / "m" / f"seq_{i:06d}" / "meta.json").read_text())
            blinks = meta["performance"]["blinks"]
            if on:
                assert blinks["stream"] == "blinks" and blinks["count"] == sum(0 <= t <= 1.9 for t in blinks["onsets_s"])
            else:
                assert blinks is None
