"""Handlers of ``augment train``: build a ``TrainConfig`` from YAML + flags, run it, print the summary."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from ..errors import InputError
from ..recipe.load import apply_overrides, read_yaml, set_dotted, validate
from .options import AverageOptions, TrainOptions

# TrainOptions field → TrainConfig field (dotted for nested model fields); None values mean "not given".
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


def train(opts: TrainOptions) -> int:
    """``augment train``: train or resume the run in ``opts.out``; the ``_FLAG_FIELDS`` flags override the config."""
    from ..motion.training.loop import train_run

    cfg = build_config(opts.config, {flag: getattr(opts, flag) for flag in _FLAG_FIELDS}, opts.set_values)
    if opts.show_config:
        print(json.dumps(cfg.model_dump(mode="json"), indent=2))
        return 0
    summary = train_run(cfg, Path(opts.out), progress=not (opts.no_progress or opts.json))
    if opts.json:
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


def average(opts: AverageOptions) -> int:
    """``augment average``: the weighted average of fine-tuned checkpoints as a new checkpoint."""
    import json as json_lib

    from ..motion.training.average import average_checkpoints
    from ..motion.training.checkpoint import read_config, resolve_checkpoint
    from ..motion.training.train import resolve_training_rig

    checkpoints = opts.checkpoints
    rig_spec = opts.rig or read_config(resolve_checkpoint(checkpoints[0])).get("train", {}).get("rig") or "builtin"
    summary = average_checkpoints(checkpoints, parse_weights(opts.weights, len(checkpoints)),
                                  resolve_training_rig(rig_spec), Path(opts.out), opts.performances)
    if opts.json:
        print(json_lib.dumps(summary, indent=2))
    else:
        parts = ", ".join(f"{Path(s['checkpoint']).name} × {s['weight']:.3f}" for s in summary["sources"])
        val = summary["validation"]
        print(f"averaged {parts} into {summary['out']}: validation {val['face_mm']:.3f} mm face, "
              f"{val['all_mm']:.3f} mm whole mesh")
    return 0
