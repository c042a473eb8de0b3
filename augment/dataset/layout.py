"""Dataset folder layout, atomic per-sequence commit, manifest and resume.

```
datasets_out/<name>/
  recipe.yaml          the recipe exactly as given
  resolved.yaml        the validated recipe with every default filled in (what actually ran)
  versions.json        package and dependency versions, machine, render variant
  seed.txt             the run's root seed
  manifest.jsonl       one JSON row per committed sequence (rebuilt from the sequence folders)
  README.md            the dataset card (dataset.card), written when a run finishes
  checksums.sha256     sha256 of every file above and below (dataset.checksums), written last
  seq_000000/          one folder per sequence, complete or absent
    meta.json          id, seed, length, identity/performance source, scene parameters
    checksums.sha256   sha256 of the sequence's files
    ...                frames, labels, geometry written by io.files
```
A sequence is written into a hidden ``.tmp-seq_XXXXXX-*`` folder and renamed into place only when
complete, so an interrupted run never leaves a partial sequence visible; ``--resume`` deletes the
leftovers and renders only the missing indices.
"""

from __future__ import annotations

import json
import shutil
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterator

from ..errors import InputError
from ..io.files import write_text
from ..io.paths import atomic_dir

SEQ_PREFIX = "seq_"
TMP_PREFIX = ".tmp-"


def sequence_name(index: int) -> str:
    return f"{SEQ_PREFIX}{index:06d}"


@dataclass(frozen=True)
class DatasetLayout:
    """Paths of one dataset folder."""

    root: Path
    """The dataset folder, ``<out>/<recipe name>``."""

    @property
    def manifest(self) -> Path:
        return self.root / "manifest.jsonl"

    def sequence_dir(self, index: int) -> Path:
        return self.root / sequence_name(index)

    def committed(self) -> list[int]:
        """Indices of the sequences that are complete (their folder exists under its final name)."""
        if not self.root.is_dir():
            return []
        out = []
        for p in self.root.iterdir():
            if p.is_dir() and p.name.startswith(SEQ_PREFIX) and (p / "meta.json").is_file():
                try:
                    out.append(int(p.name[len(SEQ_PREFIX):]))
                except ValueError:
                    continue
        return sorted(out)

    def remove_partial(self) -> int:
        """Delete leftovers of interrupted sequence writes; returns how many were removed."""
        if not self.root.is_dir():
            return 0
        stale = [p for p in self.root.iterdir() if p.name.startswith(TMP_PREFIX)]
        for p in stale:
            shutil.rmtree(p, ignore_errors=True) if p.is_dir() else p.unlink(missing_ok=True)
        return len(stale)

    @contextmanager
    def sequence_writer(self, index: int) -> Iterator[Path]:
        """Yield an empty hidden folder; on success it is renamed to ``seq_XXXXXX`` in one step."""
        self.root.mkdir(parents=True, exist_ok=True)
        final = self.sequence_dir(index)
        if final.exists():
            raise InputError(f"sequence folder {str(final)!r} exists already (use --resume to keep it)")
        from .checksums import write_sequence_checksums

        with atomic_dir(final, prefix=f"{TMP_PREFIX}{final.name}-") as tmp:
            yield tmp
            if not (tmp / "meta.json").is_file():
                raise RuntimeError(f"sequence {index} was written without meta.json")
            write_sequence_checksums(tmp)  # hashed by the process that wrote the files, before the commit

    def rebuild_manifest(self) -> int:
        """Rewrite ``manifest.jsonl`` from the committed sequences' ``meta.json``; returns the row count."""
        rows = []
        for i in self.committed():
            rows.append(json.loads((self.sequence_dir(i) / "meta.json").read_text()))
        write_text(self.manifest, "".join(json.dumps(r, sort_keys=True) + "\n" for r in rows))
        return len(rows)

    def read_manifest(self) -> list[dict[str, Any]]:
        if not self.manifest.is_file():
            raise InputError(f"{str(self.root)!r} is not a dataset folder (no manifest.jsonl)")
        return [json.loads(line) for line in self.manifest.read_text().splitlines() if line.strip()]
