"""Handlers of ``augment train``: build a ``TrainConfig`` from YAML + flags, run it, print the summary."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from ..errors import InputError
from ..recipe.load import apply_overrides, read_yaml, set_dotted, validate

# CLI flag → TrainConfig field (dotted for nested model fields); None values mean "not given".
_FLAG_FIELDS = {
    "rig": "rig", "performances": "performances", "steps": "steps", "batch_size": "batch_size", "lr": "lr",
    "seed": "seed", "device": "device", "threads": "threads", "val_every": "val_every",
    "model_kind": "model.kind", "output": "model.output", "init": "init_from",
}


def build_config(config: str | None = None, overrides: dict[str, Any] | None = None,
                 set_values: list[str] | None = None, source: str = "train config"):
    """YAML file (optional) + flag overrides + ``key.sub=value`` strings → a validated ``TrainConfig``."""
    from ..motion.training.train import TrainConfig

    tree = read_yaml(config, "train config") if config else {}
    for flag, value in (overrides or {}).items():
        if value is not None:
            set_dotted(tree, _FLAG_FIELDS[flag], value, f"--{flag.replace('_', '-')}")
    return validate(TrainConfig, apply_overrides(tree, set_values or []), config or source)


def train(out: str, config: str | None = None, set_values: list[str] | None = None, no_progress: bool = False,
          show_config: bool = False, **flags: Any) -> int:
    """``augment train``: train or resume the run in ``out``; ``flags`` are the ``_FLAG_FIELDS`` and ``json``."""
    from ..motion.training.loop import train_run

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


def parse_weights(text: str | None, n: int) -> list[float]:
    """``--weights 2,1,1`` → [2.0, 1.0, 1.0]; None → n equal weights."""
    if text is None:
        return [1.0] * n
    try:
        return [float(x) for x in text.split(",")]
    except ValueError as exc:
        raise InputError(f"--weights {text!r}: expected comma-separated numbers, e.g. 2,1,1") from exc


def average(checkpoints: list[str], out: str, weights: str | None = None, rig: str | None = None,
            performances: list[str] | None = None, json: bool = False) -> int:
    """``augment average``: the weighted average of fine-tuned checkpoints as a new checkpoint."""
    import json as json_lib

    from ..motion.training.average import average_checkpoints
    from ..motion.training.checkpoint import read_config, resolve_checkpoint
    from ..motion.training.train import resolve_training_rig

    rig_spec = rig or read_config(resolve_checkpoint(checkpoints[0])).get("train", {}).get("rig") or "builtin"
    summary = average_checkpoints(checkpoints, parse_weights(weights, len(checkpoints)),
                                  resolve_training_rig(rig_spec), Path(out), performances)
    if json:
        print(json_lib.dumps(summary, indent=2))
    else:
        parts = ", ".join(f"{Path(s['checkpoint']).name} × {s['weight']:.3f}" for s in summary["sources"])
        val = summary["validation"]
        print(f"averaged {parts} into {summary['out']}: validation {val['face_mm']:.3f} mm face, "
              f"{val['all_mm']:.3f} mm whole mesh")
    return 0
