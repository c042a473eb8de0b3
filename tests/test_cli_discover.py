"""``augment list`` and ``augment doctor``: what they find, in text and JSON, without downloading."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from augment import cli
from augment.rig import ict


@pytest.fixture
def no_download(monkeypatch: pytest.MonkeyPatch) -> None:
    def refuse(*_a, **_k):
        raise AssertionError("a discovery command tried to download the ICT-FaceKit")

    monkeypatch.setattr(ict, "download_ict", refuse)


def _json_of(capsys: pytest.CaptureFixture, *argv: str) -> object:
    assert cli.main(list(argv)) == 0
    return json.loads(capsys.readouterr().out)


def test_list_templates_and_hdri(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys) -> None:
    scenes, hdri = tmp_path / "scenes", tmp_path / "hdri"
    scenes.mkdir()
    hdri.mkdir()
    (scenes / "beach.yaml").write_text("# Beach: bright sun.\nspp: 4\n")
    (scenes / "cave.yaml").write_text("spp: 4\n# Cave: one torch.\n")
    (hdri / "sky_1k.hdr").write_bytes(b"x" * 2_000_000)
    (hdri / "notes.txt").write_text("not a map")
    monkeypatch.setenv("AUGMENT_SCENES_DIR", str(scenes))
    monkeypatch.setenv("AUGMENT_HDRI_DIR", str(hdri))

    assert cli.main(["list", "templates"]) == 0
    assert capsys.readouterr().out.splitlines() == ["beach  Beach: bright sun.", "cave   Cave: one torch."]
    entries = _json_of(capsys, "list", "hdri", "--json")
    assert entries[0] == {"name": "sky_1k.hdr", "path": str(hdri / "sky_1k.hdr"), "description": f"2.0 MB in {hdri}"}
    assert "notes.txt" not in [e["name"] for e in entries]


def test_list_rigs_reports_ict_without_downloading(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys,
                                                   no_download) -> None:
    monkeypatch.setenv("AUGMENT_CACHE", str(tmp_path / "cache"))
    monkeypatch.delenv("AUGMENT_ICT_PATH", raising=False)
    rigs = {e["name"]: e for e in _json_of(capsys, "list", "rigs", "--json")}
    assert set(rigs) == {"builtin", "ict"}
    assert rigs["builtin"]["found"] and not rigs["ict"]["found"]
    assert "AUGMENT_ICT_PATH" in rigs["ict"]["description"]

    folder = tmp_path / "FaceXModel"
    folder.mkdir()
    (folder / ict.NEUTRAL).write_text("v 0 0 0\n")
    monkeypatch.setenv("AUGMENT_ICT_PATH", str(folder))
    assert cli.main(["list", "rigs"]) == 0
    line = [ln for ln in capsys.readouterr().out.splitlines() if ln.startswith("ict")][0]
    assert line.endswith(f"found at {folder}")

    monkeypatch.setenv("AUGMENT_ICT_PATH", str(tmp_path / "nothing-here"))
    rigs = {e["name"]: e for e in _json_of(capsys, "list", "rigs", "--json")}
    assert not rigs["ict"]["found"] and "nothing-here" in rigs["ict"]["description"]


def test_list_checkpoints_names_the_shipped_ones(capsys) -> None:
    entries = {e["name"]: e for e in _json_of(capsys, "list", "checkpoints", "--json")}
    assert set(entries) == {"builtin", "ict"}
    for name, entry in entries.items():
        assert Path(entry["path"], "config.json").is_file()
        assert f"rig {name!r}" in entry["description"]


def _help(capsys, *argv: str) -> str:
    with pytest.raises(SystemExit) as exit_:
        cli.main([*argv, "--help"])
    assert exit_.value.code == 0
    return " ".join(capsys.readouterr().out.split())  # argparse wraps lines: compare on single spaces


@pytest.mark.parametrize("argv, shown", [
    (("run",), ["output folder; the dataset goes to OUT/<recipe name> (default: datasets_out)",
                "(needs the 'ray' extra) (default: local)"]),
    (("animate", "sample"), ["sequences to sample (default: 4)", "frame rate of takes and outputs (default: 30.0)"]),
    (("render",), ["frames a:b to render (b exclusive) (default: 0:1)"]),
    (("export",), ["samples per WebDataset shard (default: 1000)"]),
    (("eval", "sim2real"), ["samples per step (default: 32)", "where to train (default: auto)"]),
])
def test_help_shows_defaults(capsys, argv: tuple[str, ...], shown: list[str]) -> None:
    text = _help(capsys, *argv)
    for phrase in shown:
        assert phrase in text
    # a help that speaks of its own default, a flag and a None default get no second one
    assert "(default: None)" not in text and "(default: False)" not in text


def test_help_names_a_default_once(capsys) -> None:
    text = _help(capsys, "run")
    assert "(default: local, the cores / workers; ray, 1 per task)" in text
    assert "1 per task) (default:" not in text


def test_bare_augment_prints_the_top_level_help(capsys) -> None:
    assert cli.main([]) == 0
    out = capsys.readouterr()
    assert out.out.startswith("usage: augment") and out.err == ""
    for command in ("list", "doctor", "run", "validate", "animate"):
        assert f"\n    {command} " in out.out


def test_bare_augment_command_exits_zero() -> None:
    import subprocess
    import sys

    done = subprocess.run([sys.executable, "-m", "augment.cli"], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0 and done.stdout.startswith("usage: augment"), done.stderr


DOCTOR_FIELDS = {"mitsuba_version", "mitsuba_variant", "variant_reason", "libllvm", "libllvm_candidates", "oidn",
                 "ray", "torch", "cpu_model", "cpu_count", "cpus_usable", "nvidia_smi", "gpus", "ict", "shared"}


def test_doctor_json_has_every_field_and_keeps_mitsuba_out() -> None:
    import os
    import subprocess
    import sys

    script = ("import contextlib, io, json, sys\nfrom augment import cli\nbuf = io.StringIO()\n"
              "with contextlib.redirect_stdout(buf):\n    code = cli.main(['doctor', '--json'])\n"
              "print(json.dumps({'code': code, 'report': json.loads(buf.getvalue()),\n"
              "                  'imported': sorted({'mitsuba', 'drjit'} & set(sys.modules))}))\n")
    env = {k: v for k, v in os.environ.items() if k not in ("AUGMENT_MI_VARIANT", "DRJIT_LIBLLVM_PATH")}
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300, env=env)
    assert done.returncode == 0, done.stderr
    result = json.loads(done.stdout.splitlines()[-1])
    report = result["report"]
    assert result["code"] == 0 and result["imported"] == []  # the variant is probed in children only
    assert set(report) == DOCTOR_FIELDS
    assert report["mitsuba_variant"] in ("cuda_ad_rgb", "llvm_ad_rgb", "scalar_rgb") and report["variant_reason"]
    if report["mitsuba_variant"] == "llvm_ad_rgb":
        assert Path(report["libllvm"]).is_file() and report["libllvm"] in report["libllvm_candidates"]
    for package in ("oidn", "ray", "torch"):
        assert set(report[package]) >= {"ok", "version", "error"}
        assert report[package]["ok"] == (report[package]["error"] is None)
    assert report["torch"]["ok"] and report["torch"]["threads"] >= 1
    assert report["cpu_count"] == os.cpu_count() and 1 <= report["cpus_usable"] <= report["cpu_count"]
    assert isinstance(report["gpus"], list) and set(report["ict"]) == {"found", "source", "why"}
    assert set(report["shared"]) == {"ict-facekit", "performances", "hdri"}


def test_doctor_text_forced_variant_and_missing_shared(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys,
                                                       no_download) -> None:
    from augment.commands import discover
    from augment.render import variant

    (tmp_path / "hdri").mkdir()
    (tmp_path / "hdri" / "a.hdr").write_bytes(b"x")
    monkeypatch.setattr(discover, "SHARED", tmp_path)
    monkeypatch.setenv("AUGMENT_MI_VARIANT", "scalar_rgb")
    variant.choose_variant.cache_clear()
    try:
        assert cli.main(["doctor"]) == 0
    finally:
        variant.choose_variant.cache_clear()
    lines = dict(line.split(None, 1) for line in capsys.readouterr().out.splitlines() if " " in line)
    assert lines["mitsuba"].endswith("variant scalar_rgb: set by $AUGMENT_MI_VARIANT")
    assert lines["shared/hdri"] == f"1 files in {tmp_path / 'hdri'}"
    assert lines["shared/performances"] == f"missing ({tmp_path / 'performances'})"
