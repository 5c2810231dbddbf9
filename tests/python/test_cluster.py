"""The driver on a real multi-process Dask cluster: `dask-scheduler` and `dask-worker`
processes on 127.0.0.1 (Debian's python3-distributed), the CLI run with ``--scheduler``.

Five schedulers are started at once for the module: one with two workers that import the built
module (a worker is killed mid-run there), two with a worker whose PYTHONPATH lacks it, one
with no worker, one that gives up on a task when its worker dies. The driver runs from a folder other than the workers' with relative paths, as
it would on a cluster's login node. Every process is started in its own session and stopped at
the end of the module; the fixture then checks that no process of any of them is left.

Run with Debian's interpreter: ``PF_PYTHON_PATH=build/release/python /usr/bin/python3 -m pytest
-q tests/python -k cluster``.
"""

import importlib.util
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time

import numpy as np
import pytest

import pointfan
from pointfan import distributed
from conftest import BUNNY_POINTS, common_rows, sorted_rows

#: 16 tiles of the 200,000-point bunny: a tile stage of several seconds on two workers, long
#: enough to kill one while it runs a tile.
CLUSTER_TILES = 16
TILE_POINTS = BUNNY_POINTS // CLUSTER_TILES
CHUNK_POINTS = BUNNY_POINTS // 2
#: As test_distributed.py: normals equal to the single-machine ones for this share of points,
#: a normal being equal when its cosine to the single-machine one exceeds SAME_NORMAL_COSINE
#: (float32 plane normals of the same candidates); fan triangles in common for this share
#: (rings equal wherever the tile holds the neighbourhood, so only kNN ties could differ).
NORMALS_AGREEMENT = 0.9999
SAME_NORMAL_COSINE = 0.999
FANS_AGREEMENT = 0.999
#: Seconds: a process to start and register (the machine may be loaded by builds), a driver
#: run, the processes to stop on SIGTERM before SIGKILL.
START_TIMEOUT = 60
RUN_TIMEOUT = 180
STOP_TIMEOUT = 10
#: Seconds between two looks at the scheduler while waiting for a tile to be running.
POLL = 0.02


def _command(script, module):
    """Debian's dask-scheduler / dask-worker, else the same CLI through this interpreter."""
    path = shutil.which(script) or (f"/usr/bin/{script}" if os.access(f"/usr/bin/{script}",
                                                                       os.X_OK) else None)
    return [path] if path else [sys.executable, "-m", module]


SCHEDULER = _command("dask-scheduler", "distributed.cli.dask_scheduler")
WORKER = _command("dask-worker", "distributed.cli.dask_worker")


class Processes:
    """Processes started by the tests, each in its own session (so that its whole group can
    be signalled), stopped by stop_all."""

    def __init__(self, folder):
        self.folder = folder
        self.started = []

    def start(self, name, args, env=None, cwd=None):
        path = os.path.join(self.folder, f"{name}.log")
        with open(path, "w") as log:
            proc = subprocess.Popen(args, env=env, cwd=cwd or self.folder, stdout=log,
                                    stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                    start_new_session=True)
        proc.log_path = path
        self.started.append(proc)
        return proc

    def stop_all(self):
        """SIGTERM to every group still running, SIGKILL after STOP_TIMEOUT; returns the
        groups in which a process is still alive afterwards (none, or the test fails)."""
        for proc in self.started:
            if proc.poll() is None:
                _signal_group(proc.pid, signal.SIGTERM)
        deadline = time.time() + STOP_TIMEOUT
        for proc in self.started:
            try:
                proc.wait(timeout=max(0.1, deadline - time.time()))
            except subprocess.TimeoutExpired:
                _signal_group(proc.pid, signal.SIGKILL)
                proc.wait(timeout=STOP_TIMEOUT)
        left = []
        for proc in self.started:
            # After SIGTERM a group may still hold a child of the leader: kill it too.
            if _signal_group(proc.pid, 0):
                _signal_group(proc.pid, signal.SIGKILL)
                time.sleep(0.5)
                if _signal_group(proc.pid, 0):
                    left.append(proc.pid)
        return left


def _signal_group(pgid, signum):
    """Sends signum to the process group; False when no process of it is left."""
    try:
        os.killpg(pgid, signum)
        return True
    except ProcessLookupError:
        return False


def _wait_for(what, predicate, timeout=START_TIMEOUT):
    deadline = time.time() + timeout
    while time.time() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(0.1)
    raise AssertionError(f"{what}: not within {timeout} s")


