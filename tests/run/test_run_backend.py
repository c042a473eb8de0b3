"""``augment run`` calls its backend through one protocol (``run.backend.Backend``), whichever it is."""

from __future__ import annotations

import dataclasses
import inspect
from contextlib import contextmanager
from pathlib import Path

import yaml

from augment.cli import main
from augment.commands.options_dataset import RunOptions
from augment.dataset.layout import DatasetLayout
from augment.run import backend as backend_mod
from augment.run.backend import BACKENDS, Backend
from augment.run.local import LocalBackend
from augment.run.ray_backend import RayBackend

REGRESSION = Path(__file__).resolve().parents[2] / "recipes" / "regression.yaml"


def test_the_backends_are_the_choices_of_run_backend():
    field = next(f for f in dataclasses.fields(RunOptions) if f.name == "backend")
    assert list(BACKENDS) == field.metadata["argparse"]["choices"] == ["local", "ray"]


def test_both_backends_implement_the_protocol():
    want = inspect.signature(Backend.render)
    for cls in (LocalBackend, RayBackend):
        assert inspect.signature(cls.render) == want, cls
    assert isinstance(LocalBackend(None, None), Backend)
    assert isinstance(RayBackend(None, "{}", "."), Backend)


def test_run_and_resume_hand_the_backend_only_the_sequences_to_render(tmp_path, perf_dir, monkeypatch):
    """A recording backend in place of the local one: it gets the settings and the sequences left,
    longest first, and renders them with the local backend; --resume with more sequences hands over
    only the new one."""
    data = yaml.safe_load(REGRESSION.read_text())
    data["performance"]["takes"] = [str(perf_dir / "livelinkface-alexdjulin" / n) for n in ("apfel.csv", "facial.csv")]
    data["sequences"] = 2
    data["render"].update(width=16, height=16, spp=1)
    data["timing"] = {"duration_s": {"dist": "choice", "values": [0.1, 0.2]}, "fps": 20}
    recipe = tmp_path / "recipe.yaml"
    recipe.write_text(yaml.safe_dump(data))
    calls = []

    @contextmanager
    def recording(settings):
        with backend_mod._local(settings) as real:
            class Recording:
                def render(self, ctx, layout, indices, frames_of, show_progress=True):
                    calls.append((settings, list(indices), [frames_of(i) for i in indices]))
                    return real.render(ctx, layout, indices, frames_of, show_progress)
            yield Recording()

    monkeypatch.setitem(BACKENDS, "local", recording)
    out = tmp_path / "out"
    assert main(["run", str(recipe), "--out", str(out), "--no-progress"]) == 0
    assert main(["run", str(recipe), "--out", str(out), "--no-progress", "--resume", "--set", "sequences=3"]) == 0
    (first, indices, frames), (second, more, _) = calls
    assert sorted(indices) == [0, 1] and frames == sorted(frames, reverse=True)
    assert more == [2] and second.n_sequences == 1 and first.n_sequences == 2
    assert first.workers == 1 and first.threads is None and first.address is None
    assert DatasetLayout(out / data["name"]).committed() == [0, 1, 2]
