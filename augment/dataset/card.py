"""The dataset card: ``README.md`` of a finished dataset (recipe in brief, counts, classes, label
conventions, the licences of its inputs, how to check it). Built from the resolved recipe, the
manifest rows and the first sequence's ``labels.json``; written before the checksums."""

from __future__ import annotations

import json
from collections import Counter
from pathlib import Path
from typing import Any

from ..io.files import write_text

LICENCES = {
    "ict": "ICT Face Model Light (USC Institute for Creative Technologies): MIT licence",
    "builtin": "augment's built-in procedural head: the same licence as augment (MIT)",
    "takes": "Live Link Face takes (alexdjulin/LiveLinkFace-CSV-Retarget-For-Motionbuilder, "
             "JMTechArt/Pipeline-Examples): MIT licence",
    "hdri": "HDR environment maps: CC0 for the shared set (Poly Haven, via pmndrs/assets); maps of your own "
            "keep their licence",
    "shipped_model": "augment's shipped motion model, trained on the Live Link takes above "
                     "(and ICT for the ICT model): MIT licence",
}


def _dist(value: Any) -> str:
    """A recipe distribution in a few words."""
    if not isinstance(value, dict):
        return str(value)
    kind = value.get("dist")
    if kind == "constant":
        return str(value["value"])
    if kind == "choice":
        return "one of " + ", ".join(map(str, value["values"]))
    return kind + "(" + ", ".join(f"{k}={v}" for k, v in value.items() if k != "dist" and v is not None) + ")"


def _motion(r: dict[str, Any]) -> str:
    if r["decoder"] != "model":
        return "the takes' blend weights straight through the rig"
    return f"the motion model ({r.get('checkpoint') or 'the checkpoint shipped for the rig'})"


def _licences(recipe: dict[str, Any]) -> list[str]:
    rig = recipe["rig"]
    out = [LICENCES.get(rig, f"rig {rig!r}: a user-supplied rig; its own licence applies")]
    if recipe["decoder"] == "model":
        out.append(LICENCES["shipped_model"] if not recipe.get("checkpoint") else
                   f"motion model {Path(recipe['checkpoint']).name!r}: user-supplied; its own licence applies")
    if recipe["performance"]["takes"]:
        out.append(LICENCES["takes"] + " (takes used: " + ", ".join(Path(t).name for t in
                                                                    recipe["performance"]["takes"]) + ")")
    if recipe["scene"]["hdri"]:
        out.append(LICENCES["hdri"] + f" ({len(recipe['scene']['hdri'])} pattern(s))")
    return out


def _counts(rows: list[dict[str, Any]]) -> list[str]:
    frames = sum(r["n_frames"] for r in rows)
    images = sum(r["n_frames"] * len(r["cameras"]) for r in rows)
    cams = sorted({c for r in rows for c in r["cameras"]})
    sources = Counter(r["performance"]["source"] for r in rows)
    templates = Counter(r["scene"].get("template", "?") for r in rows)
    return [f"- sequences: {len(rows)}; frames: {frames}; images per pass: {images} (cameras: {', '.join(cams)})",
            "- performance sources: " + ", ".join(f"{k} {v}" for k, v in sorted(sources.items())),
            "- scene templates: " + ", ".join(f"{k} {v}" for k, v in sorted(templates.items()))]


def dataset_card(recipe: dict[str, Any], rows: list[dict[str, Any]], labels: dict[str, Any] | None,
                 version: str | None) -> str:
    """Markdown text of the card. recipe: the resolved recipe (``Recipe.model_dump(mode="json")``)."""
    r, out = recipe, recipe["output"]
    lines = [f"# {r['name']}", "",
             f"Synthetic 4D face data made by augment {version or '(unknown version)'} from the recipe in "
             "`recipe.yaml` (every default filled in: `resolved.yaml`), root seed "
             f"{r['seed']} (`seed.txt`); package versions in `versions.json`.", "",
             "## Recipe in brief", "",
             f"- rig: {r['rig']}; motion: {_motion(r)}",
             f"- identity: {r['identity']['source']}; performance: {_dist(r['performance']['source'])}",
             f"- duration: {_dist(r['timing']['duration_s'])} s at {_dist(r['timing']['fps'])} fps",
             f"- scene: {_dist(r['scene']['template'])}; randomised: {r['scene']['randomize']}; "
             f"HDRIs: {len(r['scene']['hdri'])} pattern(s); shutter: {_dist(r['scene']['shutter'])}",
             f"- render: {r['render']['width']} x {r['render']['height']} px, {r['render']['spp']} spp, "
             f"denoise {r['render']['denoise']}",
             f"- written: images {', '.join(out['images'])}; geometry {', '.join(out['geometry'])}; "
             f"labels {', '.join(out['labels'])}", "",
             "## Counts", "", *_counts(rows), ""]
    if labels is not None:
        lines += ["## Segmentation classes", "", "| id | class |", "|---|---|",
                  *[f"| {k} | {v} |" for k, v in sorted(labels["classes"].items(), key=lambda kv: int(kv[0]))], "",
                  "## Label conventions", "",
                  *[f"- {k.replace('_', ' ')}: {labels[k]}" for k in
                    ("camera_convention", "world_frame", "geometry_frame", "landmarks") if k in labels],
                  "- units: " + ", ".join(f"{k} {v}" for k, v in labels["units"].items()), ""]
    lines += ["## Licences of the inputs", "", *[f"- {x}" for x in _licences(r)], "",
              "## Checking it", "",
              "`checksums.sha256` lists the sha256 of every file of the run; `augment verify <this folder>` "
              "(or `sha256sum -c checksums.sha256` here) checks them.", ""]
    return "\n".join(lines)


def write_card(root: Path, recipe: dict[str, Any], rows: list[dict[str, Any]], version: str | None) -> None:
    labels = None
    if rows:
        path = root / f"seq_{int(rows[0]['id']):06d}" / "labels.json"
        labels = {k: v for k, v in json.loads(path.read_text()).items() if k != "frames"}
    write_text(root / "README.md", dataset_card(recipe, rows, labels, version))
