"""rigctl on a real Dask cluster: a `dask scheduler` and two `dask worker` processes on
localhost (random free ports), and the same rows as the embedded cluster's."""

import json
import subprocess
import time

import pytest

from helpers import rigctl_json

STARTUP_TIMEOUT_S = 120
SWEEP = ("sweep", "--scenario", "fig8a", "--grid", "controller.lambda=0.6,0.8,1.0",
         "--grid", "controller.omega_d=3.1,5", "--chunk", "1", "--quiet")


def _scheduler_address(path, process):
    deadline = time.monotonic() + STARTUP_TIMEOUT_S
    while time.monotonic() < deadline:
        if process.poll() is not None:
            raise AssertionError(f"dask scheduler exited {process.returncode}")
        try:
            return json.loads(path.read_text())["address"]
        except (OSError, ValueError, KeyError):
            time.sleep(0.2)
    raise AssertionError("dask scheduler wrote no scheduler file")


def test_a_running_cluster_gives_the_rows_of_the_embedded_one(tmp_path):
    from distributed import Client
    scheduler_file = tmp_path / "scheduler.json"
    processes = [subprocess.Popen(
        ["dask", "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
         "--scheduler-file", str(scheduler_file)],
        stdout=subprocess.DEVNULL, stderr=open(tmp_path / "scheduler.log", "w"))]
    try:
        address = _scheduler_address(scheduler_file, processes[0])
        for i in range(2):
            processes.append(subprocess.Popen(
                ["dask", "worker", address, "--host", "127.0.0.1", "--nthreads", "1",
                 "--no-dashboard", "--name", f"rig-test-{i}", "--death-timeout", "60"],
                stdout=subprocess.DEVNULL, stderr=open(tmp_path / f"worker{i}.log", "w")))
        with Client(address, timeout=STARTUP_TIMEOUT_S) as client:
            client.wait_for_workers(2, timeout=STARTUP_TIMEOUT_S)
        remote = rigctl_json(*SWEEP, "--scheduler", address)
        local = rigctl_json(*SWEEP, "--workers", "1")
    finally:
        for process in reversed(processes):
            process.terminate()
        for process in processes:
            try:
                process.wait(timeout=30)
            except subprocess.TimeoutExpired:
                process.kill()
    assert remote["engine"]["workers"] == 2 and local["engine"]["workers"] == 1
    assert remote["runs"] == local["runs"] == 6
    assert remote["rows"] == local["rows"]
    assert [(r["controller.lambda"], r["controller.omega_d"]) for r in remote["rows"]] == [
        (0.6, 3.1), (0.6, 5), (0.8, 3.1), (0.8, 5), (1.0, 3.1), (1.0, 5)]


def test_no_scheduler_there_is_a_clear_error(tmp_path):
    import socket
    with socket.socket() as s:  # a port with nothing listening on it
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    from helpers import rigctl
    result = rigctl(*SWEEP, "--scheduler", f"tcp://127.0.0.1:{port}", check=False)
    assert result.returncode == 2, result.stderr
    assert f"--scheduler tcp://127.0.0.1:{port}: no Dask scheduler answered" in result.stderr


def test_a_worker_with_other_sources_is_refused():
    from types import SimpleNamespace

    from rig_core import _jit
    from rig_core.study.engine import KernelPlugin, SourceMismatch, run_chunk
    with pytest.raises(SourceMismatch, match="tcp://w:1 runs other rig_core sources"):
        KernelPlugin("0" * 16).setup(SimpleNamespace(address="tcp://w:1"))
    with pytest.raises(SourceMismatch, match=_jit.SOURCE_DIGEST):
        run_chunk(None, 0, 1, "0" * 16)
