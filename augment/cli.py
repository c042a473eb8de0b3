"""Command line: argument parsing only. Each command calls one function named by a ``module:function``
string, imported when the command runs (so ``augment --help`` stays fast and imports no torch/mitsuba).

Handlers take the parsed options as keyword arguments and return an exit code. ``AugmentError``
becomes a one-line message and exit code 2.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from typing import Callable

from .errors import AugmentError

Adder = Callable[[argparse.ArgumentParser], None]


class _DefaultsFormatter(argparse.HelpFormatter):
    """Appends ``(default: X)`` to an option's help unless the help already speaks of its default, or
    there is nothing to show (None, False, an empty list)."""

    def _get_help_string(self, action: argparse.Action) -> str:
        help_ = action.help or ""
        default = action.default
        if (default is argparse.SUPPRESS or default is None or default is False or default == []
                or "default" in help_.lower() or (not action.option_strings and action.nargs not in ("?", "*"))):
            return help_
        return f"{help_} (default: %(default)s)"


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose help shows defaults; sub-parsers are made of the same class."""

    def __init__(self, *args, **kwargs) -> None:
        kwargs.setdefault("formatter_class", _DefaultsFormatter)
        super().__init__(*args, **kwargs)


def _cmd(sub: argparse._SubParsersAction, name: str, handler: str, help_: str, add: Adder | None = None
         ) -> argparse.ArgumentParser:
    p = sub.add_parser(name, help=help_, description=help_)
    if add is not None:
        add(p)
    p.set_defaults(_handler=handler)
    return p


