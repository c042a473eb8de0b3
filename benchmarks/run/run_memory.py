"""Memory over a long run: resident set size while one process renders 1,000 frames.

    python benchmarks/run/run_memory.py [--recipe recipes/regression.yaml] [--frames 1000] [--json benchmarks/run/run_memory.json]

Renders sequences of the recipe one after another in this process (one Mitsuba scene per sequence,
as a worker does) until ``--frames`` frames are done, sampling RSS after every sequence. Growth is
the RSS at the end relative to the RSS after the first sequence (warm-up: kernels compiled, rig
and model loaded). A leak shows as growth that keeps rising with the frame count, so the growth
over the second half of the frames is reported too: warm-up that the first sequence does not
cover (another scene template's kernels and textures, allocator pools) lands in the first half.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import psutil

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))

from augment.dataset.layout import DatasetLayout  # noqa: E402
from augment.io.paths import atomic_path  # noqa: E402
from augment.recipe.load import apply_overrides, read_yaml, validate  # noqa: E402
from augment.recipe.schema import Recipe  # noqa: E402
from augment.run.pipeline import RunContext, run_sequence  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--recipe", type=Path, default=REPO / "recipes" / "regression.yaml")
    ap.add_argument("--frames", type=int, default=1000)
    ap.add_argument("--set", dest="overrides", action="append",
                    default=["timing.duration_s=2.0", "timing.fps=25", "sequences=100000"])
    ap.add_argument("--json", type=Path, default=REPO / "benchmarks" / "run" / "run_memory.json")
    args = ap.parse_args()
    recipe = validate(Recipe, apply_overrides(read_yaml(args.recipe), args.overrides), str(args.recipe))
    proc = psutil.Process()
    ctx = RunContext.load(recipe, args.recipe.resolve().parent)
    samples, frames, t0 = [], 0, time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        layout = DatasetLayout(Path(tmp) / recipe.name)
        index = 0
        while frames < args.frames:
            meta = run_sequence(ctx, index, layout)
            frames += meta["n_frames"]
            samples.append({"frames": frames, "rss_mb": proc.memory_info().rss / 2**20})
            print(f"{frames:5d} frames  RSS {samples[-1]['rss_mb']:8.1f} MB", flush=True)
            index += 1
    base, end = samples[0]["rss_mb"], samples[-1]["rss_mb"]
    peak = max(s["rss_mb"] for s in samples)
    growth = (end - base) / base * 100
    half = next(s for s in samples if s["frames"] >= frames / 2)
    growth_half = (end - half["rss_mb"]) / half["rss_mb"] * 100
    print(f"\nRSS after first sequence {base:.1f} MB, at {frames} frames {end:.1f} MB, peak {peak:.1f} MB: "
          f"growth {growth:+.1f} %; over the second half (from {half['frames']} frames, {half['rss_mb']:.1f} MB) "
          f"{growth_half:+.1f} % ({time.perf_counter() - t0:.0f} s)")
    with atomic_path(args.json) as tmp:
        tmp.write_text(json.dumps({"recipe": str(args.recipe), "overrides": args.overrides, "frames": frames,
                                   "rss_first_mb": base, "rss_end_mb": end, "rss_peak_mb": peak,
                                   "growth_percent": growth, "rss_half_mb": half["rss_mb"],
                                   "growth_second_half_percent": growth_half, "samples": samples,
                                   "date": time.strftime("%Y-%m-%d")}, indent=2) + "\n")
    print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
