"""Sim-to-real table: the same landmark network (augment.eval, 3.35 M parameters) trained on our
renders under several settings, on real HELEN-train photographs, and on renders then fine-tuned on
HELEN train; inter-ocular NME, failure rate and AUC on HELEN test and AFW separately. Prints a
markdown table and writes JSON (the aggregate metrics only) into the run folder, outside the
repository's committed files: the real photographs are licensed for research only.

    python benchmarks/eval/sim2real.py [--rows synthetic,real,finetune,fixed_labels,frames_500,...] \
        [--feature NAME=KEY=VALUE ...] [--box landmarks|detector --detector-boxes FILE] \
        [--sequences 130] [--no-render] [--steps 1500] [--finetune-steps 400] [--size 128] [--batch 32] \
        [--device auto] [--seed 0] [--out runs/sim2real]

Rows (``--rows``, comma-separated; default ``synthetic,real,finetune``; every ``--feature`` NAME is
added when not listed). Each row trains ``--steps`` steps of ``--batch`` from scratch (the
fine-tune ``--finetune-steps``), its samples and minutes in the table:
- ``synthetic``: every frame of datasets_out/sim2real (recipes/sim2real.yaml, ``--sequences``
  sequences; reused as it is with ``--no-render``), ``--labels landmarks_2d``;
- ``real``: the 870 HELEN-train photographs;
- ``finetune``: the synthetic row's network, then HELEN train;
- ``fixed_labels``: as ``synthetic`` with ``--labels landmarks_2d_fixed`` (the other label convention);
- ``frames_N``: as ``synthetic`` on N of its frames (``--max-frames N``: a fixed, nested subset);
- NAME of ``--feature NAME=KEY=VALUE`` (repeatable; one NAME's overrides add up): as ``synthetic``
  on datasets_out/sim2real_NAME, recipes/sim2real.yaml rendered with ``--set KEY=VALUE``, e.g.
  ``--feature hair=scene.ranges.hair.probability=0.5``, ``--feature no_body=scene.ranges.body.probability=0``,
  ``--feature no_accessories=scene.ranges.accessories.glasses=0 --feature no_accessories=scene.ranges.accessories.headwear=0``.
``--box detector`` evaluates through ``--detector-boxes`` (benchmarks/eval/detect_boxes.py), mapped
onto the landmark box by the map fitted on HELEN train, for every row; the table adds the miss rate.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))

from augment.cli import main  # noqa: E402
from augment.dataset.layout import DatasetLayout  # noqa: E402
from augment.io.paths import atomic_path  # noqa: E402

REAL = Path(os.environ.get("AUGMENT_SHARED", REPO.parent / "shared")) / "real-faces"
SETS = ("helen_test", "afw")
COLUMNS = ("nme_inter_ocular", "failure_rate_10", "auc_8", "auc_10", "nme_inter_pupil", "nme_box_diagonal",
           "n_faces", "n_images", "miss_rate", "failure_rate_10_with_misses")
FIXED = ("synthetic", "real", "finetune", "fixed_labels")


@dataclass
class RunSpec:
    """One ``augment eval sim2real`` run and the table rows its stages give."""

    name: str
    """Its folder under --out."""
    dataset: str | None = None
    """Dataset name under datasets_out (None: real photographs only)."""
    extra: list[str] = field(default_factory=list)
    """More arguments of ``augment eval sim2real``."""
    rows: dict[str, str] = field(default_factory=dict)
    """Stage -> row label."""
    data: str = ""
    """What the synthetic stage trains on, for the table."""


def parse_features(values: list[str]) -> dict[str, list[str]]:
    """``NAME=KEY=VALUE`` strings -> {NAME: ["KEY=VALUE", ...]}."""
    out: dict[str, list[str]] = {}
    for v in values:
        name, _, kv = v.partition("=")
        if not re.fullmatch(r"[a-z0-9_]+", name) or "=" not in kv or name in FIXED or name.startswith("frames_"):
            raise SystemExit(f"--feature {v!r}: expected NAME=KEY=VALUE, NAME of a-z, 0-9, _ and not a fixed row")
        out.setdefault(name, []).append(kv)
    return out


def plan(rows: list[str], features: dict[str, list[str]]) -> list[RunSpec]:
    """The runs that give ``rows`` (``synthetic`` and ``finetune`` share one)."""
    rows = rows + [f for f in features if f not in rows]
    unknown = [r for r in rows if r not in FIXED and r not in features and not re.fullmatch(r"frames_[1-9]\d*", r)]
    if unknown:
        raise SystemExit(f"--rows: unknown {unknown}; expected {list(FIXED)}, frames_N or a --feature NAME")
    runs = []
    if "synthetic" in rows or "finetune" in rows:
        spec = RunSpec("synthetic", "sim2real", data="sim2real, landmarks_2d, every frame")
        spec.rows = {s: lbl for s, lbl in (("synthetic", "synthetic only"), ("finetune", "synthetic, then HELEN train"))
                     if s in rows}
        if "finetune" in rows:
            spec.extra = ["--real-train", str(REAL / "helen_train")]
        runs.append(spec)
    if "real" in rows:
        runs.append(RunSpec("real", None, ["--real-train", str(REAL / "helen_train")], {"real": "HELEN train only"},
                            "HELEN train"))
    for r in rows:
        if r == "fixed_labels":
            runs.append(RunSpec(r, "sim2real", ["--labels", "landmarks_2d_fixed"], {"synthetic": "fixed labels"},
                                "sim2real, landmarks_2d_fixed"))
        elif r.startswith("frames_"):
            n = r.split("_")[1]
            runs.append(RunSpec(r, "sim2real", ["--max-frames", n], {"synthetic": f"{n} frames"},
                                f"sim2real, landmarks_2d, {n} frames"))
        elif r in features:
            runs.append(RunSpec(f"feature_{r}", f"sim2real_{r}", [], {"synthetic": r},
                                f"sim2real_{r} ({', '.join(features[r])})"))
    return runs


def render(name: str, sequences: int, sets: list[str]) -> Path:
    """datasets_out/<name> from recipes/sim2real.yaml with ``sets`` (resumed where it is partly there)."""
    cmd = [sys.executable, "-m", "augment.cli", "run", str(REPO / "recipes" / "sim2real.yaml"), "--set",
           f"sequences={sequences}", "--set", f"name={name}", "--out", str(REPO / "datasets_out"), "--resume",
           "--no-progress"]
    for kv in sets:
        cmd += ["--set", kv]
    subprocess.run(cmd, check=True, cwd=REPO, env=dict(os.environ, PYTHONPATH=str(REPO)))
    return REPO / "datasets_out" / name


def reuse(root: Path) -> Path:
    """The dataset as it is; a run stopped part-way has committed sequences but no manifest yet."""
    layout = DatasetLayout(root)
    if not layout.manifest.is_file():
        if not root.is_dir():
            raise SystemExit(f"--no-render: {root} does not exist; render it first (run without --no-render)")
        print(f"{root}: {layout.rebuild_manifest()} committed sequence(s), manifest rebuilt")
    return root


def box_args(args: argparse.Namespace) -> list[str]:
    if args.box == "landmarks":
        return []
    if not args.detector_boxes:
        raise SystemExit("--box detector needs --detector-boxes FILE (benchmarks/eval/detect_boxes.py)")
    return ["--box", "detector", "--detector-boxes", args.detector_boxes, "--box-fit", str(REAL / "helen_train")]


def eval_run(out: Path, args: argparse.Namespace, spec: RunSpec, dataset: Path | None) -> dict:
    cmd = ["eval", "sim2real", "--real", str(REAL / SETS[0]), "--real", str(REAL / SETS[1]), "--out", str(out),
           "--steps", str(args.steps), "--finetune-steps", str(args.finetune_steps), "--size", str(args.size),
           "--batch", str(args.batch), "--device", args.device, "--seed", str(args.seed), "--no-progress", *spec.extra,
           *box_args(args)]
    if dataset is not None:
        cmd += ["--dataset", str(dataset)]
    if main(cmd) != 0:
        raise SystemExit(f"augment {' '.join(cmd)} failed")
    return json.loads((out / "report.json").read_text())


def rows_of(report: dict, spec: RunSpec) -> list[dict]:
    rows = []
    for t in report["training"]:
        if t["stage"] not in spec.rows:
            continue
        data = "HELEN train" if t["stage"] == "finetune" else spec.data
        row = {"row": spec.rows[t["stage"]], "run": spec.name, "data": data, "samples": t["samples"],
               "steps": t["steps"], "batch": t["batch"], "train_s": round(t["seconds"], 1)}
        for s in SETS:
            m = report["results"][t["stage"]][s]
            row[s] = {k: m[k] for k in COLUMNS} | {"regions": m["nme_regions"]}
        rows.append(row)
    return rows


def table(rows: list[dict], detector: bool) -> str:
    head = "NME / FR@10 / AUC@8" + (" / miss" if detector else "")
    out = [f"| row | trained on | samples | steps × batch | train min | HELEN test {head} | AFW {head} |",
           "|---|---|---|---|---|---|---|"]
    for r in rows:
        cells = [f"{r[s]['nme_inter_ocular'] * 100:.2f} % / {r[s]['failure_rate_10'] * 100:.1f} % / "
                 f"{r[s]['auc_8']:.3f}" + (f" / {r[s]['miss_rate'] * 100:.1f} %" if detector else "") for s in SETS]
        out.append(f"| {r['row']} | {r['data']} | {r['samples']} | {r['steps']} × {r['batch']} | "
                   f"{r['train_s'] / 60:.1f} | {cells[0]} | {cells[1]} |")
    return "\n".join(out)


def parse() -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--rows", default="synthetic,real,finetune", help="comma-separated rows (see the docstring)")
    p.add_argument("--feature", action="append", default=[], metavar="NAME=KEY=VALUE",
                   help="a row NAME trained on recipes/sim2real.yaml rendered with --set KEY=VALUE (repeatable)")
    p.add_argument("--box", default="landmarks", choices=["landmarks", "detector"], help="evaluation crop box")
    p.add_argument("--detector-boxes", help="boxes file of benchmarks/eval/detect_boxes.py, for --box detector")
    p.add_argument("--sequences", type=int, default=130, help="sequences of recipes/sim2real.yaml to render")
    p.add_argument("--no-render", action="store_true", help="reuse datasets_out/sim2real* as they are")
    p.add_argument("--steps", type=int, default=1500)
    p.add_argument("--finetune-steps", type=int, default=400)
    p.add_argument("--size", type=int, default=128)
    p.add_argument("--batch", type=int, default=32)
    p.add_argument("--device", default="auto", choices=["auto", "cpu", "cuda"])
    p.add_argument("--seed", type=int, default=0, help="training seed of every row (repeat a row to see its spread)")
    p.add_argument("--out", default=str(REPO / "runs" / "sim2real"))
    return p.parse_args()


def run() -> None:
    args = parse()
    if not REAL.is_dir():
        raise SystemExit(f"real photographs not found at {REAL} (set AUGMENT_SHARED)")
    features = parse_features(args.feature)
    runs, out = plan([r for r in args.rows.split(",") if r], features), Path(args.out)
    box_args(args)  # a missing --detector-boxes fails before any rendering
    datasets, rows, reports = {}, [], []
    for spec in runs:
        if spec.dataset is not None and spec.dataset not in datasets:
            t0 = time.perf_counter()
            sets = features.get(spec.dataset.removeprefix("sim2real_"), []) if spec.dataset != "sim2real" else []
            path = reuse(REPO / "datasets_out" / spec.dataset) if args.no_render else \
                render(spec.dataset, args.sequences, sets)
            datasets[spec.dataset] = {"path": str(path), "set": sets, "render_s": round(time.perf_counter() - t0, 1)}
        report = eval_run(out / spec.name, args, spec, Path(datasets[spec.dataset]["path"]) if spec.dataset else None)
        rows += rows_of(report, spec)
        reports.append(report)
    result = {"command": " ".join(sys.argv), "seed": args.seed, "datasets": datasets, "network": reports[0]["network"],
              "device": reports[0]["device"], "box_protocol": reports[0]["box_protocol"], "rows": rows}
    with atomic_path(out / "sim2real.json") as tmp:
        tmp.write_text(json.dumps(result, indent=2))
    print(table(rows, args.box == "detector"))
    print(f"(JSON: {out / 'sim2real.json'}; CED plots and contact sheets in {out}/*/)")


if __name__ == "__main__":
    run()
