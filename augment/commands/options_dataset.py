"""Options of ``augment validate|run`` and of the dataset commands ``inspect|preview|export|verify``
(see ``options`` for how a field is also its command-line argument)."""

from __future__ import annotations

from .options import Options, arg, json_flag


@Options
class RecipeOptions:
    """A recipe and its overrides, as ``validate`` and ``run`` take them."""

    recipe: str = arg(help="recipe YAML file")
    set_values: list[str] = arg("--set", default=[], action="append", metavar="KEY=VALUE",
                                help="override a recipe value, e.g. --set render.spp=16 (repeatable; values are YAML)")


@Options
class ValidateOptions(RecipeOptions):
    """``augment validate``."""

    json: bool = json_flag()


@Options
class RunOptions(RecipeOptions):
    """``augment run``."""

    out: str = arg("--out", default="datasets_out", help="output folder; the dataset goes to OUT/<recipe name>")
    workers: int = arg("--workers", type=int, default=1,
                       help="rendering processes, one scene each: this one and N-1 spawned workers; with a local Ray "
                            "instance its CPU count")
    backend: str = arg("--backend", choices=["local", "ray"], default="local",
                       help="local process pool, or Ray tasks (needs the 'ray' extra)")
    ray_address: str | None = arg("--ray-address",
                                  help="address of a running Ray cluster (default: start a local one)")
    resume: bool = arg("--resume", action="store_true",
                       help="keep committed sequences and render the rest; with a larger --set sequences=N, grow "
                            "the dataset (the first sequences stay as they are)")
    overwrite: bool = arg("--overwrite", action="store_true",
                          help="replace a dataset already in OUT/<recipe name>, of any recipe (removed once the "
                               "inputs are checked, before the first sequence)")
    dry_run: bool = arg("--dry-run", action="store_true",
                        help="print the plan: the first 20 sequences in full, the length and motion source of every "
                             "one counted; write nothing")
    threads: int | None = arg("--threads", type=int,
                              help="render threads per worker (default: local, the cores / workers; ray, 1 per task)")
    no_progress: bool = arg("--no-progress", action="store_true", help="no progress bar (for logs)")


@Options
class InspectOptions:
    """``augment inspect``."""

    dataset: str = arg(help="dataset folder (datasets_out/<name>)")
    plot: str | None = arg("--plot", help="coverage histogram PNG (default DATASET/coverage.png)")
    json: bool = json_flag()


@Options
class PreviewOptions:
    """``augment preview``."""

    dataset: str = arg(help="dataset folder")
    out: str | None = arg("--out", help="folder for contact_sheet.png and the MP4s (default DATASET/preview)")
    frames: int = arg("--frames", type=int, default=4, help="frames per sequence on the contact sheet")
    no_landmarks: bool = arg("--no-landmarks", action="store_true", help="do not draw the 2D landmarks")
    no_video: bool = arg("--no-video", action="store_true", help="contact sheet only")


@Options
class ExportOptions:
    """``augment export``."""

    format: str = arg(choices=["webdataset", "coco"], help="webdataset tar shards or COCO keypoints JSON")
    dataset: str = arg(help="dataset folder")
    out: str | None = arg("--out", help="output folder (webdataset) or file (coco)")
    shard_size: int = arg("--shard-size", type=int, default=1000, help="samples per WebDataset shard")
    window: int = arg("--window", type=int, default=1,
                      help="WebDataset: frames per sample (1: one frame of one camera; N: N consecutive frames)")
    stride: int | None = arg("--stride", type=int,
                             help="WebDataset: frames between the first frames of two windows (default: --window)")


@Options
class VerifyOptions:
    """``augment verify``."""

    dataset: str = arg(help="dataset folder (datasets_out/<name>)")
    json: bool = json_flag()
