"""End-to-end runs of `augment run` on real takes: layout, determinism, resume after SIGKILL, errors."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from augment.cli import main
from augment.dataset.layout import DatasetLayout
from augment.dataset.loader import FaceDataset
from augment.io.files import read_image
from augment.scene.assets.skin import texels_for


REGRESSION = Path(__file__).resolve().parents[2] / "recipes" / "regression.yaml"


def _recipe(tmp: Path, perf_dir: Path, **changes) -> Path:
    """recipes/regression.yaml with its takes pointed at the shared data, renamed 'rigrun'."""
    data = yaml.safe_load(REGRESSION.read_text())
    data["name"] = "rigrun"
    data["performance"]["takes"] = [str(perf_dir / "livelinkface-alexdjulin" / "apfel.csv"),
                                    str(perf_dir / "livelinkface-alexdjulin" / "facial.csv")]
    data.update(changes)
    path = tmp / "recipe.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def _same_sequence(a: Path, b: Path) -> None:
    """Geometry, every label and every image (RGB included) bit-for-bit equal."""
    for name in ("geometry.npz", "labels.npz"):
        with np.load(a / name) as za, np.load(b / name) as zb:
            assert sorted(za.files) == sorted(zb.files)
            for k in za.files:
                assert np.array_equal(za[k], zb[k]), f"{a.name}/{name}:{k} differs"
    images = sorted(p.name for p in (a / "cam0").iterdir())
    assert images == sorted(p.name for p in (b / "cam0").iterdir())
    for name in images:
        x, names_x = read_image(a / "cam0" / name)
        y, names_y = read_image(b / "cam0" / name)
        assert names_x == names_y and np.array_equal(x, y), f"{a.name}/{name} differs"
    ma, mb = json.loads((a / "meta.json").read_text()), json.loads((b / "meta.json").read_text())
    for m in (ma, mb):
        m.pop("timing_s"), m.pop("rendered_by")
    assert ma == mb


@pytest.fixture(scope="module")
def reference_run(tmp_path_factory, perf_dir):
    tmp = tmp_path_factory.mktemp("ref")
    recipe = _recipe(tmp, perf_dir)
    assert main(["run", str(recipe), "--out", str(tmp / "out"), "--no-progress"]) == 0
    return recipe, tmp / "out" / "rigrun"


def test_dataset_layout_and_labels(reference_run):
    _, root = reference_run
    layout = DatasetLayout(root)
    assert layout.committed() == [0, 1, 2]
    rows = layout.read_manifest()
    assert [r["id"] for r in rows] == [0, 1, 2]
    for name in ("recipe.yaml", "resolved.yaml", "versions.json", "seed.txt"):
        assert (root / name).is_file()
    assert (root / "seed.txt").read_text().strip() == "7"
    seq = root / "seq_000000"
    with np.load(seq / "geometry.npz") as g, np.load(seq / "labels.npz") as lab:
        t = rows[0]["n_frames"]
        assert g["vertices"].shape[0] == t and g["vertices"].shape[2] == 3
        assert g["weights"].shape == (t, 53)
        assert lab["cam0.landmarks_2d"].shape == (t, 68, 2)
        # both sets: the 2D convention moves only the contour points (0-16) onto the outline and, with no strand
        # brows here, the inner lips (60-67) onto the lips' edge in the segmentation, by at most a pixel or two
        assert lab["cam0.landmarks_2d_fixed"].shape == (t, 68, 2) and lab["cam0.landmarks_visible_fixed"].shape == (t, 68)
        two_d, fixed = lab["cam0.landmarks_2d"], lab["cam0.landmarks_2d_fixed"]
        assert np.array_equal(two_d[:, 17:60], fixed[:, 17:60])
        assert np.abs(two_d[:, 60:] - fixed[:, 60:]).max() < 2.0
        assert lab["cam0.K"].shape == (t, 3, 3)
    exr, names = read_image(seq / "cam0" / "frame_00000.exr")
    assert names[:5] == ("R", "G", "B", "A", "depth") and exr.shape[:2] == (48, 48)
    seg, _ = read_image(seq / "cam0" / "seg_00000.png")
    depth16, _ = read_image(seq / "cam0" / "depth_00000.png")
    # Depth is set exactly where the segmentation says a surface was hit.
    assert np.array_equal(seg[..., 0] > 0, depth16[..., 0] > 0)
    assert np.allclose(depth16[..., 0] * 1e-4, exr[..., 4], atol=1e-4 / 2 + 1e-7)


def test_loader_returns_frames_and_windows(reference_run):
    _, root = reference_run
    ds = FaceDataset(root, passes=("rgb", "depth", "seg"), vertices=True)
    rows = DatasetLayout(root).read_manifest()
    assert len(ds) == sum(r["n_frames"] for r in rows)
    item = ds[0]
    assert item["rgb"].shape == (3, 48, 48) and 0 <= float(item["rgb"].min()) and float(item["rgb"].max()) <= 1
    assert item["landmarks_2d"].shape == (68, 2) and item["vertices"].shape[1] == 3
    assert item["landmarks_2d_fixed"].shape == (68, 2) and item["landmarks_visible_fixed"].shape == (68,)
    win = FaceDataset(root, window=2, passes=("seg",))
    assert win[0]["seg"].shape == (2, 48, 48)


def test_same_recipe_twice_is_identical(reference_run, tmp_path):
    recipe, root = reference_run
    # The second run renders on this process and one spawned worker (1 render thread each): the
    # result must not depend on it, and both processes must have rendered.
    assert main(["run", str(recipe), "--out", str(tmp_path), "--workers", "2", "--no-progress"]) == 0
    for i in range(3):
        _same_sequence(root / f"seq_{i:06d}", tmp_path / "rigrun" / f"seq_{i:06d}")
    pids = {json.loads((tmp_path / "rigrun" / f"seq_{i:06d}" / "meta.json").read_text())["rendered_by"]["pid"]
            for i in range(3)}
    assert len(pids) == 2 and os.getpid() in pids, pids
    assert (tmp_path / "rigrun" / "manifest.jsonl").read_text().count("\n") == 3


def test_meta_records_where_the_time_went(reference_run):
    """Per-stage seconds (summed over frames) lie inside the sequence's render-and-write time."""
    _, root = reference_run
    timing = json.loads((root / "seq_000000" / "meta.json").read_text())["timing_s"]
    stages = ("upload", "rgb", "labels", "post", "write")
    assert all(timing[k] > 0 for k in stages + ("decode", "scene_build"))
    assert sum(timing[k] for k in stages) <= timing["render_and_write"]
    assert timing["rgb"] > timing["post"]