def _read_scheduler_file(path):
    try:
        with open(path) as f:
            return json.load(f)
    except (FileNotFoundError, json.JSONDecodeError):  # not yet written, or half-written
        return None


class Cluster:
    def __init__(self, name, procs, folder, workers, worker_env, dashboard=False,
                 scheduler_env=None):
        self.name = name
        self.folder = folder
        self.scheduler_file = os.path.join(folder, f"{name}-scheduler.json")
        args = SCHEDULER + ["--host", "127.0.0.1", "--port", "0", "--scheduler-file",
                            self.scheduler_file, "--dashboard-address", "127.0.0.1:0",
                            "--idle-timeout", "600"]
        if not dashboard:
            args.append("--no-dashboard")
        self.scheduler = procs.start(f"{name}-scheduler", args, env=scheduler_env)
        self.info = None
        self.workers = []
        self._pending = (procs, workers, worker_env)

    def start_workers(self):
        """After the scheduler file is there (its port is chosen by the scheduler)."""
        self.info = _wait_for(f"{self.name}: the scheduler file",
                              lambda: _read_scheduler_file(self.scheduler_file))
        procs, workers, env = self._pending
        for i in range(workers):
            # Each worker in its own folder (its cwd too): none shares the driver's.
            home = os.path.join(self.folder, f"{self.name}-worker-{i}")
            os.makedirs(home)
            self.workers.append(procs.start(
                f"{self.name}-worker-{i}",
                WORKER + [self.address, "--nthreads", "1", "--memory-limit", "1GB",
                          "--no-dashboard", "--no-nanny", "--local-directory", home,
                          "--name", f"{self.name}-{i}", "--death-timeout", "60"],
                env=env, cwd=home))

    @property
    def address(self):
        return self.info["address"]

    def client(self):
        from distributed import Client

        client = Client(self.address, timeout=START_TIMEOUT)
        client.wait_for_workers(len(self.workers), timeout=START_TIMEOUT)
        return client


@pytest.fixture(scope="module")
def clusters(tmp_path_factory):
    """{"good": two workers with the module, "bare" and "doomed": one worker without it each
    (the doomed one is made to take a task, and closes), "empty": no worker, "fragile": one
    worker, a task given up after one death}, started together; every process stopped at the
    end, and checked gone."""
    folder = str(tmp_path_factory.mktemp("cluster"))
    procs = Processes(folder)
    bare_env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    try:
        found = {
            "good": Cluster("good", procs, folder, 2, dict(os.environ), dashboard=True),
            "bare": Cluster("bare", procs, folder, 1, bare_env),
            "doomed": Cluster("doomed", procs, folder, 1, bare_env),
            "empty": Cluster("empty", procs, folder, 0, None),
            # Gives up on a task as soon as one worker dies running it (Dask's default: 3).
            "fragile": Cluster("fragile", procs, folder, 1, dict(os.environ),
                               scheduler_env=dict(
                                   os.environ, DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES="0")),
        }
        for cluster in found.values():
            cluster.start_workers()
        found["procs"] = procs
        yield found
    finally:
        left = procs.stop_all()
        assert not left, f"process groups still running after the tests: {left}"


@pytest.fixture(scope="module")
def good_client(clusters):
    client = clusters["good"].client()
    yield client
    client.close()


def _driver(procs, run_dir, name, address, *options):
    """Starts the CLI in run_dir on in.ply -> out.ply (relative paths), work folder work/."""
    os.makedirs(os.path.join(run_dir, "work"), exist_ok=True)
    args = [sys.executable, "-m", "pointfan.distributed", "fans", "in.ply", "--out", "out.ply",
            "--scheduler", address, "--tile-points", str(TILE_POINTS), "--chunk-points",
            str(CHUNK_POINTS), "--work-dir", "work", *options]
    return procs.start(name, args, env=dict(os.environ), cwd=run_dir)


def _finish(proc):
    """Waits for the driver (bounded); returns its stderr and stdout."""
    proc.wait(timeout=RUN_TIMEOUT)
    with open(proc.log_path) as f:
        return f.read()


def _run_folder(tmp_path, bunny_ply):
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    os.symlink(bunny_ply, run_dir / "in.ply")
    return str(run_dir)


def _listing(folder):
    return sorted(os.path.relpath(os.path.join(root, name), folder)
                  for root, dirs, files in os.walk(folder) for name in dirs + files)



def _tile_running_on(client, address):
    processing = client.processing()
    return any(str(key).startswith("tile-") for key in processing.get(address, ()))


