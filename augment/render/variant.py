"""Choose the Mitsuba variant before drjit is imported.

cuda_ad_rgb when a GPU works, else llvm_ad_rgb when a working libLLVM >= 16 is found, else scalar_rgb
with a warning. Each candidate is probed in a CHILD process: a bad libLLVM (15) aborts the whole
interpreter inside drjit, so the parent must never try it itself. ``DRJIT_LIBLLVM_PATH`` is set in
``os.environ`` before the parent imports drjit, which is when drjit reads it.
"""

from __future__ import annotations

import ctypes.util
import glob
import logging
import os
import re
import subprocess
import sys
from functools import lru_cache

log = logging.getLogger(__name__)

MIN_LLVM_MAJOR = 16
_LLVM_GLOBS = ("/usr/lib/x86_64-linux-gnu/libLLVM*.so*", "/usr/lib/aarch64-linux-gnu/libLLVM*.so*",
               "/usr/lib/llvm-*/lib/libLLVM*.so*", "/usr/local/lib/libLLVM*.so*", "/opt/homebrew/opt/llvm/lib/libLLVM*.dylib")
_PROBE = ("import mitsuba as mi, drjit as dr; mi.set_variant({v!r}); "
          "x = dr.arange(mi.Float, 16) * 2; dr.eval(x); print('ok', dr.sum(x))")


def llvm_major(path: str) -> int | None:
    """LLVM major version from a library file name (``libLLVM-15.so.1`` → 15, ``libLLVM.so.19.1`` → 19)."""
    name = os.path.basename(path)
    m = re.match(r"libLLVM(?:-(\d+))?(?:\.[\d.]+)?\.(?:so|dylib)(?:\.(\d+))?", name)
    if not m:
        return None
    major = m.group(1) or m.group(2)
    return int(major) if major else None


def llvm_candidates() -> list[str]:
    """Existing libLLVM files with major >= 16, newest first (an explicit env value goes first)."""
    found: dict[str, int] = {}
    for pattern in _LLVM_GLOBS:
        for p in glob.glob(pattern):
            major = llvm_major(p)
            if major is not None and major >= MIN_LLVM_MAJOR and os.path.isfile(p):
                found[os.path.realpath(p)] = major
    ordered = sorted(found, key=lambda p: -found[p])
    env = os.environ.get("DRJIT_LIBLLVM_PATH")
    if env and os.path.isfile(env) and (llvm_major(env) or MIN_LLVM_MAJOR) >= MIN_LLVM_MAJOR:
        ordered = [env] + [p for p in ordered if p != os.path.realpath(env)]
    return ordered


def _probe(variant: str, llvm_path: str | None, timeout: float = 120.0) -> bool:
    """Run a tiny drjit kernel for ``variant`` in a child process; True when it printed ok."""
    env = dict(os.environ)
    if llvm_path:
        env["DRJIT_LIBLLVM_PATH"] = llvm_path
    try:
        out = subprocess.run([sys.executable, "-c", _PROBE.format(v=variant)], env=env, capture_output=True,
                             text=True, timeout=timeout)
    except (subprocess.TimeoutExpired, OSError):
        return False
    return out.returncode == 0 and "ok" in out.stdout


def cuda_possible() -> bool:
    """False only where no NVIDIA device node, driver or CUDA driver library exists at all: there the
    CUDA probe cannot succeed, and skipping it saves a child interpreter importing Mitsuba."""
    return bool(glob.glob("/dev/nvidia*") or os.path.exists("/proc/driver/nvidia") or os.path.exists("/dev/dxg")
                or ctypes.util.find_library("cuda"))


@lru_cache(maxsize=1)
def choose_variant() -> str:
    """The variant to use; sets ``DRJIT_LIBLLVM_PATH`` for llvm. ``AUGMENT_MI_VARIANT`` forces one."""
    forced = os.environ.get("AUGMENT_MI_VARIANT")
    if forced:
        if forced.startswith("llvm") and not os.environ.get("DRJIT_LIBLLVM_PATH"):
            cands = llvm_candidates()
            if cands:
                os.environ["DRJIT_LIBLLVM_PATH"] = cands[0]
        log.info("mitsuba variant %s (set by AUGMENT_MI_VARIANT)", forced)
        return forced
    if cuda_possible() and _probe("cuda_ad_rgb", None, timeout=60.0):
        log.info("mitsuba variant cuda_ad_rgb (GPU found)")
        return "cuda_ad_rgb"
    for path in llvm_candidates():
        if _probe("llvm_ad_rgb", path):
            os.environ["DRJIT_LIBLLVM_PATH"] = path
            log.info("mitsuba variant llvm_ad_rgb with %s", path)
            return "llvm_ad_rgb"
    log.warning("no GPU and no working libLLVM >= %d: falling back to scalar_rgb (slow)", MIN_LLVM_MAJOR)
    return "scalar_rgb"


def child_env() -> dict[str, str]:
    """Environment entries that hand this process's variant choice to worker processes, so each
    worker skips the probes (two child interpreters importing mitsuba, about 1 s of CPU each time)."""
    env = {"AUGMENT_MI_VARIANT": choose_variant()}
    if os.environ.get("DRJIT_LIBLLVM_PATH"):
        env["DRJIT_LIBLLVM_PATH"] = os.environ["DRJIT_LIBLLVM_PATH"]
    return env


def load_mitsuba():
    """Import mitsuba with the chosen variant set; returns ``(mi, dr)``. Only render/mitsuba.py calls it."""
    variant = choose_variant()
    if "drjit" in sys.modules and variant.startswith("llvm") and not os.environ.get("DRJIT_LIBLLVM_PATH"):
        log.warning("drjit was imported before the variant was chosen; libLLVM may be wrong")
    import drjit as dr
    import mitsuba as mi

    if mi.variant() != variant:
        mi.set_variant(variant)
    return mi, dr