def test_skin_maps_follow_the_image_size(reference_run):
    """Unset ``render.skin_texels``: the maps' resolution comes from the image size, recorded with the scene."""
    recipe, root = reference_run
    side = max(yaml.safe_load(recipe.read_text())["render"][k] for k in ("width", "height"))
    scene = json.loads((root / "seq_000000" / "meta.json").read_text())["scene"]
    assert scene["skin_texels"] == texels_for(side) < 1024


def test_randomized_scenes_meter_on_the_face(reference_run):
    """Sampled scenes expose for the face (render.exposure): the metered EV of each camera is recorded."""
    _, root = reference_run
    for seq in sorted(root.glob("seq_*")):
        scene = json.loads((seq / "meta.json").read_text())["scene"]
        assert scene["metering"] == "face" and abs(scene["metered_ev"]["cam0"]) <= 4.0


def test_bad_thread_count_exits_2(reference_run, tmp_path, capsys):
    recipe, _ = reference_run
    assert main(["run", str(recipe), "--out", str(tmp_path / "o"), "--threads", "0", "--no-progress"]) == 2
    assert "--threads" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def _kill_run(recipe: Path, out: Path, delay_s: float | None) -> list[int]:
    """Start `augment run` in a child, SIGKILL it after ``delay_s`` (None: at the first commit)."""
    cmd = [sys.executable, "-m", "augment.cli", "run", str(recipe), "--out", str(out), "--no-progress"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    layout = DatasetLayout(out / "rigrun")
    start, deadline = time.time(), time.time() + 240
    while time.time() < deadline and proc.poll() is None:
        if (delay_s is None and layout.committed()) or (delay_s is not None and time.time() - start > delay_s):
            break
        time.sleep(0.02)
    if proc.poll() is not None:
        pytest.fail(f"the run ended (exit {proc.returncode}) before it could be killed; make the recipe longer")
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    return layout.committed()


@pytest.mark.parametrize("seed", [None, 1, 2])
def test_sigkill_then_resume_equals_uninterrupted(reference_run, tmp_path, seed):
    recipe, root = reference_run
    out = tmp_path / "killed"
    # None: right after the first commit; otherwise at a random moment between start-up and the end
    # (the uninterrupted run takes about 4 s here, most of it importing and loading).
    delay = None if seed is None else float(np.random.default_rng(seed).uniform(0.5, 3.5))
    kept = _kill_run(recipe, out, delay)
    layout = DatasetLayout(out / "rigrun")
    if seed is None:
        assert 1 <= len(kept) < 3, "the run finished before it could be killed; make the recipe longer"
    # Nothing partial is visible under a final name; leftovers are hidden temp folders only.
    if layout.root.exists():
        for p in layout.root.iterdir():
            assert p.name.startswith(".") or p.is_file() or (p / "meta.json").is_file(), p
        for i in kept:
            _same_sequence(root / f"seq_{i:06d}", layout.sequence_dir(i))
    if kept:
        # Without --resume an existing dataset is refused rather than overwritten.
        assert main(["run", str(recipe), "--out", str(out), "--no-progress"]) == 2
    assert main(["run", str(recipe), "--out", str(out), "--resume", "--no-progress"]) == 0
    assert layout.committed() == [0, 1, 2]
    assert not [p for p in layout.root.iterdir() if p.name.startswith(".tmp-")]
    for i in range(3):
        _same_sequence(root / f"seq_{i:06d}", layout.sequence_dir(i))


def _spawned_workers(pid: int) -> list[int]:
    """Pids of the multiprocessing workers spawned by process ``pid`` (not its resource tracker)."""
    children = Path(f"/proc/{pid}/task/{pid}/children").read_text().split()
    return [int(c) for c in children if b"spawn_main" in Path(f"/proc/{c}/cmdline").read_bytes()]


def test_a_killed_worker_is_a_clear_error_and_resume_completes(reference_run, tmp_path):
    """SIGKILL of the spawned worker (as the OOM killer would): this process ends its own sequence,
    exits 2 with a one-line message that says how to finish, and --resume gives the same dataset."""
    recipe, root = reference_run
    out = tmp_path / "worker_killed"
    cmd = [sys.executable, "-m", "augment.cli", "run", str(recipe), "--out", str(out), "--workers", "2", "--no-progress"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 60
    while time.time() < deadline and proc.poll() is None and not _spawned_workers(proc.pid):
        time.sleep(0.02)
    workers = _spawned_workers(proc.pid) if proc.poll() is None else []
    assert workers, "the run ended before its worker could be killed"
    os.kill(workers[0], signal.SIGKILL)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 2, err
    assert "worker process died" in err and "--resume" in err and "Traceback" not in err, err
    assert main(["run", str(recipe), "--out", str(out), "--resume", "--no-progress"]) == 0
    for i in range(3):
        _same_sequence(root / f"seq_{i:06d}", DatasetLayout(out / "rigrun").sequence_dir(i))


def test_sigkill_of_the_main_process_takes_its_workers_and_resume_completes(tmp_path, perf_dir):
    """`kill -9` of `augment run --workers 2` (the process, not its group): no spawned worker
    outlives it (re-parented, it would go on rendering and committing), and --resume finishes."""
    import psutil

    recipe = _recipe(tmp_path, perf_dir)
    out = tmp_path / "main_killed"
    cmd = [sys.executable, "-m", "augment.cli", "run", str(recipe), "--out", str(out), "--workers", "2", "--no-progress"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    deadline = time.time() + 60
    while time.time() < deadline and proc.poll() is None and not _spawned_workers(proc.pid):
        time.sleep(0.02)
    workers = [psutil.Process(pid) for pid in (_spawned_workers(proc.pid) if proc.poll() is None else [])]
    assert workers, "the run ended before a worker was spawned"
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    try:
        _, alive = psutil.wait_procs(workers, timeout=20)
        alive = [w for w in alive if w.status() != psutil.STATUS_ZOMBIE]
        assert not alive, f"workers {[w.pid for w in alive]} outlived the killed run (parent now {alive[0].ppid()})"
    finally:  # an orphan must not outlive the test either
        if _group_alive(proc.pid):
            os.killpg(proc.pid, signal.SIGKILL)
    assert main(["run", str(recipe), "--out", str(out), "--resume", "--no-progress"]) == 0
    assert DatasetLayout(out / "rigrun").committed() == [0, 1, 2]
    assert main(["verify", str(out / "rigrun")]) == 0


def _group_alive(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    return True


@pytest.mark.parametrize("change, field", [
    ({"render": {"width": 0}}, "render.width"),
    ({"bogus": True}, "bogus"),
    ({"name": "../escape"}, "name"),
    ({"performance": {"source": "sample"}}, "decoder"),
    ({"scene": {"ranges": {"yaw": [0, 1]}}}, "scene.ranges"),
])
def test_bad_recipe_exits_2_and_writes_nothing(tmp_path, perf_dir, capsys, change, field):
    recipe = _recipe(tmp_path, perf_dir, **change)
    out = tmp_path / "out"
    assert main(["run", str(recipe), "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert field in err and "Traceback" not in err
    assert not out.exists()


def test_inspect_preview_and_exports(reference_run, tmp_path):
    import tarfile

    _, root = reference_run
    rows = DatasetLayout(root).read_manifest()
    n_images = sum(r["n_frames"] for r in rows)
    assert main(["inspect", str(root), "--plot", str(tmp_path / "cov.png"), "--json"]) == 0
    cov, _ = read_image(tmp_path / "cov.png")
    assert cov.shape[0] > 100 and cov.std() > 0
    assert main(["preview", str(root), "--out", str(tmp_path / "pv"), "--frames", "2"]) == 0
    sheet, _ = read_image(tmp_path / "pv" / "contact_sheet.png")
    assert sheet.shape[:2] == (48 * 3, 48 * 2)
    import imageio.v3 as iio

    video = iio.imread(tmp_path / "pv" / "seq_000000_cam0.mp4")
    assert video.shape[0] == rows[0]["n_frames"] and video.shape[1:3] == (48, 48)
    assert main(["export", "webdataset", str(root), "--out", str(tmp_path / "wds"), "--shard-size", "2"]) == 0
    shards = sorted((tmp_path / "wds").glob("shard-*.tar"))
    assert len(shards) == -(-n_images // 2)
    names = [m for s in shards for m in tarfile.open(s).getnames()]
    keys = {n.split(".", 1)[0] for n in names}  # WebDataset's key: the name up to its first dot
    assert len(keys) == n_images and len([n for n in names if n.endswith(".png")]) == n_images * 4
    assert main(["export", "coco", str(root), "--out", str(tmp_path / "coco.json")]) == 0
    coco = json.loads((tmp_path / "coco.json").read_text())
    assert len(coco["images"]) == len(coco["annotations"]) == n_images
    ann, img = coco["annotations"][0], coco["images"][0]
    assert len(ann["keypoints"]) == 68 * 3 and img["width"] == 48 and img["height"] == 48
    with np.load(root / "seq_000000" / "labels.npz") as lab:
        vis = lab["cam0.landmarks_visible"][0]
        shown = np.asarray(ann["keypoints"]).reshape(68, 3)
        inside = lab["cam0.landmarks_in_frame"][0]
        assert np.allclose(shown[inside, :2], lab["cam0.landmarks_2d"][0][inside], atol=1e-3)  # the 2D convention
        x0, y0, x1, y1 = lab["cam0.face_box_landmarks"][0]
        assert np.allclose(ann["bbox"], [x0, y0, x1 - x0, y1 - y0])
        assert [v for v in ann["keypoints"][2::3]] == [2 if x else int(f) for x, f in
                                                       zip(vis, lab["cam0.landmarks_in_frame"][0])]


def test_bad_checkpoint_with_workers_fails_before_writing_and_leaves_no_workers(reference_run, tmp_path, capsys):
    """Workers start loading while the main process checks the inputs; when that check fails, the
    error is the main process's own message and the workers are gone when `run` returns."""
    import multiprocessing as mp

    recipe, _ = reference_run
    bad = tmp_path / "no_such_checkpoint"
    args = ["run", str(recipe), "--out", str(tmp_path / "o"), "--workers", "2", "--no-progress",
            "--set", "decoder=model", "--set", f"checkpoint={bad}"]
    assert main(args) == 2
    assert str(bad) in capsys.readouterr().err
    assert not (tmp_path / "o").exists()
    assert mp.active_children() == []


def _stats(folder: Path) -> dict[str, tuple[int, int, bytes]]:
    """(inode, mtime ns, bytes) of every file under ``folder``: the same means not rewritten."""
    return {str(p.relative_to(folder)): (p.stat().st_ino, p.stat().st_mtime_ns, p.read_bytes())
            for p in sorted(folder.rglob("*")) if p.is_file()}


def test_resume_with_more_sequences_grows_the_dataset(reference_run, tmp_path, perf_dir, capsys):
    """--resume --set sequences=3 on a 2-sequence dataset renders only sequence 2; sequences 0 and 1
    are not touched (same inode, mtime and bytes) and all three equal a 3-sequence run's."""
    recipe, root = reference_run
    out = tmp_path / "grow"
    assert main(["run", str(recipe), "--out", str(out), "--no-progress", "--set", "sequences=2"]) == 0
    layout = DatasetLayout(out / "rigrun")
    before = {i: _stats(layout.sequence_dir(i)) for i in (0, 1)}
    assert main(["run", str(recipe), "--out", str(out), "--no-progress", "--set", "sequences=3", "--resume"]) == 0
    assert layout.committed() == [0, 1, 2] and len(layout.read_manifest()) == 3
    for i in (0, 1):
        assert _stats(layout.sequence_dir(i)) == before[i], f"sequence {i} was rewritten"
    for i in range(3):
        _same_sequence(root / f"seq_{i:06d}", layout.sequence_dir(i))
    assert "sequences: 3" in (layout.root / "resolved.yaml").read_text()
    assert main(["verify", str(layout.root)]) == 0
    capsys.readouterr()
    # shrinking, or any other change, is still another recipe
    for change, expect in (("sequences=2", "grow, not shrink"), ("seed=8", "different recipe")):
        assert main(["run", str(recipe), "--out", str(out), "--no-progress", "--set", change, "--resume"]) == 2
        assert expect in capsys.readouterr().err
    assert layout.committed() == [0, 1, 2]


def test_overwrite_replaces_a_dataset_of_another_recipe(tmp_path, perf_dir, capsys):
    recipe = _recipe(tmp_path, perf_dir, sequences=2)
    out = tmp_path / "ow"
    layout = DatasetLayout(out / "rigrun")
    assert main(["run", str(recipe), "--out", str(out), "--no-progress"]) == 0
    other = ["--set", "seed=8", "--set", "sequences=1"]
    assert main(["run", str(recipe), "--out", str(out), "--no-progress", *other]) == 2
    assert "--overwrite" in capsys.readouterr().err
    assert main(["run", str(recipe), "--out", str(out), "--no-progress", "--overwrite", "--resume", *other]) == 2
    assert main(["run", str(recipe), "--out", str(out), "--no-progress", "--overwrite", *other]) == 0
    assert "replaced the dataset" in capsys.readouterr().out
    assert layout.committed() == [0] and "seed: 8" in (layout.root / "resolved.yaml").read_text()
    assert main(["verify", str(layout.root)]) == 0
    assert [p.name for p in out.iterdir()] == ["rigrun"], "the replaced dataset was left beside it"
    # a folder that is not a dataset is never removed
    stranger = tmp_path / "s" / "rigrun"
    stranger.mkdir(parents=True)
    (stranger / "notes.txt").write_text("mine")
    assert main(["run", str(recipe), "--out", str(tmp_path / "s"), "--no-progress", "--overwrite"]) == 2
    assert "not a dataset" in capsys.readouterr().err and (stranger / "notes.txt").read_text() == "mine"


def test_dry_run_plans_few_sequences_in_full_and_counts_all(tmp_path, perf_dir, capsys, monkeypatch):
    """--dry-run of 300 sequences plans 20 in full; its frame total and source counts equal those of
    full plans of all 300."""
    import collections

    import augment.run.pipeline as pipeline
    from augment.commands.run import load_recipe

    recipe = _recipe(tmp_path, perf_dir, sequences=300)
    calls = []
    real_plan = pipeline.plan
    monkeypatch.setattr(pipeline, "plan", lambda ctx, i: calls.append(i) or real_plan(ctx, i))
    capsys.readouterr()
    assert main(["run", str(recipe), "--out", str(tmp_path / "o"), "--dry-run"]) == 0
    last = capsys.readouterr().out.strip().splitlines()[-1]
    assert calls == list(range(20)) and not (tmp_path / "o").exists()
    r, _, base = load_recipe(str(recipe), [])
    ctx = pipeline.RunContext.load(r, base)
    plans = [real_plan(ctx, i) for i in range(300)]
    sources = collections.Counter(p.performance.source for p in plans)
    mix = ", ".join(f"{n} {k}" for k, n in sorted(sources.items()))
    assert f"300 sequence(s) ({mix}), {sum(p.n_frames for p in plans)} frame(s) per camera" in last, last
