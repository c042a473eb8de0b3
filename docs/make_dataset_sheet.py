"""Before/after contact sheet of two or more renders of one recipe: the same sequences and frame, one
row per dataset (e.g. recipes/sim2real.yaml with and without a feature: the same seeds give the same
scenes, identities and motion, so the rows differ only in the feature).

    PYTHONPATH=. python3 docs/make_dataset_sheet.py datasets_out/sim2real datasets_out/sim2real_metered \
        --template outdoor --template hdri --count 8 --out docs/exposure_sheet.png
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np


def pick(root: Path, templates: list[str], count: int) -> list[str]:
    """The first ``count`` sequence folders of ``root`` whose scene template is in ``templates`` (any if empty)."""
    names = []
    for seq in sorted(root.glob("seq_*")):
        meta = seq / "meta.json"
        if meta.is_file() and (not templates or json.loads(meta.read_text())["scene"]["template"] in templates):
            names.append(seq.name)
        if len(names) == count:
            break
    return names


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("datasets", nargs="+", help="dataset folders, one row each (the first picks the sequences)")
    ap.add_argument("--template", action="append", default=[], help="only sequences of this template (repeatable)")
    ap.add_argument("--count", type=int, default=8)
    ap.add_argument("--frame", type=int, default=1)
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    from augment.io.files import read_image, write_png

    roots = [Path(d) for d in args.datasets]
    seqs = pick(roots[0], args.template, args.count)
    if not seqs:
        raise SystemExit(f"{roots[0]}: no sequence of template {args.template}")
    rows = []
    for root in roots:
        tiles = [read_image(root / s / "cam0" / f"rgb_{args.frame:05d}.png")[0][..., :3] for s in seqs]
        rows.append(np.concatenate(tiles, axis=1))
    write_png(Path(args.out), np.concatenate(rows, axis=0).astype(np.uint8))
    print(f"{args.out}: {len(roots)} rows x {len(seqs)} sequences ({', '.join(seqs)})")


if __name__ == "__main__":
    main()
