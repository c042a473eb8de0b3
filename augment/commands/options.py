"""The options of every ``augment`` command: one frozen dataclass per command, each field also the
command-line argument that fills it (``arg``), so flags, defaults and help are stated once.

``cli.py`` builds each parser from its options class and hands the handler one instance of it.
These modules import nothing but the standard library: ``augment --help`` loads them and stays fast.
A field's ``help`` is its docstring (it is what ``--help`` shows).
"""

from __future__ import annotations

import dataclasses
from typing import Any

Options = dataclasses.dataclass(frozen=True, kw_only=True)
"""Decorator of an options class: frozen, keyword-only (so required fields may follow defaulted ones)."""


def arg(*flags: str, default: Any = None, **argparse_kwargs: Any) -> Any:
    """A dataclass field that is also a command-line argument.

    ``flags``: the option strings (``"--out"``), none for a positional named like the field.
    ``argparse_kwargs`` go to ``ArgumentParser.add_argument`` as written (``help``, ``type``,
    ``choices``, ``action``, ``nargs``, ``required``, ``metavar``); the field's name is the ``dest``.
    A required argument (``required=True``, or a positional that must be given) has no dataclass
    default; the others default as on the command line.
    """
    if argparse_kwargs.get("action") == "store_true":
        default = False
    meta = {"flags": flags, "default": default, "argparse": argparse_kwargs}
    if argparse_kwargs.get("required") or (not flags and argparse_kwargs.get("nargs") not in ("?", "*")):
        return dataclasses.field(metadata=meta)
    if isinstance(default, list):
        return dataclasses.field(default_factory=lambda: list(default), metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


def json_flag() -> Any:
    """The ``--json`` switch most commands share."""
    return arg("--json", action="store_true", help="print machine-readable JSON instead of a table")


# ---- list, doctor ------------------------------------------------------------------------------
@Options
class ListOptions:
    """``augment list``."""

    what: str = arg(choices=["templates", "hdri", "rigs", "checkpoints"],
                    help="scene templates, HDR maps found, named rigs (ICT: found locally or not), shipped checkpoints")
    json: bool = json_flag()


@Options
class DoctorOptions:
    """``augment doctor``."""

    json: bool = json_flag()


# ---- rig ---------------------------------------------------------------------------------------
@Options
class IctImportOptions:
    """``augment rig import ict``."""

    source: str | None = arg(nargs="?", help="ICT-FaceKit folder or .tar.xz; default: $AUGMENT_ICT_PATH, the user "
                             "cache, then a download")
    out: str = arg("--out", required=True, help="native rig file to write (.npz)")
    url: str | None = arg("--url", help="download URL used when no local copy is found "
                          "(default: $AUGMENT_ICT_URL, else the public GitHub archive of ICT-FaceKit)")
    identities: int | None = arg("--identities", type=int, help="keep only the first N identity modes")


@Options
class ObjdirImportOptions:
    """``augment rig import objdir``."""

    source: str = arg(help="folder with neutral.obj and one OBJ per blend shape (identity_*.obj optional)")
    out: str = arg("--out", required=True, help="native rig file to write (.npz)")
    neutral: str = arg("--neutral", default="neutral.obj", help="file name of the neutral mesh in the folder")
    units: str = arg("--units", default="m", choices=["m", "cm", "mm"], help="units of the OBJ coordinates")
    landmarks: str | None = arg("--landmarks", help="JSON file with 68 landmark vertex indices")
    name: str | None = arg("--name", help="rig name (default: the folder name)")


@Options
class RigInfoOptions:
    """``augment rig info``."""

    rig: str = arg(help="'builtin', 'ict' (found and cached like 'rig import ict') or a native rig file (.npz)")
    json: bool = json_flag()


# ---- performances ------------------------------------------------------------------------------
@Options
class PerfImportOptions:
    """``augment perf import``."""

    csv: list[str] = arg(nargs="+", help="Live Link Face CSV files (one take each)")
    rig: str = arg("--rig", default="builtin", help="rig whose expression names the weights are mapped onto")
    fps: float = arg("--fps", type=float, default=30.0, help="resample every take to this rate by time stamp")
    out: str = arg("--out", required=True, help="performance file to write (.npz, several takes allowed)")


@Options
class PerfInfoOptions:
    """``augment perf info``."""

    file: str = arg(help="performance file (.npz) or a Live Link CSV")
    rig: str | None = arg("--rig", help="map a CSV onto this rig first")
    json: bool = json_flag()


@Options
class FitOptions:
    """``augment fit``."""

    meshes: str = arg(help="folder of per-frame meshes (OBJ/PLY, sorted by name) or an .npz with 'vertices' (T, V, 3)")
    rig: str | None = arg("--rig", help="rig to fit; without it, blend shapes are built from --extremes")
    out: str = arg("--out", required=True, help="performance file to write (.npz)")
    fps: float = arg("--fps", type=float, default=30.0, help="frame rate of the sequence")
    smooth: float = arg("--smooth", type=float, default=0.0, help="temporal smoothing weight (0 = per frame)")
    units: str = arg("--units", default="m", choices=["m", "cm", "mm"], help="units of the mesh coordinates")
    extremes: str | None = arg("--extremes", help="JSON {shape name: frame index} to build per-actor blend shapes "
                               "(frame 0 is neutral)")
    rig_out: str | None = arg("--rig-out", help="with --extremes: write the built blend shapes here (.npz)")
    neutral_frame: int | None = arg("--neutral-frame", type=int,
                                    help="with --rig: fit the actor's identity weights to this expression-neutral "
                                         "frame first")
    json: bool = json_flag()


# ---- motion model ------------------------------------------------------------------------------
@Options
class TrainOptions:
    """``augment train``: every flag left at None keeps the config file's (or the default) value."""

    out: str = arg("--out", required=True, help="run folder (checkpoint, curves); an existing run there is resumed")
    config: str | None = arg("--config", help="YAML file mapped 1:1 onto the training config (unknown keys are errors)")
    set_values: list[str] | None = arg("--set", action="append", metavar="KEY=VALUE",
                                       help="override one config field, dotted for the network (e.g. model.dim=64); "
                                            "repeatable")
    rig: str | None = arg("--rig", help="'builtin', 'ict' or a native rig file (.npz)")
    performances: list[str] | None = arg("--performances", nargs="+",
                                         help="Live Link CSV folders and/or performance .npz files")
    model_kind: str | None = arg("--kind", choices=["styled", "simple"],
                                 help="network: the paper's styled decoder or the Simple baseline")
    output: str | None = arg("--output", choices=["basis", "direct"],
                             help="rig-span basis coefficients or direct V×3 offsets")
    init: str | None = arg("--init", metavar="CHECKPOINT",
                           help="fine-tune: start from this checkpoint's weights ('builtin', 'ict' or a run folder)")
    steps: int | None = arg("--steps", type=int, help="total optimiser steps")
    batch_size: int | None = arg("--batch-size", type=int, help="windows per step")
    lr: float | None = arg("--lr", type=float, help="peak learning rate")
    seed: int | None = arg("--seed", type=int, help="seed of weights, batches and validation set")
    device: str | None = arg("--device", choices=["auto", "cpu", "cuda"], help="where to train")
    threads: int | None = arg("--threads", type=int, help="CPU threads for torch")
    val_every: int | None = arg("--val-every", type=int, help="validate and checkpoint every N steps")
    no_progress: bool = arg("--no-progress", action="store_true", help="no progress bar")
    show_config: bool = arg("--show-config", action="store_true", help="print the resolved config as JSON and exit")
    json: bool = json_flag()


@Options
class AverageOptions:
    """``augment average``."""

    checkpoints: list[str] = arg(nargs="+", help="checkpoints fine-tuned from one start ('builtin', 'ict' or run "
                                 "folders)")
    out: str = arg("--out", required=True, help="new checkpoint folder (must not exist or be empty)")
    weights: str | None = arg("--weights", help="comma-separated weights, one per checkpoint (default: equal)")
    rig: str | None = arg("--rig", help="the checkpoints' rig (default: the first one's training rig)")
    performances: list[str] | None = arg("--performances", nargs="+",
                                         help="takes to refit the latents on (default: the first checkpoint's "
                                              "training takes)")
    json: bool = json_flag()


# ---- render, eval ------------------------------------------------------------------------------
@Options
class RenderOptions:
    """``augment render``."""

    rig: str = arg("--rig", required=True, help="'ict', 'builtin' or a native rig file (.npz)")
    weights: str = arg("--weights", required=True, help="performance file (.npz) or a Live Link Face CSV")
    scene: str = arg("--scene", default="studio", help="scene template name (scenes/*.yaml) or a YAML path")
    frames: str = arg("--frames", default="0:1", help="frames a:b to render (b exclusive)")
    out: str = arg("--out", required=True, help="output folder (PNG, EXR, seg PNG and JSON per camera and frame)")
    spp: int | None = arg("--spp", type=int, help="path-tracing samples per pixel (default: the template's)")
    size: int | None = arg("--size", type=int, help="square image size in pixels (default: the template's)")
    fps: float = arg("--fps", type=float, default=30.0, help="resample a CSV take to this rate first")
    randomize: int | None = arg("--randomize", type=int, metavar="SEED",
                                help="sample camera, lights, materials and background around the template with "
                                     "this seed")
    json: bool = json_flag()


@Options
class Sim2RealOptions:
    """``augment eval sim2real``."""

    dataset: list[str] | None = arg("--dataset", action="append", help="dataset folder to train on (repeatable)")
    real: list[str] = arg("--real", action="append", required=True,
                          help="folder of photographs + 300-W .pts to evaluate on (repeatable)")
    real_train: str | None = arg("--real-train", help="folder of real photographs to train on (alone), or to "
                                 "fine-tune on after --dataset")
    out: str = arg("--out", required=True, help="report folder; a stage's checkpoint there is resumed")
    labels: str = arg("--labels", default="landmarks_2d",
                      help="label array of the dataset's labels.npz to train on (e.g. landmarks_2d)")
    steps: int = arg("--steps", type=int, default=1500, help="optimiser steps of the first training stage")
    finetune_steps: int = arg("--finetune-steps", type=int, default=400,
                              help="steps of the real fine-tune after --dataset")
    size: int = arg("--size", type=int, default=128, help="network input side in pixels (multiple of 32)")
    batch: int = arg("--batch", type=int, default=32, help="samples per step")
    every: int = arg("--every", type=int, default=1, help="use every N-th frame of each sequence")
    max_frames: int | None = arg("--max-frames", type=int, default=None,
                                 help="train on N synthetic frames (camera images) of all --dataset frames: a fixed "
                                 "subset, the same whatever --seed, nested (500 within 1000); all when fewer")
    box: str = arg("--box", default="landmarks", choices=["landmarks", "detector"],
                   help="crop box of the evaluated photographs: from their landmarks (300-W) or from "
                   "--detector-boxes, mapped onto the landmark box by a map fitted on --box-fit")
    detector_boxes: str | None = arg("--detector-boxes", help="JSON of face boxes per folder and image "
                                     "(benchmarks/eval/detect_boxes.py), for --box detector")
    box_fit: str | None = arg("--box-fit", help="annotated photographs whose detector boxes fit the "
                              "detector -> landmark box map (default --real-train)")
    device: str = arg("--device", default="auto", choices=["auto", "cpu", "cuda"], help="where to train")
    seed: int = arg("--seed", type=int, default=0, help="seeds weights, batches and augmentations")
    no_progress: bool = arg("--no-progress", action="store_true", help="no progress bar")
    json: bool = json_flag()
