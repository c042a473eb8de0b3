#!/usr/bin/env bash
# Installs augment and everything it needs on a fresh Debian/Ubuntu machine (idempotent).
#   bash scripts/install.sh          # the package
#   bash scripts/install.sh --test   # the package and the test tools
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}

# Mitsuba's fast CPU variant (llvm_ad_rgb) needs libLLVM >= 16; with 15 drjit aborts. The renderer
# probes for it in a child process and falls back to scalar_rgb when it is missing.
if ! ls /usr/lib/*/libLLVM.so.1[6-9]* /usr/lib/*/libLLVM-1[6-9]*.so* /usr/lib/*/libLLVM.so.2[0-9]* >/dev/null 2>&1; then
  SUDO=""; [ "$(id -u)" -ne 0 ] && command -v sudo >/dev/null && SUDO="sudo"
  if command -v apt-get >/dev/null; then
    $SUDO apt-get install -y -q libllvm19 >/dev/null 2>&1 \
      || { $SUDO apt-get update -q >/dev/null 2>&1 && $SUDO apt-get install -y -q libllvm19 >/dev/null; } \
      || echo "install.sh: could not install libllvm19; rendering will use the slow scalar_rgb variant" >&2
  fi
fi

# The CPU build of torch first: a bare `torch` requirement would pull a multi-GB CUDA build.
if ! $PY -c "import torch" >/dev/null 2>&1; then
  $PY -m pip install -q "torch==2.13.0"
fi
# denoise: OIDN for RGB (the shipped scene templates denoise); test: pytest, hypothesis, Ray.
EXTRA="[denoise]"
[ "${1:-}" = "--test" ] && EXTRA="[denoise,test,ray]"
$PY -m pip install -q -e ".${EXTRA}"
