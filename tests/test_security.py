"""Untrusted files: no pickle on any load path, YAML only through safe_load, checkpoints in safetensors."""

from __future__ import annotations

import re
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "augment"

FORBIDDEN = {
    r"\bpickle\.loads?\(": "pickle.load",
    r"\bcloudpickle\.loads?\(": "cloudpickle.load",
    r"allow_pickle\s*=\s*True": "np.load(allow_pickle=True)",
    r"\byaml\.(?:load|unsafe_load|full_load)\(": "yaml.load without SafeLoader",
    r"\byaml\.Loader\b|\byaml\.UnsafeLoader\b": "an unsafe YAML loader",
    r"(?<![\w.])(?:eval|exec)\(": "builtin eval/exec",
}


def _sources() -> list[Path]:
    return sorted(PACKAGE.rglob("*.py"))


def test_no_unsafe_deserialisation_in_the_package():
    hits = []
    for path in _sources():
        text = path.read_text()
        for pattern, what in FORBIDDEN.items():
            for m in re.finditer(pattern, text):
                line = text[: m.start()].count("\n") + 1
                hits.append(f"{path.relative_to(PACKAGE.parent)}:{line}: {what}")
    assert not hits, "\n".join(hits)


def test_every_torch_load_is_weights_only():
    for path in _sources():
        for m in re.finditer(r"\btorch\.load\(([^)]*)\)", path.read_text()):
            assert "weights_only=True" in m.group(1), f"{path}: torch.load without weights_only=True"


def test_every_np_load_forbids_pickle():
    for path in _sources():
        for m in re.finditer(r"\bnp\.load\(([^)]*)\)", path.read_text()):
            assert "allow_pickle=False" in m.group(1), f"{path}: np.load without allow_pickle=False"


def test_the_scan_finds_what_it_looks_for(tmp_path):
    # The patterns must match the calls they forbid (a scan that matches nothing proves nothing).
    bad = "import pickle\npickle.load(f)\nnp.load(p, allow_pickle=True)\nyaml.load(s)\neval(code)\n"
    found = [what for pattern, what in FORBIDDEN.items() if re.search(pattern, bad)]
    assert found == ["pickle.load", "np.load(allow_pickle=True)", "yaml.load without SafeLoader", "builtin eval/exec"]
    assert not any(re.search(p, "model.eval()\ndr.eval(x)\n") for p in FORBIDDEN)
