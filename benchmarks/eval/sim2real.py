"""Sim-to-real table: the same landmark network (augment.eval, 3.35 M parameters) trained on our
renders, on real HELEN-train photographs, and on renders then fine-tuned on HELEN train; inter-ocular
NME, failure rate and AUC on HELEN test and AFW separately. Prints a table and writes JSON (the
aggregate metrics only) into the run folder, outside the repository's committed files: the real
photographs are licensed for research only.

    python benchmarks/eval/sim2real.py [--sequences 130] [--steps 1500] [--finetune-steps 400] [--size 128] \
        [--batch 32] [--device auto] [--no-render] [--out runs/sim2real]

Rows and their budgets:
- synthetic: ``--steps`` steps of ``--batch`` on every frame of datasets_out/sim2real (rendered from
  recipes/sim2real.yaml with ``--sequences`` sequences, or reused as it is with ``--no-render``);
- real: the same network and ``--steps`` on the 870 HELEN-train photographs;
- synthetic + fine-tune: the synthetic row's network, then ``--finetune-steps`` on HELEN train.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))

from augment.cli import main  # noqa: E402
from augment.dataset.layout import DatasetLayout  # noqa: E402
from augment.io.paths import atomic_path  # noqa: E402

REAL = Path(os.environ.get("AUGMENT_SHARED", REPO.parent / "shared")) / "real-faces"
SETS = ("helen_test", "afw")
COLUMNS = ("nme_inter_ocular", "failure_rate_10", "auc_8", "auc_10", "nme_inter_pupil", "nme_box_diagonal")


def render(sequences: int) -> Path:
    """datasets_out/sim2real from recipes/sim2real.yaml (resumed where it is partly there)."""
    cmd = [sys.executable, "-m", "augment.cli", "run", str(REPO / "recipes" / "sim2real.yaml"), "--set",
           f"sequences={sequences}", "--out", str(REPO / "datasets_out"), "--resume", "--no-progress"]
    subprocess.run(cmd, check=True, cwd=REPO, env=dict(os.environ, PYTHONPATH=str(REPO)))
    return REPO / "datasets_out" / "sim2real"


def reuse(root: Path) -> Path:
    """The dataset as it is; a run stopped part-way has committed sequences but no manifest yet."""
    layout = DatasetLayout(root)
    if not layout.manifest.is_file():
        print(f"{root}: {layout.rebuild_manifest()} committed sequence(s), manifest rebuilt")
    return root


def eval_run(out: Path, args: argparse.Namespace, dataset: Path | None) -> dict:
    cmd = ["eval", "sim2real", "--real", str(REAL / SETS[0]), "--real", str(REAL / SETS[1]),
           "--real-train", str(REAL / "helen_train"), "--out", str(out), "--steps", str(args.steps),
           "--finetune-steps", str(args.finetune_steps), "--size", str(args.size), "--batch", str(args.batch),
           "--device", args.device, "--no-progress"]
    if dataset is not None:
        cmd += ["--dataset", str(dataset)]
    if main(cmd) != 0:
        raise SystemExit(f"augment {' '.join(cmd)} failed")
    return json.loads((out / "report.json").read_text())


def rows_of(report: dict, names: dict[str, str]) -> list[dict]:
    rows = []
    for t in report["training"]:
        row = {"row": names[t["stage"]], "samples": t["samples"], "steps": t["steps"], "batch": t["batch"],
               "train_s": round(t["seconds"], 1)}
        for s in SETS:
            m = report["results"][t["stage"]][s]
            row[s] = {k: m[k] for k in COLUMNS} | {"regions": m["nme_regions"], "n_faces": m["n_faces"]}
        rows.append(row)
    return rows


def table(rows: list[dict]) -> str:
    out = ["| trained on | samples | steps × batch | train min | HELEN test NME / FR@10 / AUC@8 | AFW NME / FR@10 / AUC@8 |",
           "|---|---|---|---|---|---|"]
    for r in rows:
        cells = [f"{r[s]['nme_inter_ocular'] * 100:.2f} % / {r[s]['failure_rate_10'] * 100:.1f} % / "
                 f"{r[s]['auc_8']:.3f}" for s in SETS]
        out.append(f"| {r['row']} | {r['samples']} | {r['steps']} × {r['batch']} | {r['train_s'] / 60:.1f} | "
                   f"{cells[0]} | {cells[1]} |")
    return "\n".join(out)


def parse() -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sequences", type=int, default=130, help="sequences of recipes/sim2real.yaml to render")
    p.add_argument("--no-render", action="store_true", help="reuse datasets_out/sim2real as it is")
    p.add_argument("--steps", type=int, default=1500)
    p.add_argument("--finetune-steps", type=int, default=400)
    p.add_argument("--size", type=int, default=128)
    p.add_argument("--batch", type=int, default=32)
    p.add_argument("--device", default="auto", choices=["auto", "cpu", "cuda"])
    p.add_argument("--out", default=str(REPO / "runs" / "sim2real"))
    return p.parse_args()


def run() -> None:
    args = parse()
    if not REAL.is_dir():
        raise SystemExit(f"real photographs not found at {REAL} (set AUGMENT_SHARED)")
    out = Path(args.out)
    t0 = time.perf_counter()
    data = reuse(REPO / "datasets_out" / "sim2real") if args.no_render else render(args.sequences)
    render_s = time.perf_counter() - t0
    synth = eval_run(out / "synthetic", args, data)
    real = eval_run(out / "real", args, None)
    rows = rows_of(synth, {"synthetic": "synthetic only", "finetune": "synthetic, then HELEN train"})
    rows = rows_of(real, {"real": "HELEN train only"}) + rows
    result = {"command": " ".join(sys.argv), "render_s": round(render_s, 1), "dataset": str(data),
              "network": synth["network"], "device": synth["device"], "rows": rows}
    with atomic_path(out / "sim2real.json") as tmp:
        tmp.write_text(json.dumps(result, indent=2))
    print(table(rows))
    print(f"(JSON: {out / 'sim2real.json'}; CED plots and contact sheets in {out}/*/)")


if __name__ == "__main__":
    run()