def _json(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true", help="print machine-readable JSON instead of a table")


# ---- rig ---------------------------------------------------------------------------------------
def _add_rig(sub: argparse._SubParsersAction) -> None:
    rig = sub.add_parser("rig", help="import and inspect face rigs").add_subparsers(dest="rig_cmd", required=True)
    imp = rig.add_parser("import", help="import a face rig into the native format")
    imp = imp.add_subparsers(dest="import_cmd", required=True)

    def ict(p: argparse.ArgumentParser) -> None:
        p.add_argument("source", nargs="?", default=None,
                       help="ICT-FaceKit folder or .tar.xz; default: $AUGMENT_ICT_PATH, the user cache, then a download")
        p.add_argument("--out", required=True, help="native rig file to write (.npz)")
        p.add_argument("--url", default=None, help="download URL used when no local copy is found "
                       "(default: $AUGMENT_ICT_URL, else the public GitHub archive of ICT-FaceKit)")
        p.add_argument("--identities", type=int, default=None, help="keep only the first N identity modes")

    def objdir(p: argparse.ArgumentParser) -> None:
        p.add_argument("source", help="folder with neutral.obj and one OBJ per blend shape (identity_*.obj optional)")
        p.add_argument("--out", required=True, help="native rig file to write (.npz)")
        p.add_argument("--neutral", default="neutral.obj", help="file name of the neutral mesh in the folder")
        p.add_argument("--units", default="m", choices=["m", "cm", "mm"], help="units of the OBJ coordinates")
        p.add_argument("--landmarks", default=None, help="JSON file with 68 landmark vertex indices")
        p.add_argument("--name", default=None, help="rig name (default: the folder name)")

    _cmd(imp, "ict", "augment.commands.rig:import_ict", "import the ICT Face Model Light", ict)
    _cmd(imp, "objdir", "augment.commands.rig:import_objdir", "import a neutral OBJ plus blend-shape OBJs", objdir)

    def info(p: argparse.ArgumentParser) -> None:
        p.add_argument("rig", help="'builtin', 'ict' (found and cached like 'rig import ict') or a native rig file (.npz)")
        _json(p)

    _cmd(rig, "info", "augment.commands.rig:info", "counts, parts, expression names, landmarks, units", info)


# ---- performances ------------------------------------------------------------------------------
def _add_perf(sub: argparse._SubParsersAction) -> None:
    perf = sub.add_parser("perf", help="import and inspect performances").add_subparsers(dest="perf_cmd", required=True)

    def imp(p: argparse.ArgumentParser) -> None:
        p.add_argument("csv", nargs="+", help="Live Link Face CSV files (one take each)")
        p.add_argument("--rig", default="builtin", help="rig whose expression names the weights are mapped onto")
        p.add_argument("--fps", type=float, default=30.0, help="resample every take to this rate by time stamp")
        p.add_argument("--out", required=True, help="performance file to write (.npz, several takes allowed)")

    def info(p: argparse.ArgumentParser) -> None:
        p.add_argument("file", help="performance file (.npz) or a Live Link CSV")
        p.add_argument("--rig", default=None, help="map a CSV onto this rig first")
        _json(p)

    _cmd(perf, "import", "augment.commands.perf:import_csv", "read Live Link Face CSVs into a performance file", imp)
    _cmd(perf, "info", "augment.commands.perf:info", "frames, duration, per-channel range, blink count", info)


def _add_fit(sub: argparse._SubParsersAction) -> None:
    def fit(p: argparse.ArgumentParser) -> None:
        p.add_argument("meshes", help="folder of per-frame meshes (OBJ/PLY, sorted by name) or an .npz with 'vertices' (T, V, 3)")
        p.add_argument("--rig", default=None, help="rig to fit; without it, blend shapes are built from --extremes")
        p.add_argument("--out", required=True, help="performance file to write (.npz)")
        p.add_argument("--fps", type=float, default=30.0, help="frame rate of the sequence")
        p.add_argument("--smooth", type=float, default=0.0, help="temporal smoothing weight (0 = per frame)")
        p.add_argument("--units", default="m", choices=["m", "cm", "mm"], help="units of the mesh coordinates")
        p.add_argument("--extremes", default=None,
                       help="JSON {shape name: frame index} to build per-actor blend shapes (frame 0 is neutral)")
        p.add_argument("--rig-out", default=None, help="with --extremes: write the built blend shapes here (.npz)")
        p.add_argument("--neutral-frame", type=int, default=None,
                       help="with --rig: fit the actor's identity weights to this expression-neutral frame first")
        _json(p)

    _cmd(sub, "fit", "augment.commands.perf:fit", "mesh sequence → blend weights (bounded least squares)", fit)


def _add_train(sub: argparse._SubParsersAction) -> None:
    def train(p: argparse.ArgumentParser) -> None:
        p.add_argument("--out", required=True, help="run folder (checkpoint, curves); an existing run there is resumed")
        p.add_argument("--config", default=None, help="YAML file mapped 1:1 onto the training config (unknown keys are errors)")
        p.add_argument("--set", dest="set_values", action="append", default=None, metavar="KEY=VALUE",
                       help="override one config field, dotted for the network (e.g. model.dim=64); repeatable")
        p.add_argument("--rig", default=None, help="'builtin', 'ict' or a native rig file (.npz)")
        p.add_argument("--performances", nargs="+", default=None, help="Live Link CSV folders and/or performance .npz files")
        p.add_argument("--kind", dest="model_kind", default=None, choices=["styled", "simple"],
                       help="network: the paper's styled decoder or the Simple baseline")
        p.add_argument("--output", default=None, choices=["basis", "direct"],
                       help="rig-span basis coefficients or direct V×3 offsets")
        p.add_argument("--init", default=None, metavar="CHECKPOINT",
                       help="fine-tune: start from this checkpoint's weights ('builtin', 'ict' or a run folder)")
        p.add_argument("--steps", type=int, default=None, help="total optimiser steps")
        p.add_argument("--batch-size", type=int, default=None, help="windows per step")
        p.add_argument("--lr", type=float, default=None, help="peak learning rate")
        p.add_argument("--seed", type=int, default=None, help="seed of weights, batches and validation set")
        p.add_argument("--device", default=None, choices=["auto", "cpu", "cuda"], help="where to train")
        p.add_argument("--threads", type=int, default=None, help="CPU threads for torch")
        p.add_argument("--val-every", type=int, default=None, help="validate and checkpoint every N steps")
        p.add_argument("--no-progress", action="store_true", help="no progress bar")
        p.add_argument("--show-config", action="store_true", help="print the resolved config as JSON and exit")
        _json(p)

    def average(p: argparse.ArgumentParser) -> None:
        p.add_argument("checkpoints", nargs="+", help="checkpoints fine-tuned from one start ('builtin', 'ict' or run folders)")
        p.add_argument("--out", required=True, help="new checkpoint folder (must not exist or be empty)")
        p.add_argument("--weights", default=None, help="comma-separated weights, one per checkpoint (default: equal)")
        p.add_argument("--rig", default=None, help="the checkpoints' rig (default: the first one's training rig)")
        p.add_argument("--performances", nargs="+", default=None,
                       help="takes to refit the latents on (default: the first checkpoint's training takes)")
        _json(p)

    _cmd(sub, "train", "augment.commands.motion:train", "train the 4D motion model on real performances", train)
    _cmd(sub, "average", "augment.commands.motion:average",
         "average the weights of checkpoints fine-tuned from one start (refits latents, validates)", average)


# ---- assembly ----------------------------------------------------------------------------------
def _add_run(sub: argparse._SubParsersAction) -> None:
    def common(p: argparse.ArgumentParser) -> None:
        p.add_argument("recipe", help="recipe YAML file")
        p.add_argument("--set", dest="set_values", action="append", default=[], metavar="KEY=VALUE",
                       help="override a recipe value, e.g. --set render.spp=16 (repeatable; values are YAML)")

    def validate(p: argparse.ArgumentParser) -> None:
        common(p)
        _json(p)

    def run(p: argparse.ArgumentParser) -> None:
        common(p)
        p.add_argument("--out", default="datasets_out", help="output folder; the dataset goes to OUT/<recipe name>")
        p.add_argument("--workers", type=int, default=1,
                       help="rendering processes, one scene each: this one and N-1 spawned workers; with a local Ray "
                            "instance its CPU count")
        p.add_argument("--backend", choices=["local", "ray"], default="local",
                       help="local process pool, or Ray tasks (needs the 'ray' extra)")
        p.add_argument("--ray-address", default=None, help="address of a running Ray cluster (default: start a local one)")
        p.add_argument("--resume", action="store_true",
                       help="keep committed sequences and render the rest; with a larger --set sequences=N, grow "
                            "the dataset (the first sequences stay as they are)")
        p.add_argument("--overwrite", action="store_true",
                       help="replace a dataset already in OUT/<recipe name>, of any recipe (removed once the inputs "
                            "are checked, before the first sequence)")
        p.add_argument("--dry-run", action="store_true",
                       help="print the plan: the first 20 sequences in full, the length and motion source of every one "
                            "counted; write nothing")
        p.add_argument("--threads", type=int, default=None,
                       help="render threads per worker (default: local, the cores / workers; ray, 1 per task)")
        p.add_argument("--no-progress", action="store_true", help="no progress bar (for logs)")

    _cmd(sub, "validate", "augment.commands.run:validate", "check a recipe: every error names its field", validate)
    _cmd(sub, "run", "augment.commands.run:run", "render a recipe into a labelled dataset", run)


def _add_dataset(sub: argparse._SubParsersAction) -> None:
    def inspect(p: argparse.ArgumentParser) -> None:
        p.add_argument("dataset", help="dataset folder (datasets_out/<name>)")
        p.add_argument("--plot", default=None, help="coverage histogram PNG (default DATASET/coverage.png)")
        _json(p)

    def preview(p: argparse.ArgumentParser) -> None:
        p.add_argument("dataset", help="dataset folder")
        p.add_argument("--out", default=None, help="folder for contact_sheet.png and the MP4s (default DATASET/preview)")
        p.add_argument("--frames", type=int, default=4, help="frames per sequence on the contact sheet")
        p.add_argument("--no-landmarks", action="store_true", help="do not draw the 2D landmarks")
        p.add_argument("--no-video", action="store_true", help="contact sheet only")

    def export(p: argparse.ArgumentParser) -> None:
        p.add_argument("format", choices=["webdataset", "coco"], help="webdataset tar shards or COCO keypoints JSON")
        p.add_argument("dataset", help="dataset folder")
        p.add_argument("--out", default=None, help="output folder (webdataset) or file (coco)")
        p.add_argument("--shard-size", type=int, default=1000, help="samples per WebDataset shard")
        p.add_argument("--window", type=int, default=1,
                       help="WebDataset: frames per sample (1: one frame of one camera; N: N consecutive frames)")
        p.add_argument("--stride", type=int, default=None,
                       help="WebDataset: frames between the first frames of two windows (default: --window)")

    _cmd(sub, "inspect", "augment.dataset.inspect:inspect", "counts and coverage histograms of a dataset", inspect)
    _cmd(sub, "preview", "augment.dataset.inspect:preview", "contact sheet PNG and an MP4 per sequence", preview)
    _cmd(sub, "export", "augment.dataset.export:export", "WebDataset shards or COCO keypoints", export)

    def verify(p: argparse.ArgumentParser) -> None:
        p.add_argument("dataset", help="dataset folder (datasets_out/<name>)")
        _json(p)

    _cmd(sub, "verify", "augment.dataset.checksums:verify",
         "check every file of a dataset against its checksums.sha256 (exit 2 naming a bad file)", verify)


def _add_render(sub: argparse._SubParsersAction) -> None:
    def render(p: argparse.ArgumentParser) -> None:
        p.add_argument("--rig", required=True, help="'ict', 'builtin' or a native rig file (.npz)")
        p.add_argument("--weights", required=True, help="performance file (.npz) or a Live Link Face CSV")
        p.add_argument("--scene", default="studio", help="scene template name (scenes/*.yaml) or a YAML path")
        p.add_argument("--frames", default="0:1", help="frames a:b to render (b exclusive)")
        p.add_argument("--out", required=True, help="output folder (PNG, EXR, seg PNG and JSON per camera and frame)")
        p.add_argument("--spp", type=int, default=None, help="path-tracing samples per pixel (default: the template's)")
        p.add_argument("--size", type=int, default=None, help="square image size in pixels (default: the template's)")
        p.add_argument("--fps", type=float, default=30.0, help="resample a CSV take to this rate first")
        p.add_argument("--randomize", type=int, default=None, metavar="SEED",
                       help="sample camera, lights, materials and background around the template with this seed")
        _json(p)

    _cmd(sub, "render", "augment.commands.render:render", "render a rig driven by a take (images + labels)", render)


def _anim_common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", required=True, help="output folder: one sub-folder per sequence plus animate.json")
    p.add_argument("--checkpoint", default="builtin",
                   help="'builtin' or 'ict' (shipped for that rig) or a run folder from augment train")
    p.add_argument("--rig", default="builtin", help="the checkpoint's rig: 'builtin', 'ict' or a native .npz")
    p.add_argument("--fps", type=float, default=30.0, help="frame rate of takes and outputs")
    p.add_argument("--seed", type=int, default=0, help="seeds every random draw (codes, identities, noise)")
    p.add_argument("--mesh-format", choices=["ply", "obj", "none"], default="ply", help="per-frame meshes to write")
    p.add_argument("--preview", choices=["mp4", "gif"], default=None, help="also write a quick raster preview")
    p.add_argument("--plot-vertex", default=None, metavar="INDEX|lower_lip",
                   help="PNG of this vertex's trajectory, input vs output")
    _json(p)


def _anim_take(p: argparse.ArgumentParser, required: bool = True) -> None:
    p.add_argument("--take", required=required, default=None, help="Live Link CSV or performance .npz")
    p.add_argument("--frames", default="0:120", help="window start:stop of the take (stop exclusive)")
    p.add_argument("--mean-face", action="store_true", help="show takes on the mean face, not a --seed identity")


def _anim_project(p: argparse.ArgumentParser) -> None:
    _anim_take(p, required=False)
    p.add_argument("--input", default=None, help="instead of --take: NPZ with vertices (T, V, 3), NaN = missing")
    p.add_argument("--steps", type=int, default=150, help="Adam steps of the projection")
    p.add_argument("--prior-weight", type=float, default=1e-4, help="pull of the codes towards their Gaussians")
    p.add_argument("--time-shift", action="store_true", help="also fit a time offset")


def _anim_sample(p: argparse.ArgumentParser) -> None:
    _anim_common(p)
    p.add_argument("--count", type=int, default=4, help="sequences to sample")
    p.add_argument("--seconds", type=float, default=4.0,
                   help="length of each sequence (any length: past the training window, in cross-faded segments)")
    p.add_argument("--overlap", type=float, default=1.0,
                   help="cross-fade between segments, seconds (at most a third of the training window)")
    p.add_argument("--temperature", type=float, default=1.0, help="spread of the z_perf Gaussian (0 = its mean)")
    p.add_argument("--identity", choices=["prior", "gaussian"], default="prior",
                   help="identities from the rig prior (through the encoder) or the z_id Gaussian")


def _anim_retarget(p: argparse.ArgumentParser) -> None:
    _anim_common(p)
    _anim_take(p)
    p.add_argument("--identities", type=int, default=3, help="other prior identities to carry the take onto")


def _anim_interpolate(p: argparse.ArgumentParser) -> None:
    _anim_common(p)
    p.add_argument("--take-a", required=True, help="first take (CSV or .npz)")
    p.add_argument("--take-b", required=True, help="second take (CSV or .npz)")
    p.add_argument("--frames-a", default="0:120", help="window of the first take")
    p.add_argument("--frames-b", default="0:90", help="window of the second take (lengths may differ)")
    p.add_argument("--alphas", default="0,0.25,0.5,0.75,1", help="comma-separated blend factors")
    p.add_argument("--seconds", type=float, default=None, help="output length (default: the longer window)")
    p.add_argument("--mean-face", action="store_true", help="the mean face instead of a --seed identity")


def _anim_extrapolate(p: argparse.ArgumentParser) -> None:
    _anim_common(p)
    _anim_take(p)
    p.add_argument("--factor", type=float, default=4.0, help="output length as a multiple of the window")


def _anim_retime(p: argparse.ArgumentParser) -> None:
    _anim_common(p)
    _anim_take(p)
    p.add_argument("--speed", type=float, default=1.0, help="> 1 faster, < 1 slower")
    p.add_argument("--warp-power", type=float, default=None, help="time warp u**P (P > 1 eases in)")


def _anim_inpaint(p: argparse.ArgumentParser) -> None:
    _anim_common(p)
    _anim_project(p)
    p.add_argument("--keyframes-every", type=int, default=None, help="observe only every Nth frame")
    p.add_argument("--gap", action="append", default=None, metavar="START:LENGTH", help="missing frames (repeatable)")
    p.add_argument("--hide-part", action="append", default=None, help="missing vertex region, e.g. lips (repeatable)")
    p.add_argument("--blend-with", default=None, help="second take stacked after --take, transition in between")
    p.add_argument("--blend-frames", default="0:60", help="window of --blend-with")
    p.add_argument("--transition", type=int, default=20, help="free frames between the two blended takes")
    p.add_argument("--exact-keys", action="store_true", help="add the residual at observed frames, interpolated")


def _anim_denoise(p: argparse.ArgumentParser) -> None:
    _anim_common(p)
    _anim_project(p)
    p.add_argument("--noise-mm", type=float, default=0.0, help="with --take: Gaussian vertex noise (mm per axis)")
    p.add_argument("--noise-weights", type=float, default=0.0, help="with --take: Gaussian noise on blend weights")


def _add_animate(sub: argparse._SubParsersAction) -> None:
    anim = sub.add_parser("animate", help="motion applications: sample, retarget, interpolate, retime, inpaint, ..."
                          ).add_subparsers(dest="animate_cmd", required=True)
    for name, add, help_ in (
            ("sample", _anim_sample, "random performances from the fitted code Gaussian, any length"),
            ("retarget", _anim_retarget, "a take carried onto other identities (same z_perf)"),
            ("interpolate", _anim_interpolate, "code interpolation between two takes of different lengths"),
            ("extrapolate", _anim_extrapolate, "decode longer than the input window"),
            ("retime", _anim_retime, "speed up, slow down or warp a take through the continuous time input"),
            ("inpaint", _anim_inpaint, "key-frames, gaps, missing regions or two blended takes → full motion"),
            ("denoise", _anim_denoise, "project a noisy sequence onto the model")):
        _cmd(anim, name, f"augment.commands.animate:{name}", help_, add)


def _add_eval(sub: argparse._SubParsersAction) -> None:
    ev = sub.add_parser("eval", help="measure what a dataset is worth on real photographs"
                        ).add_subparsers(dest="eval_cmd", required=True)

    def sim2real(p: argparse.ArgumentParser) -> None:
        p.add_argument("--dataset", action="append", default=None, help="dataset folder to train on (repeatable)")
        p.add_argument("--real", action="append", required=True,
                       help="folder of photographs + 300-W .pts to evaluate on (repeatable)")
        p.add_argument("--real-train", default=None,
                       help="folder of real photographs to train on (alone), or to fine-tune on after --dataset")
        p.add_argument("--out", required=True, help="report folder; a stage's checkpoint there is resumed")
        p.add_argument("--labels", default="landmarks_2d",
                       help="label array of the dataset's labels.npz to train on (e.g. landmarks_2d)")
        p.add_argument("--steps", type=int, default=1500, help="optimiser steps of the first training stage")
        p.add_argument("--finetune-steps", type=int, default=400, help="steps of the real fine-tune after --dataset")
        p.add_argument("--size", type=int, default=128, help="network input side in pixels (multiple of 32)")
        p.add_argument("--batch", type=int, default=32, help="samples per step")
        p.add_argument("--every", type=int, default=1, help="use every N-th frame of each sequence")
        p.add_argument("--device", default="auto", choices=["auto", "cpu", "cuda"], help="where to train")
        p.add_argument("--seed", type=int, default=0, help="seeds weights, batches and augmentations")
        p.add_argument("--no-progress", action="store_true", help="no progress bar")
        _json(p)

    _cmd(ev, "sim2real", "augment.commands.eval:sim2real",
         "train a 68-point landmark network on a dataset, measure it on real photographs", sim2real)


def _add_discover(sub: argparse._SubParsersAction) -> None:
    def list_(p: argparse.ArgumentParser) -> None:
        p.add_argument("what", choices=["templates", "hdri", "rigs", "checkpoints"],
                       help="scene templates, HDR maps found, named rigs (ICT: found locally or not), shipped checkpoints")
        _json(p)

    _cmd(sub, "list", "augment.commands.discover:list_items",
         "what is available: scene templates, HDR maps, rigs, shipped checkpoints (nothing is downloaded)", list_)
    _cmd(sub, "doctor", "augment.commands.discover:doctor",
         "the render variant and why, libLLVM, OIDN, Ray, torch, CPU/GPU and the shared data found", _json)


_GROUPS = [_add_discover, _add_rig, _add_perf, _add_fit, _add_train, _add_run, _add_dataset, _add_render, _add_animate, _add_eval]


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="augment", description="Synthetic 4D face data for training face trackers.")
    parser.add_argument("--version", action="version", version=f"augment {_version()}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for add in _GROUPS:
        add(sub)
    return parser


def _version() -> str:
    from . import __version__

    return __version__


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    if not (sys.argv[1:] if argv is None else argv):
        parser.print_help()  # ``augment`` alone asks what there is, which is not an error
        return 0
    args = parser.parse_args(argv)
    module_name, func_name = args._handler.split(":")
    options = {k: v for k, v in vars(args).items() if not k.startswith("_") and k not in ("command",)}
    options = {k: v for k, v in options.items() if not k.endswith("_cmd")}
    try:
        handler = getattr(importlib.import_module(module_name), func_name)
        code = int(handler(**options) or 0)
        sys.stdout.flush()  # here, so that a reader that went away (``| head``) is reported like any error
        return code
    except AugmentError as exc:
        print(f"augment: error: {_capped(str(exc))}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # no second error at exit
        print("augment: error: the output was closed before everything was written (broken pipe)", file=sys.stderr)
        return 2
    except OSError as exc:
        if exc.filename is None:
            raise
        print(f"augment: error: cannot write or read {str(exc.filename)!r}: {exc.strerror}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("augment: interrupted", file=sys.stderr)
        return 130


MESSAGE_LIMIT = 4000
"""Characters of an error message printed (values in messages are cut already; this bounds the rest)."""


def _capped(text: str) -> str:
    return text if len(text) <= MESSAGE_LIMIT else f"{text[:MESSAGE_LIMIT]}... ({len(text) - MESSAGE_LIMIT:,} more characters)"


def entry() -> None:
    """The ``augment`` command: ``main``, then exit without the interpreter's slow teardown (every
    output is committed by then; see ``augment.process``)."""
    from .process import exit_now

    code = main()
    exit_now(code)


if __name__ == "__main__":
    entry()
