"""Realism gate: does a face detector trained only on real photographs find the rendered faces?

Renders a fixed frame set (every scene template, both rigs, head yaw up to 60 degrees, randomised
scenes and identities from fixed seeds) with the augment package, writes the PNGs, then runs
MediaPipe face detection (0.10.14, its bundled BlazeFace short- and full-range models) in a separate
virtual environment and reports the detection rate per rig, template and |yaw| bin (0-30, 30-60).
A frame counts as detected when a detection with score >= 0.5 has its centre inside the rendered
face's landmark box (so a "face" found in the background does not count). Both models are
reported; the full-range one is the stricter (it misses most built-in heads past 30 degrees today).
``--detect-only`` reruns detection on frames already rendered under the label.

    python3 -m venv V && V/bin/pip install mediapipe==0.10.14 "numpy<2" opencv-python-headless
    PYTHONPATH=. python3 benchmarks/render/realism.py --label before --venv V
    python3 benchmarks/render/realism.py --table      # the ablation table of every saved label

Defaults: 160 px, 8 spp (denoised where the template denoises), 2 sequences x 8 yaws per rig and
template (7 templates x 2 rigs x 16 = 224 frames; 112 without ICT). ICT is used when
``$AUGMENT_ICT_PATH`` or ../shared/ict-facekit is found.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
SHARED = Path(os.environ.get("AUGMENT_SHARED", REPO.parent / "shared"))
YAWS = (0.0, 8.0, 16.0, 24.0, 34.0, 42.0, 50.0, 58.0)  # |yaw|; the sign alternates per frame and sequence
BINS = ((0.0, 30.0), (30.0, 60.0))
SEQUENCES = 2


def _rigs() -> dict:
    from augment.rig.builtin import builtin_rig
    from augment.rig.ict import ict_rig

    rigs = {"builtin": builtin_rig()}
    ict = os.environ.get("AUGMENT_ICT_PATH") or (SHARED / "ict-facekit" / "ICT-FaceKit-FaceXModel.tar.xz")
    if Path(ict).exists():
        rigs["ict"] = ict_rig(str(ict))
    return rigs


def _expressions(rig, n: int) -> np.ndarray:
    """(n, E) real Live Link frames spread over the 'apfel' take (neutral weights without the data)."""
    take = SHARED / "performances" / "livelinkface-alexdjulin" / "apfel.csv"
    if not take.exists():
        return np.zeros((n, rig.n_expressions), np.float32)
    from augment.perf.livelink import import_take

    w = import_take(take, rig, 30.0).weights
    return w[np.linspace(0, len(w) - 1, n).astype(int)]


def _sequence_scene(template: str, rng: np.random.Generator, size: int, spp: int, ranges):
    """The template with its cameras turned to yaw 0 (the head turns instead), randomised, resized."""
    from augment.scene.model import Camera
    from augment.scene.randomize import randomize_scene
    from augment.scene.templates import load_scene

    sc = load_scene(template)
    cam = sc.cameras[0]
    d = np.subtract(cam.position, cam.target)
    dist = float(np.linalg.norm(d))
    pitch = float(np.degrees(np.arcsin(d[1] / dist)))
    front = dataclasses.replace(cam, position=Camera.orbit(dist, 0.0, pitch, cam.target).position)
    sc = dataclasses.replace(sc, cameras=(front,))
    sc = randomize_scene(sc, rng, ranges)
    cams = tuple(dataclasses.replace(c, width=size, height=size) for c in sc.cameras)
    return dataclasses.replace(sc, cameras=cams, spp=spp)


def _dress(scene, rig, rest: np.ndarray, ranges, seeds: list[int]):
    """Accessories then body, as the dataset pipeline adds them (``augment/run/pipeline.py``); returns the
    scene and what was worn."""
    from augment.scene.assets.accessories import sample_accessories
    from augment.scene.assets.body import dress_scene

    worn, what = sample_accessories(rig, rest, np.asarray(scene.cameras[0].position), scene.material.skin_tone,
                                    ranges.accessories, np.random.default_rng(seeds + [2]))
    scene = dataclasses.replace(scene, attachments=worn) if worn else scene
    scene, body = dress_scene(scene, rig, rest, ranges.body, np.random.default_rng(seeds + [3]))
    return scene, {"accessories": what if worn else None, "body": body is not None}


def render_set(out: Path, size: int, spp: int, sequences: int, overrides: dict, only: dict | None = None) -> list[dict]:
    """Render every frame of the set into ``out`` with the default ``scene.ranges`` updated by ``overrides``
    (e.g. ``{"body": {"probability": 0}}``); returns one record per frame. ``only`` (keys ``rigs``,
    ``templates``: name lists, ``max_yaw``: degrees) keeps a subset; seeds stay those of the full set, so
    the kept frames are the same frames as in a full run."""
    from augment.io.files import write_png
    from augment.render import mitsuba as R
    from augment.run.scene_build import scene_renderer
    from augment.render.labels import euler_to_matrix
    from augment.scene.randomize import SceneRanges
    from augment.scene.templates import template_names

    ranges = SceneRanges.model_validate({**overrides, "yaw_deg": (0.0, 0.0)})
    only = only or {}
    records = []
    for rig_name, rig in _rigs().items():
        if only.get("rigs") and rig_name not in only["rigs"]:
            continue
        expr = _expressions(rig, len(YAWS) * SEQUENCES)  # the same frames whatever ``sequences``
        for t_i, template in enumerate(template_names()):
            if only.get("templates") and template not in only["templates"]:
                continue
            for s in range(sequences):
                rng = np.random.default_rng([23, t_i, s, len(rig_name)])
                scene = _sequence_scene(template, rng, size, spp, ranges)
                ident = rng.normal(0, 0.8, rig.n_identity).astype(np.float32)
                rest = rig.evaluate(ident, None)
                scene, worn = _dress(scene, rig, rest, ranges, [23, t_i, s])
                renderer = scene_renderer(rig, scene, rest_vertices=rest, rng=np.random.default_rng([23, t_i, s, 1]))
                for k, yaw in enumerate(YAWS):
                    if yaw > only.get("max_yaw", 90.0):
                        continue
                    signed = yaw * (1 if (k + s) % 2 == 0 else -1)
                    pose = np.eye(4)
                    pose[:3, :3] = euler_to_matrix(signed, 0.0, 0.0)
                    t0 = time.perf_counter()
                    verts = rig.evaluate(ident, expr[s * len(YAWS) + k])
                    view = renderer.render_frame(verts, pose, frame_index=k)[scene.cameras[0].name]
                    name = f"{rig_name}_{template}_s{s}_y{signed:+03.0f}.png"
                    write_png(out / name, view["rgb8"])
                    records.append({"file": name, "rig": rig_name, "template": template, "sequence": s, "yaw": signed, **worn,
                                    "face_box": [float(x) for x in view["face_bbox"]],
                                    "seconds": time.perf_counter() - t0})
                R.release_caches()
            print(f"{rig_name} {template}: {len(records)} frames so far", flush=True)
    return records


def rates(records: list[dict]) -> dict:
    """Detection rate per rig, template and yaw bin, and per rig and yaw bin over all templates."""
    out: dict = {}
    for model in ("short", "full"):
        table: dict = {}
        for r in records:
            b = next(f"{lo:.0f}-{hi:.0f}" for lo, hi in BINS if abs(r["yaw"]) <= hi)
            for key in (f"{r['rig']}/{r['template']}/{b}", f"{r['rig']}/all/{b}"):
                hit, n, score = table.get(key, (0, 0, 0.0))
                table[key] = (hit + int(r["detected"][model]), n + 1, score + r["scores"][model])
        out[model] = {k: {"rate": h / n, "frames": n, "mean_score": sc / n} for k, (h, n, sc) in sorted(table.items())}
    return out


def print_rates(result: dict, model: str) -> None:
    rt = result["rates"][model]
    rigs = sorted({k.split("/")[0] for k in rt})
    templates = sorted({k.split("/")[1] for k in rt} - {"all"}) + ["all"]
    print(f"label {result['label']}: MediaPipe {model}-range detection rate, |yaw| 0-30 / 30-60 "
          f"({result['frames']} frames, {result['size']} px, {result['spp']} spp)")
    print(f"{'template':<10} " + " ".join(f"{rig + ' 0-30':>13} {rig + ' 30-60':>13}" for rig in rigs))
    for t in templates:
        cells = []
        for rig in rigs:
            for b in ("0-30", "30-60"):
                v = rt.get(f"{rig}/{t}/{b}")
                cells.append(f"{'-' if v is None else format(100 * v['rate'], '.0f') + '%':>13}")
        print(f"{t:<10} " + " ".join(cells))


def ablation_table() -> None:
    """One row per saved label and detector model (by creation time): rate (mean score) over all templates."""
    files = sorted(HERE.glob("realism_*.json"), key=lambda p: json.loads(p.read_text())["created"])
    columns = ("builtin 0-30", "builtin 30-60", "ict 0-30", "ict 30-60")
    print(f"{'label':<24} {'model':<6} " + " ".join(f"{c:>16}" for c in columns))
    for f in files:
        res = json.loads(f.read_text())
        for model in ("full", "short"):
            rt = res["rates"][model]
            cells = [rt.get(f"{rig}/all/{b}") for rig in ("builtin", "ict") for b in ("0-30", "30-60")]
            text = ["-" if c is None else f"{100 * c['rate']:.1f}% ({c['mean_score']:.2f})" for c in cells]
            print(f"{res['label']:<24} {model:<6} " + " ".join(f"{t:>16}" for t in text))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--label", default="current", help="row name; results go to benchmarks/render/realism_<label>.json")
    ap.add_argument("--venv", default=str(Path.home() / ".cache" / "augment-bench" / "venv"),
                    help="virtual environment with mediapipe==0.10.14")
    ap.add_argument("--frames-dir", default="/tmp/augment-realism", help="where the PNGs go (<dir>/<label>/)")
    ap.add_argument("--size", type=int, default=160)
    ap.add_argument("--spp", type=int, default=8)
    ap.add_argument("--sequences", type=int, default=SEQUENCES, choices=(1, 2),
                    help="1: only the first sequence of every cell (the same frames as in a full run), half the set")
    ap.add_argument("--ranges", default="{}", help='JSON overrides of scene.ranges for ablations, e.g. '
                    '\'{"body": {"probability": 0}}\'')
    ap.add_argument("--rigs", default="", help="comma-separated rigs to render (default all), e.g. ict")
    ap.add_argument("--templates", default="", help="comma-separated templates to render (default all); the "
                    "kept frames keep the full set's seeds")
    ap.add_argument("--max-yaw", type=float, default=90.0, help="render only frames with |yaw| <= this (degrees)")
    ap.add_argument("--table", action="store_true", help="print the ablation table of the saved labels and exit")
    ap.add_argument("--detect-only", action="store_true", help="detect on the label's rendered frames again")
    args = ap.parse_args()
    if args.table:
        ablation_table()
        return
    frames = Path(args.frames_dir) / args.label
    frames.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    saved = HERE / f"realism_{args.label}.json"
    if args.detect_only:
        render_s = json.loads(saved.read_text())["render_s"] if saved.exists() else None
    else:
        only = {"rigs": [r for r in args.rigs.split(",") if r], "max_yaw": args.max_yaw,
                "templates": [t for t in args.templates.split(",") if t]}
        records = render_set(frames, args.size, args.spp, args.sequences, json.loads(args.ranges), only)
        render_s = time.perf_counter() - t0
        (frames / "frames.json").write_text(json.dumps(records))
    py = Path(args.venv) / "bin" / "python"
    subprocess.run([str(py), str(HERE / "realism_detect.py"), str(frames / "frames.json")], check=True)
    records = json.loads((frames / "frames.json").read_text())
    result = {"label": args.label, "created": time.time(), "size": args.size, "spp": args.spp, "frames": len(records),
              "sequences": args.sequences, "ranges": json.loads(args.ranges),
              "render_s": render_s, "rates": rates(records),
              "missed": [r["file"] for r in records if not r["detected"]["short"]]}
    from augment.io.paths import atomic_path

    with atomic_path(saved) as tmp:
        tmp.write_text(json.dumps(result, indent=1))
    for model in ("full", "short"):
        print_rates(result, model)
    print(f"render {render_s} s; PNGs in {frames}")


if __name__ == "__main__":
    sys.exit(main())
