"""Handlers of ``augment list templates|hdri|rigs|checkpoints`` and ``augment doctor``.

Both only look: nothing is downloaded (the ICT rig is reported as found or not, never fetched),
and mitsuba is not imported here; the variant is chosen the way rendering chooses it, by probes
in child processes.
"""

from __future__ import annotations

import importlib
import importlib.metadata
import json as jsonlib
import os
import platform
import shutil
import subprocess
from pathlib import Path
from typing import Any, Callable

from ..errors import InputError
from .options import DoctorOptions, ListOptions

REPO = Path(__file__).resolve().parents[2]
SHARED = REPO.parent / "shared"
"""The shared real data next to the repository (``../shared``), as the tests and HDRI lookup use it."""

RIG_DESCRIPTIONS = {
    "builtin": "the procedural head shipped with the package (augment/assets/builtin_rig.npz)",
    "ict": "ICT Face Model Light (MIT), imported from ICT-FaceKit and cached",
}


def _yaml_comment(path: Path) -> str:
    """The first comment line of a template, its one-line description."""
    for line in path.read_text().splitlines():
        if line.startswith("#"):
            return line.lstrip("#").strip()
    return ""


def _templates() -> list[dict[str, Any]]:
    from ..scene.templates import scenes_dir, template_names

    return [{"name": n, "path": str(scenes_dir() / f"{n}.yaml"),
             "description": _yaml_comment(scenes_dir() / f"{n}.yaml")} for n in template_names()]


def _hdri() -> list[dict[str, Any]]:
    from ..scene.assets.panoramas import hdri_dirs, panorama_names

    out = []
    for name in panorama_names():
        path = next(d / name for d in hdri_dirs() if (d / name).is_file())
        out.append({"name": name, "path": str(path),
                    "description": f"{path.stat().st_size / 1e6:.1f} MB in {path.parent}"})
    return out


def ict_status() -> dict[str, Any]:
    """Whether the ICT data is found locally (``$AUGMENT_ICT_PATH`` or the cache), never downloading."""
    from ..rig.ict import find_ict_source

    try:
        source = find_ict_source()
    except InputError as exc:
        return {"found": False, "source": None, "why": str(exc)}
    if source is None:
        return {"found": False, "source": None,
                "why": "not found locally (set $AUGMENT_ICT_PATH to a FaceXModel folder or archive; "
                       "otherwise its first use downloads it into the cache)"}
    return {"found": True, "source": str(source), "why": f"found at {source}"}


def _rigs() -> list[dict[str, Any]]:
    from ..rig.resolve import NAMED

    out = []
    for name in NAMED:
        status = {"found": True, "source": "shipped", "why": "always available"} if name == "builtin" else ict_status()
        desc = RIG_DESCRIPTIONS.get(name, "a named rig")
        out.append({"name": name, "found": status["found"], "source": status["source"],
                    "description": f"{desc}; {status['why']}"})
    return out


def _checkpoints() -> list[dict[str, Any]]:
    from ..motion.training.checkpoint_files import ASSETS, read_config

    out = []
    for folder in sorted(p for p in ASSETS.glob("*_motion") if (p / "config.json").is_file()):
        meta = read_config(folder)
        rig, model = meta.get("rig", {}), meta.get("model", {})
        out.append({"name": folder.name.removesuffix("_motion"), "path": str(folder),
                    "description": f"{model.get('kind', '?')} {model.get('output', '?')} model for rig "
                                   f"{rig.get('name', '?')!r} ({rig.get('n_vertices', '?')} vertices), "
                                   f"{meta.get('parameters', 0):,} parameters, {meta.get('step', 0):,} steps"})
    return out


LISTS: dict[str, Callable[[], list[dict[str, Any]]]] = {
    "templates": _templates, "hdri": _hdri, "rigs": _rigs, "checkpoints": _checkpoints}
"""What ``augment list`` can list → the function that finds the entries (name, description, ...)."""


def list_items(opts: ListOptions) -> int:
    """Print one line per scene template, HDR map, named rig or shipped checkpoint."""
    what = opts.what
    entries = LISTS[what]()
    if opts.json:
        print(jsonlib.dumps(entries, indent=2))
        return 0
    if not entries:
        print(f"no {what} found")
    width = max((len(e["name"]) for e in entries), default=0)
    for e in entries:
        print(f"{e['name']:<{width}}  {e['description']}")
    return 0


