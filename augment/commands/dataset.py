"""Handlers of ``augment inspect``, ``augment preview``, ``augment export`` and ``augment verify``
(the library they call is in ``dataset/``)."""

from __future__ import annotations

import json as jsonlib
from pathlib import Path

from ..dataset.layout import DatasetLayout
from ..errors import InputError
from ..io.paths import atomic_path, check_output_dir
from .options_dataset import ExportOptions, InspectOptions, PreviewOptions, VerifyOptions


def inspect(opts: InspectOptions) -> int:
    """Print the counts and sampled-parameter statistics of a dataset; write its coverage histograms."""
    from ..dataset.inspect import coverage_plot, dataset_summary

    root = Path(opts.dataset)
    summary = dataset_summary(root)
    out = Path(opts.plot) if opts.plot else root / "coverage.png"
    coverage_plot(root, out)
    summary["coverage_png"] = str(out)
    if opts.json:
        print(jsonlib.dumps(summary, indent=2))
    else:
        for key, value in summary.items():
            print(f"{key:22s} {value}")
    return 0


def preview(opts: PreviewOptions) -> int:
    """Write a contact sheet of the dataset and, unless ``--no-video``, an MP4 per sequence and camera."""
    from ..dataset.inspect import contact_sheet, sequence_video

    root = Path(opts.dataset)
    dest = Path(opts.out) if opts.out else root / "preview"
    landmarks = not opts.no_landmarks
    sheet = contact_sheet(root, dest / "contact_sheet.png", opts.frames, landmarks)
    print(f"contact sheet: {sheet}")
    if not opts.no_video:
        for r in DatasetLayout(root).read_manifest():
            seq = root / f"seq_{int(r['id']):06d}"
            for cam in r["cameras"]:
                video = sequence_video(seq, cam, dest / f"{seq.name}_{cam}.mp4", r["fps"], landmarks)
                print(f"video: {video}")
    return 0


def export(opts: ExportOptions) -> int:
    """WebDataset tar shards (a folder) or one COCO keypoints JSON file of a dataset."""
    root = Path(opts.dataset)
    if opts.format == "webdataset":
        from ..dataset.shards import export_webdataset

        dest = check_output_dir(Path(opts.out) if opts.out else root / "webdataset")
        shards = export_webdataset(root, dest, opts.shard_size, opts.window, opts.stride)
        print(f"{len(shards)} shard(s) in {dest}")
    else:
        from ..dataset.export import coco_keypoints

        dest = Path(opts.out) if opts.out else root / "coco_keypoints.json"
        check_output_dir(dest.parent)
        if dest.is_dir():
            raise InputError(f"--out {str(dest)!r} is a folder; expected the COCO JSON file to write")
        data = coco_keypoints(root)
        with atomic_path(dest) as tmp:
            tmp.write_text(jsonlib.dumps(data))
        print(f"{len(data['images'])} image(s), {len(data['annotations'])} annotation(s) in {dest}")
    return 0


def verify(opts: VerifyOptions) -> int:
    """``augment verify D``: exit 0 when every file matches the manifest, else exit 2 naming the first bad file."""
    from ..dataset.checksums import verify_dataset

    root = Path(opts.dataset)
    if not root.is_dir():
        raise InputError(f"{opts.dataset!r} is not a folder")
    n, problems = verify_dataset(root)
    if opts.json:
        print(jsonlib.dumps({"dataset": str(root), "files": n, "problems": problems}, indent=2))
    if problems:
        more = f" (and {len(problems) - 1} more)" if len(problems) > 1 else ""
        raise InputError(f"{str(root / problems[0].split(':')[0])!r}: {problems[0].split(': ', 1)[1]}{more}; "
                         f"{len(problems)} of {n} file(s) bad")
    if not opts.json:
        print(f"{root}: {n} file(s) intact")
    return 0