def test_a_worker_killed_mid_run_leaves_the_single_machine_output(
        clusters, good_client, bunny_cloud, bunny_ply, tmp_path):
    procs, good = clusters["procs"], clusters["good"]
    run_dir = _run_folder(tmp_path, bunny_ply)
    by_pid = {pid: address for address, pid in good_client.run(os.getpid).items()}
    victim, survivor = good.workers[1], good.workers[0]
    victim_address = by_pid[victim.pid]
    driver = _driver(procs, run_dir, "kill-driver", good.address)
    deadline = time.time() + RUN_TIMEOUT
    killed = False
    while time.time() < deadline and driver.poll() is None:
        if _tile_running_on(good_client, victim_address):
            os.kill(victim.pid, signal.SIGKILL)
            killed = True
            break
        time.sleep(POLL)
    output = _finish(driver)
    assert killed, f"no tile ran on the victim before the run ended:\n{output}"
    assert victim.wait(timeout=STOP_TIMEOUT) == -signal.SIGKILL
    assert driver.returncode == 0, output

    # The scheduler lost the worker; every tile's result comes from the survivor (results kept
    # in the victim's memory were computed again), and the output is the single-machine one.
    assert list(good_client.scheduler_info()["workers"]) != [victim_address]
    with open(os.path.join(run_dir, "out.json")) as f:
        index = json.load(f)
    assert len(index["tiles"]) == CLUSTER_TILES
    assert {t["pid"] for t in index["tiles"]} == {survivor.pid}
    single = pointfan.fans(bunny_cloud, triangles="all")  # the tiles make the paper's fans
    tiled = pointfan.read_mesh(os.path.join(run_dir, "out.ply"))
    np.testing.assert_array_equal(tiled.vertices.positions, bunny_cloud.positions)
    cosine = np.einsum("ij,ij->i", tiled.vertices.normals, single.mesh.vertices.normals)
    assert np.count_nonzero(cosine > SAME_NORMAL_COSINE) / len(cosine) >= NORMALS_AGREEMENT
    a, b = sorted_rows(single.mesh.faces), sorted_rows(tiled.faces)
    assert common_rows(a, b) / max(len(a), len(b)) >= FANS_AGREEMENT
    assert index["triangles"] == len(b)

    # What the user sees: the dashboard's address (or why there is none), then the summary.
    # The scheduler runs with this interpreter, so it has bokeh when the test has it.
    dashboard = [line for line in output.splitlines() if line.startswith("dashboard: ")]
    link = f"http://127.0.0.1:{good.info['services']['dashboard']}/status"
    if importlib.util.find_spec("bokeh"):
        assert dashboard == [f"dashboard: {link}"], output
    else:
        assert dashboard == [f"dashboard: none ({link} says the bokeh package is missing where "
                             "the scheduler runs)"], output
    assert f"fans: {BUNNY_POINTS} points in {CLUSTER_TILES} tiles" in output
    # Nothing else left beside the input: no work folder, no temporary output.
    assert _listing(run_dir) == ["in.ply", "out.json", "out.ply", "work"]


def test_sigterm_mid_run_stops_the_driver_and_leaves_no_files(clusters, good_client, bunny_ply,
                                                               tmp_path):
    procs, good = clusters["procs"], clusters["good"]
    run_dir = _run_folder(tmp_path, bunny_ply)
    driver = _driver(procs, run_dir, "term-driver", good.address, "--quiet")
    _wait_for("a tile running", lambda: driver.poll() is not None or any(
        str(key).startswith("tile-") for keys in good_client.processing().values()
        for key in keys), timeout=RUN_TIMEOUT)
    assert driver.poll() is None, _finish(driver)
    driver.send_signal(signal.SIGTERM)
    output = _finish(driver)
    assert driver.returncode == 128 + signal.SIGTERM, output
    assert output == "pointfan: SIGTERM: stopped\n"
    # The tile that was running when the driver stopped ends on its worker and finds no work
    # folder to write into: once the cluster is idle, still nothing but the input.
    _wait_for("the cluster idle", lambda: not any(good_client.processing().values()),
              timeout=RUN_TIMEOUT)
    assert _listing(run_dir) == ["in.ply", "work"]


