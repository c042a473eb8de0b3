"""Each command's parser is built from its frozen options class, and its handler gets one instance."""

from __future__ import annotations

import argparse
import dataclasses
import subprocess
import sys

import pytest

from augment import cli
from augment.commands.options_animate import InpaintOptions
from augment.commands.options_dataset import RunOptions


def _leaves(entries=cli.COMMANDS, path=()):
    for entry in entries:
        if isinstance(entry, cli.Group):
            yield from _leaves(entry.commands, path + (entry.name,))
        else:
            yield path + (entry.name,), entry


LEAVES = dict(_leaves())


def _subparser(path: tuple[str, ...]) -> argparse.ArgumentParser:
    parser = cli.build_parser()
    for name in path:
        sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
        parser = sub.choices[name]
    return parser


@pytest.mark.parametrize("path", sorted(LEAVES), ids=" ".join)
def test_the_parser_has_one_argument_per_field(path):
    command = LEAVES[path]
    parser = _subparser(path)
    dests = [a.dest for a in parser._actions if a.dest != "help"]
    fields = dataclasses.fields(command.options)
    assert dests == [f.name for f in fields]
    assert all(f.metadata["argparse"].get("help") for f in fields), "every field is documented by its help"
    assert command.options.__dataclass_params__.frozen
    module, func = command.handler.split(":")
    assert callable(getattr(__import__(f"augment.commands.{module}", fromlist=[func]), func))


def test_the_handler_gets_one_options_object(monkeypatch):
    from augment.commands import run as run_cmd

    seen = []
    monkeypatch.setattr(run_cmd, "run", lambda opts: seen.append(opts) or 7)
    assert cli.main(["run", "r.yaml", "--set", "a=1", "--set", "b=2", "--workers", "3", "--resume"]) == 7
    assert seen == [RunOptions(recipe="r.yaml", set_values=["a=1", "b=2"], workers=3, resume=True)]
    with pytest.raises(dataclasses.FrozenInstanceError):
        seen[0].workers = 1


def test_options_defaults_are_the_command_line_defaults():
    """An options object built in code means what the same command line without flags means."""
    args = cli.build_parser().parse_args(["animate", "inpaint", "--out", "o", "--take", "t.csv"])
    assert cli.options_from(args, InpaintOptions) == InpaintOptions(out="o", take="t.csv")
    assert InpaintOptions(out="o").steps == 150 and InpaintOptions(out="o").gap is None
    assert RunOptions(recipe="r").set_values == [] and RunOptions(recipe="r").set_values is not RunOptions(
        recipe="r").set_values
    with pytest.raises(TypeError):
        RunOptions()  # the recipe is required, as on the command line


def test_parsing_every_command_loads_no_torch_or_mitsuba():
    script = ("import sys\nfrom augment import cli\ncli.build_parser()\n"
              "print(sorted({'torch', 'mitsuba', 'drjit', 'matplotlib'} & set(sys.modules)))")
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0 and done.stdout.strip() == "[]", done.stdout + done.stderr
