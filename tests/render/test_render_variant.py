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


def test_pattern_spp_is_what_mitsubas_samplers_take():
    """The renderer asks for exactly the samples the sampler takes (no rounding warning, honest
    spp in the manifest): multijitter's a x b grid rule, and any count for independent."""
    from augment.render import mitsuba as R
    from augment.scene.model import pattern_spp

    for n in range(1, 150):
        taken = R.mi.load_dict({"type": "multijitter", "sample_count": n}).sample_count()
        assert pattern_spp("multijitter", n) == taken, n
        assert pattern_spp("independent", n) == n
    assert pattern_spp("multijitter", 32) == 35


def test_workers_take_the_parents_choice_without_probing(monkeypatch):
    """child_env() carries the choice; a process started with it never runs a probe."""
    env = variant.child_env()
    assert env["AUGMENT_MI_VARIANT"] == variant.choose_variant()
    if env["AUGMENT_MI_VARIANT"].startswith("llvm"):
        assert env["DRJIT_LIBLLVM_PATH"] == os.environ["DRJIT_LIBLLVM_PATH"]

    def no_probe(*args, **kwargs):
        raise AssertionError("probed although the variant was handed over")

    monkeypatch.setattr(variant, "_probe", no_probe)
    for key, value in env.items():
        monkeypatch.setenv(key, value)
    variant.choose_variant.cache_clear()
    try:
        assert variant.choose_variant() == env["AUGMENT_MI_VARIANT"]
    finally:
        variant.choose_variant.cache_clear()


def test_the_cuda_probe_is_skipped_only_where_nothing_of_cuda_exists(monkeypatch):
    calls = []
    monkeypatch.setattr(variant, "_probe", lambda v, *a, **k: calls.append(v) or v.startswith("llvm"))
    monkeypatch.delenv("AUGMENT_MI_VARIANT", raising=False)
    for possible in (False, True):
        monkeypatch.setattr(variant, "cuda_possible", lambda possible=possible: possible)
        variant.choose_variant.cache_clear()
        calls.clear()
        try:
            variant.choose_variant()
        finally:
            variant.choose_variant.cache_clear()
        assert ("cuda_ad_rgb" in calls) == possible, calls
