"""Where the package keeps caches, and path helpers shared by every stage."""

from __future__ import annotations

import os
import shutil
import tempfile
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

from ..errors import InputError


def cache_dir() -> Path:
    """The user cache folder: ``$AUGMENT_CACHE`` or ``$XDG_CACHE_HOME/augment`` (``~/.cache/augment``)."""
    if os.environ.get("AUGMENT_CACHE"):
        return Path(os.environ["AUGMENT_CACHE"]).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "augment"


def _current_umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


_UMASK = _current_umask()
FILE_MODE = 0o666 & ~_UMASK
"""Mode of files we write: what ``open()`` would give (mkstemp's 0600 would hide datasets from other users)."""
DIR_MODE = 0o777 & ~_UMASK
"""Mode of folders made with mkdtemp, likewise."""


@contextmanager
def atomic_path(final: Path | str, suffix: str | None = None) -> Iterator[Path]:
    """Yield a temporary path beside ``final``; rename it onto ``final`` only if the block succeeds.

    Readers never see a half-written file, and a failed write leaves nothing behind.
    """
    final = Path(final)
    final.parent.mkdir(parents=True, exist_ok=True)
    sfx = final.suffix if suffix is None else suffix
    fd, tmp = tempfile.mkstemp(prefix=f".{final.stem}.", suffix=f".tmp{sfx}", dir=final.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        if tmp_path.exists():
            os.chmod(tmp_path, FILE_MODE)
        os.replace(tmp_path, final)
    except BaseException:
        tmp_path.unlink(missing_ok=True)
        raise


@contextmanager
def atomic_dir(final: Path | str, prefix: str | None = None, replace: bool = False) -> Iterator[Path]:
    """Yield an empty hidden folder beside ``final`` (named ``prefix``…, default ``.<name>.``); rename it
    onto ``final`` only if the block succeeds. ``final`` must be absent or an empty folder, unless
    ``replace``: then an existing ``final`` is renamed aside, the new folder takes its name, and
    the old one is deleted (the caller decides that ``final`` is its own to replace).

    Readers never see a half-written folder, and a failed write (an error raised in the block)
    leaves nothing behind and the old ``final`` untouched.
    """
    final = Path(final)
    final.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=prefix or f".{final.name}.", dir=final.parent))
    os.chmod(tmp, DIR_MODE)
    try:
        yield tmp
        if replace and final.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{final.name}.old-", dir=final.parent))
            os.replace(final, old / final.name)
            try:
                os.replace(tmp, final)
            except BaseException:
                os.replace(old / final.name, final)
                raise
            finally:
                shutil.rmtree(old, ignore_errors=True)
            return
        if final.is_dir():
            final.rmdir()  # an empty folder only: rmdir refuses anything else
        os.replace(tmp, final)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def inside(root: Path | str, relative: str | Path) -> Path:
    """``root / relative`` resolved, refusing anything that escapes ``root`` (``..``, absolute paths)."""
    root_r = Path(root).resolve()
    out = (root_r / relative).resolve()
    if out != root_r and root_r not in out.parents:
        raise InputError(f"path {str(relative)!r} escapes the output folder {str(root_r)!r}")
    return out


def check_output_dir(path: Path | str, flag: str = "--out") -> Path:
    """Refuse, before anything is written, an output folder that is a file, lies under a file, or
    whose nearest existing folder cannot be written. Returns ``path``."""
    path = Path(path)
    probe = path
    while not probe.exists() and probe != probe.parent:
        probe = probe.parent
    if probe.exists() and not probe.is_dir():
        where = "is a file" if probe == path else f"lies under the file {str(probe)!r}"
        raise InputError(f"{flag} {str(path)!r} {where}; expected a folder")
    if not os.access(probe, os.W_OK | os.X_OK):
        raise InputError(f"{flag} {str(path)!r}: {str(probe)!r} is not writable")
    return path
