"""Handlers of ``augment train``: build a ``TrainConfig`` from YAML + flags, run it, print the summary."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import yaml
from pydantic import ValidationError

from ..errors import InputError

# CLI flag → TrainConfig field (dotted for nested model fields); None values mean "not given".
_FLAG_FIELDS = {
    "rig": "rig", "performances": "performances", "steps": "steps", "batch_size": "batch_size", "lr": "lr",
    "seed": "seed", "device": "device", "threads": "threads", "val_every": "val_every",
    "model_kind": "model.kind", "output": "model.output",
}


def _set_dotted(tree: dict[str, Any], dotted: str, value: Any) -> None:
    *parents, leaf = dotted.split(".")
    node = tree
    for key in parents:
        child = node.setdefault(key, {})
        if not isinstance(child, dict):
            raise InputError(f"--set {dotted}: {key!r} is not a section")
        node = child
    node[leaf] = value


def load_config_file(path: str | Path) -> dict[str, Any]:
    """The YAML mapping in ``path`` (safe_load); an empty file is an empty mapping."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"train config {str(path)!r} does not exist")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise InputError(f"train config {str(path)!r} is not valid YAML ({exc})") from exc
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise InputError(f"train config {str(path)!r}: expected a mapping of fields, got {type(data).__name__}")
    return data


def build_config(config: str | None = None, overrides: dict[str, Any] | None = None,
                 set_values: list[str] | None = None, source: str = "train config"):
    """YAML file (optional) + flag overrides + ``key.sub=value`` strings → a validated ``TrainConfig``."""
    from .train import TrainConfig

    tree = load_config_file(config) if config else {}
    for flag, value in (overrides or {}).items():
        if value is not None:
            _set_dotted(tree, _FLAG_FIELDS[flag], value)
    for item in set_values or []:
        if "=" not in item:
            raise InputError(f"--set {item!r}: expected key=value")
        key, raw = item.split("=", 1)
        _set_dotted(tree, key.strip(), yaml.safe_load(raw))
    try:
        return TrainConfig.model_validate(tree)
    except ValidationError as exc:
        where = config or source
        problems = "; ".join(f"{'.'.join(str(p) for p in e['loc'])}: {e['msg']}" for e in exc.errors())
        raise InputError(f"{where}: {problems}") from exc


def train(out: str, config: str | None = None, set_values: list[str] | None = None, no_progress: bool = False,
          show_config: bool = False, **flags: Any) -> int:
    """``augment train``: train or resume the run in ``out``; ``flags`` are the ``_FLAG_FIELDS`` and ``json``."""
    from .loop import train_run

    json_out = bool(flags.pop("json", False))
    unknown = set(flags) - set(_FLAG_FIELDS)
    if unknown:
        raise InputError(f"augment train: unknown options {sorted(unknown)}")
    cfg = build_config(config, flags, set_values)
    if show_config:
        print(json.dumps(cfg.model_dump(mode="json"), indent=2))
        return 0
    summary = train_run(cfg, Path(out), progress=not (no_progress or json_out))
    if json_out:
        print(json.dumps(summary, indent=2))
    else:
        val = summary["validation"] or {}
        print(f"trained {summary['step']} steps into {summary['out']}: validation "
              f"{val.get('face_mm', float('nan')):.3f} mm face, {val.get('all_mm', float('nan')):.3f} mm whole mesh "
              f"({summary['parameters']:,} parameters, {summary['seconds']:.0f} s)")
    return 0
