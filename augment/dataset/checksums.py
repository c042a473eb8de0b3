"""sha256 manifests of a dataset, written by ``augment run`` and checked by ``augment verify``.

Each sequence gets ``seq_XXXXXX/checksums.sha256`` (its files, hashed by the process that wrote
them, just before the folder is committed); when a run finishes, ``checksums.sha256`` at the top
lists every file of the run (the top-level files, each sequence's files and their own checksum
lists) and is written last, atomically. Both use the ``sha256sum`` format (``<hex>  <path>``), so
``sha256sum -c checksums.sha256`` checks a dataset too. Exports and previews written later
(``webdataset/``, ``preview/``, ``coverage.png``, …) are not listed.
"""

from __future__ import annotations

from pathlib import Path

from ..errors import InputError
from ..io.files import sha256_file, write_text
from .layout import SEQ_PREFIX, DatasetLayout

MANIFEST = "checksums.sha256"
RUN_FILES = ("recipe.yaml", "resolved.yaml", "seed.txt", "versions.json", "manifest.jsonl", "README.md")
"""Top-level files a run writes (those present are listed)."""


def _lines(entries: list[tuple[str, str]]) -> str:
    return "".join(f"{digest}  {name}\n" for name, digest in entries)


def _files(folder: Path) -> list[str]:
    """Every file under ``folder`` as sorted relative POSIX paths, hidden names and the list itself excluded."""
    out = []
    for p in folder.rglob("*"):
        rel = p.relative_to(folder)
        if p.is_file() and not any(part.startswith(".") for part in rel.parts) and rel.as_posix() != MANIFEST:
            out.append(rel.as_posix())
    return sorted(out)


def write_sequence_checksums(folder: Path) -> None:
    """``folder/checksums.sha256`` of every file in one (complete, not yet committed) sequence folder."""
    write_text(folder / MANIFEST, _lines([(name, sha256_file(folder / name)) for name in _files(folder)]))


def parse(text: str, source: str) -> list[tuple[str, str]]:
    """``sha256sum`` lines → [(path, hex digest)]; a malformed line is an InputError naming ``source``."""
    entries = []
    for n, line in enumerate(text.splitlines(), start=1):
        digest, sep, name = line.partition("  ")
        if not sep or len(digest) != 64 or not name:
            raise InputError(f"{source}: line {n} is not '<sha256>  <path>': {line[:80]!r}")
        entries.append((name, digest))
    return entries


def write_dataset_checksums(root: Path) -> int:
    """Write ``root/checksums.sha256`` (last, atomically); returns the number of files it lists."""
    entries = [(name, sha256_file(root / name)) for name in RUN_FILES if (root / name).is_file()]
    for i in DatasetLayout(root).committed():
        seq = root / f"{SEQ_PREFIX}{i:06d}"
        listed = seq / MANIFEST
        if not listed.is_file():  # a sequence written before per-sequence lists existed
            write_sequence_checksums(seq)
        entries += [(f"{seq.name}/{name}", digest) for name, digest in parse(listed.read_text(), str(listed))]
        entries.append((f"{seq.name}/{MANIFEST}", sha256_file(listed)))
    write_text(root / MANIFEST, _lines(entries))
    return len(entries)


def verify_dataset(root: Path) -> tuple[int, list[str]]:
    """(files checked, problems): every listed file must exist with its sha256, and every file in a
    sequence folder must be listed. A problem names the file relative to ``root``."""
    listing = root / MANIFEST
    if not listing.is_file():
        raise InputError(f"{str(root)!r} has no {MANIFEST} (it is written when `augment run` finishes)")
    entries = parse(listing.read_text(), str(listing))
    problems = []
    for name, digest in entries:
        path = root / name
        if not path.is_file():
            problems.append(f"{name}: missing")
        elif sha256_file(path) != digest:
            problems.append(f"{name}: sha256 differs from {MANIFEST}")
    listed = {name for name, _ in entries}
    for seq in sorted(p for p in root.iterdir() if p.is_dir() and p.name.startswith(SEQ_PREFIX)):
        problems += [f"{seq.name}/{n}: not in {MANIFEST}" for n in _files(seq) if f"{seq.name}/{n}" not in listed]
        if (seq / MANIFEST).is_file() and f"{seq.name}/{MANIFEST}" not in listed:
            problems.append(f"{seq.name}/{MANIFEST}: not in {MANIFEST}")
    return len(entries), problems