def test_a_worker_without_the_module_is_named_and_nothing_is_left(clusters, bunny_ply,
                                                                  tmp_path):
    probe = subprocess.run([sys.executable, "-c", "import pointfan"], cwd=str(tmp_path),
                           env={k: v for k, v in os.environ.items() if k != "PYTHONPATH"},
                           capture_output=True, timeout=START_TIMEOUT)
    if probe.returncode == 0:
        pytest.skip("pointfan is installed for this interpreter: every worker imports it")
    procs, bare = clusters["procs"], clusters["bare"]
    bare.client().close()  # its worker has joined
    run_dir = _run_folder(tmp_path, bunny_ply)
    output = _finish(_driver(procs, run_dir, "bare-driver", bare.address, "--quiet"))
    assert procs.started[-1].returncode == 1, output
    assert output.count("\n") == 1 and output.startswith("pointfan: error: worker tcp://"), output
    assert "cannot import pointfan (No module named 'pointfan'; PYTHONPATH unset there)" in output
    assert f"PYTHONPATH set to the folder holding the built pointfan/ package (here " \
           f"{os.path.dirname(os.path.dirname(pointfan.__file__))})" in output
    assert _listing(run_dir) == ["in.ply", "work"]


def test_a_run_whose_workers_all_leave_stops_with_a_cluster_error(clusters, bunny_ply,
                                                                   tmp_path, monkeypatch):
    """Without the check at the start, a worker that cannot import the module closes as it
    receives its first task (its connection fails to unpickle the task's arguments); with no
    worker left the run stops after WORKER_WAIT seconds instead of waiting forever, and leaves
    nothing behind."""
    doomed = clusters["doomed"]
    doomed.client().close()  # its worker has joined
    monkeypatch.setattr(distributed, "_check_workers", lambda client, paths, facts=None: None)
    monkeypatch.setattr(distributed, "WORKER_WAIT", 2)
    out = tmp_path / "out.ply"
    start = time.time()
    with pytest.raises(distributed.ClusterError, match="no worker left in the cluster for 2 s"):
        distributed.run("fans", bunny_ply, str(out), scheduler=doomed.address,
                        tile_points=TILE_POINTS, chunk_points=CHUNK_POINTS)
    assert time.time() - start < RUN_TIMEOUT
    assert doomed.workers[0].wait(timeout=STOP_TIMEOUT) is not None
    assert _listing(str(tmp_path)) == []


def test_a_folder_a_worker_does_not_see_is_named(good_client, tmp_path):
    missing = str(tmp_path / "not-shared")
    with pytest.raises(distributed.ClusterError) as caught:
        distributed._check_workers(good_client, [("folder", missing), ("file", missing)])
    message = str(caught.value)
    assert f"cannot write in {missing}" in message and f"cannot read {missing}" in message
    assert "every machine mounts at the same path" in message
    assert "PYTHONPATH" not in message


def test_a_scheduler_without_workers_or_without_answer_is_a_cluster_error(
        clusters, bunny_ply, tmp_path, monkeypatch):
    monkeypatch.setattr(distributed, "WORKER_WAIT", 1)
    monkeypatch.setattr(distributed, "CONNECT_TIMEOUT", 1)
    empty = clusters["empty"].address
    with pytest.raises(distributed.ClusterError, match=f"{empty}: no worker joined within 1 s"):
        distributed.run("fans", bunny_ply, str(tmp_path / "a.ply"), scheduler=empty)
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        nobody = f"tcp://127.0.0.1:{s.getsockname()[1]}"
    with pytest.raises(distributed.ClusterError, match=f"{nobody}: no Dask scheduler answers"):
        distributed.run("fans", bunny_ply, str(tmp_path / "b.ply"), scheduler=nobody)
    assert _listing(str(tmp_path)) == []


def test_a_task_whose_workers_died_is_one_line_and_leaves_no_files(clusters, bunny_ply,
                                                                   tmp_path):
    procs, fragile = clusters["procs"], clusters["fragile"]
    client = fragile.client()
    try:
        run_dir = _run_folder(tmp_path, bunny_ply)
        driver = _driver(procs, run_dir, "fragile-driver", fragile.address, "--quiet")
        worker = fragile.workers[0]
        _wait_for("a tile running", lambda: driver.poll() is not None or any(
            str(key).startswith("tile-") for keys in client.processing().values()
            for key in keys), timeout=RUN_TIMEOUT)
        os.kill(worker.pid, signal.SIGKILL)
        output = _finish(driver)
    finally:
        client.close()
    assert driver.returncode == 1, output
    assert output.count("\n") == 1 and output.startswith("pointfan: error: task tile-"), output
    assert "the workers running it died 1 times" in output
    assert "distributed.scheduler.allowed-failures = 0" in output
    assert _listing(run_dir) == ["in.ply", "work"]
