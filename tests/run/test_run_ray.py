"""The Ray backend gives the same dataset as the local one, also when a worker is killed mid-task."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

from augment.cli import main
from augment.dataset.layout import DatasetLayout

from test_run_pipeline import _recipe, _same_sequence

ray = pytest.importorskip("ray")
psutil = pytest.importorskip("psutil")


def _processes(matches) -> list[tuple[psutil.Process, str]]:
    """(process, its command line and name) for every process whose text ``matches``."""
    out = []
    for p in psutil.process_iter(["name", "cmdline"]):
        text = " ".join(p.info["cmdline"] or []) + " " + (p.info["name"] or "")
        if matches(text):
            out.append((p, text))
    return out


def _task_workers() -> list[psutil.Process]:
    return [p for p, _ in _processes(lambda text: "ray::_sequence_task" in text)]


def _ray_daemons() -> list[str]:
    return [text[:80] for _, text in _processes(lambda text: "raylet" in text or "gcs_server" in text)]


def _instance_processes(port: int) -> list[tuple[psutil.Process, str]]:
    """The processes of the Ray instance whose GCS listens on ``port`` (each names it on its command line)."""
    return _processes(lambda text: f":{port} " in text or f"_port={port}" in text)


@pytest.mark.slow
def test_ray_equals_local_and_survives_a_killed_worker(tmp_path, perf_dir):
    recipe = _recipe(tmp_path, perf_dir, timing={"duration_s": 0.6, "fps": 20}, sequences=4)
    assert main(["run", str(recipe), "--out", str(tmp_path / "local"), "--no-progress"]) == 0
    local = DatasetLayout(tmp_path / "local" / "rigrun")

    out = tmp_path / "ray"
    layout = DatasetLayout(out / "rigrun")
    proc = subprocess.Popen([sys.executable, "-m", "augment.cli", "run", str(recipe), "--out", str(out),
                             "--backend", "ray", "--workers", "2", "--no-progress"],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    killed = None
    deadline = time.time() + 180
    while killed is None and time.time() < deadline and proc.poll() is None:
        busy = layout.root.is_dir() and any(p.name.startswith(".tmp-") for p in layout.root.iterdir())
        workers = _task_workers() if busy else []
        if workers:
            killed = workers[0].pid
            os.kill(killed, signal.SIGKILL)
        time.sleep(0.02)
    output, _ = proc.communicate(timeout=300)
    assert proc.returncode == 0, output
    assert killed is not None, "no Ray worker was seen mid-sequence to kill"
    assert layout.committed() == local.committed() == [0, 1, 2, 3]
    for i in range(4):
        _same_sequence(local.sequence_dir(i), layout.sequence_dir(i))


@pytest.mark.slow
def test_ray_bad_checkpoint_fails_with_the_drivers_message_and_writes_nothing(tmp_path, perf_dir):
    """Ray starts and its workers load while the driver checks the inputs (``ray_session``); when that
    check fails, the error is the driver's own, nothing is written and the Ray instance is shut down."""
    recipe = _recipe(tmp_path, perf_dir, timing={"duration_s": 0.6, "fps": 20}, sequences=2)
    bad = tmp_path / "no_such_checkpoint"
    proc = subprocess.run([sys.executable, "-m", "augment.cli", "run", str(recipe), "--out", str(tmp_path / "o"),
                           "--backend", "ray", "--workers", "2", "--no-progress", "--set", "decoder=model",
                           "--set", f"checkpoint={bad}"], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert str(bad) in proc.stderr and "Traceback" not in proc.stderr
    assert not (tmp_path / "o").exists()
    deadline = time.time() + 30  # Ray's own daemons exit shortly after its shutdown
    while time.time() < deadline and _ray_daemons():
        time.sleep(0.2)
    assert _ray_daemons() == []


def test_only_this_machine_tells_a_single_node_here_from_a_cluster():
    """Joining a running instance: its task slots load ahead and skip the variant probes only when it
    is this machine alone."""
    from types import SimpleNamespace

    from augment.run.ray_backend import _only_this_machine

    def fake(*nodes):
        return SimpleNamespace(nodes=lambda: [{"Alive": alive, "NodeManagerAddress": ip} for ip, alive in nodes],
                               util=SimpleNamespace(get_node_ip_address=lambda: "10.0.0.5"))

    assert _only_this_machine(fake(("10.0.0.5", True)))
    assert _only_this_machine(fake(("10.0.0.5", True), ("10.0.0.9", False)))  # a node that left
    assert not _only_this_machine(fake(("10.0.0.5", True), ("10.0.0.9", True)))
    assert not _only_this_machine(fake(("10.0.0.9", True)))


@pytest.mark.slow
def test_ray_joins_a_running_instance_and_equals_local(tmp_path, perf_dir):
    """``--ray-address`` joins an instance started beforehand (``ray start --head``, as for many
    short jobs); the dataset equals the local backend's and the instance keeps running. A run
    without ``--ray-address`` meanwhile starts its own instance. Only the started instance is
    stopped afterwards (``ray stop`` would stop every instance on the machine)."""
    import socket

    recipe = _recipe(tmp_path, perf_dir, timing={"duration_s": 0.6, "fps": 20}, sequences=2)
    assert main(["run", str(recipe), "--out", str(tmp_path / "local"), "--no-progress"]) == 0
    with socket.socket() as s:
        s.bind(("", 0))
        port = s.getsockname()[1]
    subprocess.run([sys.executable, "-m", "ray.scripts.scripts", "start", "--head", f"--port={port}", "--num-cpus=2",
                    "--include-dashboard=false", "--disable-usage-stats"], check=True, capture_output=True, timeout=120)
    try:  # "auto": the instance started last, this one (it also finds the instance's auth token)
        proc = subprocess.run([sys.executable, "-m", "augment.cli", "run", str(recipe), "--out", str(tmp_path / "ray"),
                               "--backend", "ray", "--ray-address", "auto", "--no-progress"],
                              capture_output=True, text=True, timeout=300)
        assert proc.returncode == 0, proc.stdout + proc.stderr
        assert any("gcs_server" in text for _, text in _instance_processes(port)), "the joined instance was shut down"
        # without --ray-address a run starts its own instance, also while another one is running
        own = subprocess.run([sys.executable, "-m", "augment.cli", "run", str(recipe), "--out", str(tmp_path / "own"),
                              "--backend", "ray", "--workers", "2", "--no-progress"],
                             capture_output=True, text=True, timeout=300)
        assert own.returncode == 0, own.stdout + own.stderr
    finally:
        for p, _ in _instance_processes(port):
            p.kill()
    local = DatasetLayout(tmp_path / "local" / "rigrun")
    for other in ("ray", "own"):
        layout = DatasetLayout(tmp_path / other / "rigrun")
        assert layout.committed() == local.committed() == [0, 1]
        for i in range(2):
            _same_sequence(local.sequence_dir(i), layout.sequence_dir(i))


def test_an_infeasible_local_request_is_refused_before_ray_starts(tmp_path, perf_dir):
    """`--workers 1 --threads 2` would start a 1-CPU instance and queue 2-CPU tasks for ever; it is
    refused at once, naming both figures, with nothing written (a subprocess: a hang fails the test)."""
    recipe = _recipe(tmp_path, perf_dir)
    out = tmp_path / "o"
    proc = subprocess.run([sys.executable, "-m", "augment.cli", "run", str(recipe), "--out", str(out), "--backend",
                           "ray", "--workers", "1", "--threads", "2", "--no-progress"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    assert "2 CPUs" in proc.stderr and "has 1 (--workers)" in proc.stderr and "Traceback" not in proc.stderr
    assert not out.exists()


def test_feasibility_names_the_request_and_the_largest_node():
    from augment.errors import AugmentError
    from augment.run.ray_backend import check_feasible

    nodes = [{"Alive": True, "Resources": {"CPU": 4.0}}, {"Alive": True, "Resources": {"CPU": 2.0}},
             {"Alive": False, "Resources": {"CPU": 64.0}}]
    check_feasible(nodes, 4)
    with pytest.raises(AugmentError, match=r"asks for 8 CPU\(s\).*largest of the 2 live node\(s\) has 4 CPU\(s\) "
                                           r"\(cluster total 6\)"):
        check_feasible(nodes, 8)
    with pytest.raises(AugmentError, match="has none"):
        check_feasible([], 1)


def test_a_cluster_where_no_node_fits_a_task_fails_at_once(tmp_path):
    """Joining a running instance (here a 1-CPU one) with 2-CPU tasks: an error naming the resources
    as the session opens, not tasks waiting in Ray's infeasible queue."""
    from augment.errors import AugmentError
    from augment.run.ray_backend import ray_session

    ray.init(address="local", num_cpus=1, include_dashboard=False, log_to_driver=False, configure_logging=False)
    try:
        with pytest.raises(AugmentError, match=r"asks for 2 CPU\(s\).*has 1 CPU\(s\)"):
            with ray_session("{}", str(tmp_path), 1, "auto", threads=2):
                pass
    finally:
        ray.shutdown()