# ---- doctor ------------------------------------------------------------------------------------
def _variant() -> dict[str, Any]:
    from ..render.variant import choose_variant, cuda_possible, llvm_candidates

    forced = os.environ.get("AUGMENT_MI_VARIANT")
    variant = choose_variant()  # probes in child processes: mitsuba never enters this one
    llvm = os.environ.get("DRJIT_LIBLLVM_PATH")
    if forced:
        why = "set by $AUGMENT_MI_VARIANT"
    elif variant.startswith("cuda"):
        why = "a GPU ran the CUDA probe"
    elif variant.startswith("llvm"):
        why = f"{'no GPU' if not cuda_possible() else 'the CUDA probe failed'}; libLLVM {llvm} ran the probe"
    else:
        why = "no GPU and no working libLLVM >= 16 (slow)"
    try:
        version = importlib.metadata.version("mitsuba")
    except importlib.metadata.PackageNotFoundError:
        version = None
    return {"mitsuba_version": version, "mitsuba_variant": variant, "variant_reason": why,
            "libllvm": llvm, "libllvm_candidates": llvm_candidates()}


def _imports(module: str) -> dict[str, Any]:
    """Whether ``module`` imports, its version and the error when it does not."""
    try:
        mod = importlib.import_module(module)
    except Exception as exc:  # any failure to import is the answer, not an error of doctor
        return {"ok": False, "version": None, "error": f"{type(exc).__name__}: {exc}"}
    version = getattr(mod, "__version__", None)
    if version is None:
        try:
            version = importlib.metadata.version(module)
        except importlib.metadata.PackageNotFoundError:
            version = None
    return {"ok": True, "version": str(version) if version is not None else None, "error": None}


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _gpus() -> dict[str, Any]:
    smi = shutil.which("nvidia-smi")
    if smi is None:
        return {"nvidia_smi": None, "gpus": []}
    try:
        out = subprocess.run([smi, "--query-gpu=name", "--format=csv,noheader"], capture_output=True, text=True,
                             timeout=20)
        names = [n.strip() for n in out.stdout.splitlines() if n.strip()] if out.returncode == 0 else []
    except (subprocess.TimeoutExpired, OSError):
        names = []
    return {"nvidia_smi": smi, "gpus": names}


def _shared() -> dict[str, Any]:
    out: dict[str, Any] = {}
    for name in ("ict-facekit", "performances", "hdri"):
        folder = SHARED / name
        files = [p for p in folder.rglob("*") if p.is_file()] if folder.is_dir() else []
        out[name] = {"path": str(folder), "found": bool(files), "files": len(files)}
    return out


def doctor_report() -> dict[str, Any]:
    """Everything ``augment doctor`` prints, as one flat-ish dict."""
    report = _variant()
    report["oidn"] = _imports("pyoidn")
    report["ray"] = _imports("ray")
    report["torch"] = _imports("torch")
    if report["torch"]["ok"]:
        import torch

        report["torch"]["threads"] = torch.get_num_threads()
    report["cpu_model"] = _cpu_model()
    report["cpu_count"] = os.cpu_count()
    report["cpus_usable"] = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    report.update(_gpus())
    report["ict"] = ict_status()
    report["shared"] = _shared()
    return report


def _yes(entry: dict[str, Any]) -> str:
    return f"yes ({entry['version']})" if entry["ok"] else f"no ({entry['error']})"


def doctor(opts: DoctorOptions) -> int:
    """Print the render variant and why, libLLVM, optional packages, CPU/GPU and the shared data found."""
    r = doctor_report()
    if opts.json:
        print(jsonlib.dumps(r, indent=2))
        return 0
    torch_line = _yes(r["torch"]) + (f", {r['torch']['threads']} threads" if r["torch"]["ok"] else "")
    lines = [
        ("mitsuba", f"{r['mitsuba_version']}, variant {r['mitsuba_variant']}: {r['variant_reason']}"),
        ("libLLVM", r["libllvm"] or f"none used (candidates: {r['libllvm_candidates'] or 'none'})"),
        ("OIDN", _yes(r["oidn"])), ("Ray", _yes(r["ray"])), ("torch", torch_line),
        ("CPU", f"{r['cpu_model']}, {r['cpu_count']} cores ({r['cpus_usable']} usable)"),
        ("GPU", ", ".join(r["gpus"]) or ("nvidia-smi found, no GPU listed" if r["nvidia_smi"] else "none (no nvidia-smi)")),
        ("ICT rig", r["ict"]["why"]),
    ]
    lines += [(f"shared/{k}", f"{v['files']} files in {v['path']}" if v["found"] else f"missing ({v['path']})")
              for k, v in r["shared"].items()]
    for key, value in lines:
        print(f"{key:<20} {value}")
    return 0
