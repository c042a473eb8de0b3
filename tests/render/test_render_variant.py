"""Variant choice: libLLVM version parsing, candidates >= 16 only, probing in a child process."""

from __future__ import annotations

import os

import pytest

from augment.render import variant


@pytest.mark.parametrize("name, major", [("libLLVM-15.so.1", 15), ("libLLVM.so.19.1", 19), ("libLLVM-19.so", 19),
                                         ("libLLVM-14.0.6.so.1", 14), ("libLLVM.dylib", None), ("libfoo.so", None)])
def test_llvm_major_from_file_name(name, major):
    assert variant.llvm_major(name) == major


def test_candidates_never_include_llvm_15():
    for path in variant.llvm_candidates():
        assert (variant.llvm_major(path) or 99) >= variant.MIN_LLVM_MAJOR, path


def test_a_crashing_probe_is_reported_and_we_carry_on(monkeypatch):
    # A bad libLLVM aborts the interpreter inside drjit; the probe runs in a child, so an abort there is
    # just "False" here. Simulated with a child that aborts.
    monkeypatch.setattr(variant, "_PROBE", "import os; os.abort()  # {v!r}")
    assert variant._probe("llvm_ad_rgb", "/usr/lib/x86_64-linux-gnu/libLLVM-15.so.1", timeout=60) is False
    monkeypatch.setattr(variant, "_PROBE", "print('ok')  # {v!r}")
    assert variant._probe("llvm_ad_rgb", None, timeout=60) is True


def test_chosen_variant_is_vectorized_here_and_sets_the_library():
    v = variant.choose_variant()
    assert v in ("cuda_ad_rgb", "llvm_ad_rgb", "scalar_rgb")
    if v == "llvm_ad_rgb":
        assert (variant.llvm_major(os.path.realpath(os.environ["DRJIT_LIBLLVM_PATH"])) or 0) >= 16
    if os.path.exists("/usr/lib/x86_64-linux-gnu/libLLVM.so.19.1"):
        assert v in ("cuda_ad_rgb", "llvm_ad_rgb")
