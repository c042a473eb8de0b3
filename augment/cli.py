"""Command line: argument parsing only. Each command calls one function named by a ``module:function``
string, imported when the command runs (so ``augment --help`` stays fast and imports no torch/mitsuba).

Each command's arguments are the fields of its options class (``commands.options``): the parser is
built from the class, and the handler takes one frozen instance of it and returns an exit code.
``AugmentError`` becomes a one-line message and exit code 2.
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib
import os
import sys
from typing import Any

from .commands.options import (AverageOptions, DoctorOptions, FitOptions, IctImportOptions, ListOptions,
                               ObjdirImportOptions, PerfImportOptions, PerfInfoOptions, RenderOptions, RigInfoOptions,
                               Sim2RealOptions, TrainOptions)
from .commands.options_animate import (DenoiseOptions, ExtrapolateOptions, InpaintOptions, InterpolateOptions,
                                       RetargetOptions, RetimeOptions, SampleOptions)
from .commands.options_dataset import (ExportOptions, InspectOptions, PreviewOptions, RunOptions, ValidateOptions,
                                       VerifyOptions)
from .errors import AugmentError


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


def _add_options(p: argparse.ArgumentParser, options: type) -> None:
    """One argument per field of ``options`` (``commands.options.arg``), in field order."""
    for f in dataclasses.fields(options):
        flags, kwargs = f.metadata["flags"], f.metadata["argparse"]
        if flags:
            p.add_argument(*flags, dest=f.name, default=f.metadata["default"], **kwargs)
        else:
            p.add_argument(f.name, default=f.metadata["default"], **kwargs)


def options_from(namespace: argparse.Namespace, options: type) -> Any:
    """The ``options`` object of a parsed command: each field from the namespace entry of its name."""
    return options(**{f.name: getattr(namespace, f.name) for f in dataclasses.fields(options)})


@dataclasses.dataclass(frozen=True)
class Command:
    """A subcommand: its handler (``module:function`` under ``augment.commands``, imported when it
    runs) takes one ``options`` object and returns an exit code."""

    name: str
    handler: str
    options: type
    help: str


@dataclasses.dataclass(frozen=True)
class Group:
    """A command with subcommands (``augment rig import ict``); ``dest`` names the one chosen."""

    name: str
    help: str
    dest: str
    commands: tuple[Command | Group, ...]


COMMANDS: tuple[Command | Group, ...] = (
    Command("list", "discover:list_items", ListOptions,
            "what is available: scene templates, HDR maps, rigs, shipped checkpoints (nothing is downloaded)"),
    Command("doctor", "discover:doctor", DoctorOptions,
            "the render variant and why, libLLVM, OIDN, Ray, torch, CPU/GPU and the shared data found"),
    Group("rig", "import and inspect face rigs", "rig_cmd", (
        Group("import", "import a face rig into the native format", "import_cmd", (
            Command("ict", "rig:import_ict", IctImportOptions, "import the ICT Face Model Light"),
            Command("objdir", "rig:import_objdir", ObjdirImportOptions, "import a neutral OBJ plus blend-shape OBJs"))),
        Command("info", "rig:info", RigInfoOptions, "counts, parts, expression names, landmarks, units"))),
    Group("perf", "import and inspect performances", "perf_cmd", (
        Command("import", "perf:import_csv", PerfImportOptions, "read Live Link Face CSVs into a performance file"),
        Command("info", "perf:info", PerfInfoOptions, "frames, duration, per-channel range, blink count"))),
    Command("fit", "perf:fit", FitOptions, "mesh sequence → blend weights (bounded least squares)"),
    Command("train", "motion:train", TrainOptions, "train the 4D motion model on real performances"),
    Command("average", "motion:average", AverageOptions,
            "average the weights of checkpoints fine-tuned from one start (refits latents, validates)"),
    Command("validate", "run:validate", ValidateOptions, "check a recipe: every error names its field"),
    Command("run", "run:run", RunOptions, "render a recipe into a labelled dataset"),
    Command("inspect", "dataset:inspect", InspectOptions, "counts and coverage histograms of a dataset"),
    Command("preview", "dataset:preview", PreviewOptions, "contact sheet PNG and an MP4 per sequence"),
    Command("export", "dataset:export", ExportOptions, "WebDataset shards or COCO keypoints"),
    Command("verify", "dataset:verify", VerifyOptions,
            "check every file of a dataset against its checksums.sha256 (exit 2 naming a bad file)"),
    Command("render", "render:render", RenderOptions, "render a rig driven by a take (images + labels)"),
    Group("animate", "motion applications: sample, retarget, interpolate, retime, inpaint, ...", "animate_cmd", (
        Command("sample", "animate:sample", SampleOptions, "random performances from the fitted code Gaussian, any length"),
        Command("retarget", "animate:retarget", RetargetOptions, "a take carried onto other identities (same z_perf)"),
        Command("interpolate", "animate:interpolate", InterpolateOptions,
                "code interpolation between two takes of different lengths"),
        Command("extrapolate", "animate:extrapolate", ExtrapolateOptions, "decode longer than the input window"),
        Command("retime", "animate:retime", RetimeOptions,
                "speed up, slow down or warp a take through the continuous time input"),
        Command("inpaint", "animate:inpaint", InpaintOptions,
                "key-frames, gaps, missing regions or two blended takes → full motion"),
        Command("denoise", "animate:denoise", DenoiseOptions, "project a noisy sequence onto the model"))),
    Group("eval", "measure what a dataset is worth on real photographs", "eval_cmd", (
        Command("sim2real", "eval:sim2real", Sim2RealOptions,
                "train a 68-point landmark network on a dataset, measure it on real photographs"),)),
)
"""Every subcommand, in the order ``augment --help`` lists them."""


def _add(sub: argparse._SubParsersAction, entry: Command | Group) -> None:
    if isinstance(entry, Group):
        inner = sub.add_parser(entry.name, help=entry.help).add_subparsers(dest=entry.dest, required=True)
        for child in entry.commands:
            _add(inner, child)
        return
    p = sub.add_parser(entry.name, help=entry.help, description=entry.help)
    _add_options(p, entry.options)
    p.set_defaults(_command=entry)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="augment", description="Synthetic 4D face data for training face trackers.")
    parser.add_argument("--version", action="version", version=f"augment {_version()}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for entry in COMMANDS:
        _add(sub, entry)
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
    command: Command = args._command
    module_name, func_name = command.handler.split(":")
    try:
        handler = getattr(importlib.import_module(f"augment.commands.{module_name}"), func_name)
        code = int(handler(options_from(args, command.options)) or 0)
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
