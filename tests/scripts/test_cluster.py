"""The cluster recipe of docs/guide/cluster.rst, run: a head and a second node on this machine with token
authentication, a small ``relopush bench`` submitted with ``ray job submit --working-dir .``, and its rows against
the process pool's."""

import json
import os
import secrets
import shutil
import socket
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import pytest
import ray_processes
from helpers import DATA

from scripts.benchmarks.planners import read_results, run_bench

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="finds Ray's processes through /proc")

#: The clone the job uploads (``--working-dir .``) and the virtual environment's commands (``ray``, ``python``).
ROOT = Path(__file__).resolve().parents[2]
BIN = Path(sys.executable).parent
#: Ray replaces 127.0.0.1 and localhost by the machine's outward address (so that other machines could reach the
#: node); another loopback address is taken as given, and keeps every connection of the test on this machine.
HOST = "127.0.0.2"
SUITES = [str(DATA / "blocker.json"), str(DATA / "straight_push.json")]


def free_ports(n: int) -> list[int]:
    """``n`` distinct ports free on the loopback interface now (a fixed default would meet another Ray)."""
    sockets = [socket.socket() for _ in range(n)]
    try:
        for s in sockets:
            s.bind((HOST, 0))
        return [s.getsockname()[1] for s in sockets]
    finally:
        for s in sockets:
            s.close()


def node_ports() -> list[str]:
    """``ray start`` flags of every port a node opens, each free, and the node's other settings."""
    names = ("node-manager", "object-manager", "dashboard-agent-listen", "dashboard-agent-grpc", "runtime-env-agent",
             "metrics-export")  # fmt: skip
    ports = free_ports(len(names) + 8)
    flags = [f"--{name}-port={port}" for name, port in zip(names, ports, strict=False)]
    return [*flags, "--worker-port-list=" + ",".join(map(str, ports[len(names) :]))]


@dataclass
class Cluster:
    """A head and one more node (``ray start --block``, each the leader of a session of its own)."""

    folder: Path
    env: dict[str, str]
    dashboard: str = ""
    nodes: list[subprocess.Popen[bytes]] = field(default_factory=list)

    def start(self, name: str, *flags: str) -> None:
        """Start a node and wait until it reports that its runtime started."""
        log = self.folder / f"{name}.log"
        node = ray_processes.start([str(BIN / "ray"), "start", "--block", *flags], self.env, log, self.folder)
        self.nodes.append(node)
        deadline = time.monotonic() + 180
        while "Ray runtime started" not in log.read_text(errors="replace"):
            if node.poll() is not None or time.monotonic() > deadline:
                raise AssertionError(f"{name} did not start:\n{log.read_text(errors='replace')[-3000:]}")
            time.sleep(0.2)

    def processes(self) -> set[str]:
        """The names of the live processes of every node's session."""
        pids = [pid for node in self.nodes for pid in ray_processes.in_session(node.pid)]
        return {Path(f"/proc/{pid}/comm").read_text().strip() for pid in pids}

    def stop(self) -> list[int]:
        """Stop every node, the others before the head; the processes that outlived their node's shutdown.

        A job's driver runs in a session of its own: it is found by the cluster's folder on its command line.
        """
        left = []
        while self.nodes:
            left += ray_processes.stop(self.nodes.pop())
        drivers = ray_processes.naming(str(self.folder))
        ray_processes.kill(drivers)
        return left + drivers

    def ray(self, *args: str, cwd: Path, timeout_s: float = 300) -> subprocess.CompletedProcess[str]:
        """Run a ``ray`` client command against the cluster (as a user on the head would)."""
        return subprocess.run([str(BIN / "ray"), *args], env=self.env, cwd=cwd, capture_output=True, text=True,
                              timeout=timeout_s, check=False)  # fmt: skip


@pytest.fixture
def two_node_cluster():
    # A folder of its own (short: Ray's socket paths are limited to 107 bytes), with the cluster's token.
    folder = Path(tempfile.mkdtemp(prefix="relopush-cluster-"))
    token = folder / "auth_token"
    token.write_text(secrets.token_hex(32))
    token.chmod(0o600)
    # The recipe's authentication (docs/guide/cluster.rst): RAY_AUTH_MODE=token and the same token on every node and
    # every client.
    env = {k: v for k, v in os.environ.items() if k != "RAY_ADDRESS"}
    env.update(RAY_AUTH_MODE="token", RAY_AUTH_TOKEN_PATH=str(token), RAY_USAGE_STATS_ENABLED="0",
               PATH=f"{BIN}{os.pathsep}{env.get('PATH', '')}")  # fmt: skip
    cluster = Cluster(folder, env)
    gcs, dashboard, client = free_ports(3)
    common = [f"--node-ip-address={HOST}", "--num-cpus=1", "--object-store-memory=100000000",
              f"--temp-dir={folder / 'ray'}", "--disable-usage-stats"]  # fmt: skip
    try:
        head = [f"--port={gcs}", "--include-dashboard=true", f"--dashboard-host={HOST}",
                f"--dashboard-port={dashboard}", f"--ray-client-server-port={client}"]  # fmt: skip
        cluster.start("head", "--head", *head, *common, *node_ports())
        cluster.start("node", f"--address={HOST}:{gcs}", *common, *node_ports())
        cluster.dashboard = f"http://{HOST}:{dashboard}"
        yield cluster
    finally:
        cluster.stop()
        shutil.rmtree(folder, ignore_errors=True)


def comparable(rows):
    return sorted(tuple(sorted((k, v) for k, v in r.items() if k != "planning_time_s")) for r in rows)


def test_a_bench_submitted_to_a_two_node_cluster_gives_the_rows_of_the_process_pool(two_node_cluster, tmp_path):
    cluster = two_node_cluster
    out = cluster.folder / "bench"  # the driver's command line names the cluster's folder (Cluster.stop)
    submitted = cluster.ray(
        "job", "submit", f"--address={cluster.dashboard}", "--working-dir", ".", "--",
        "python", "-m", "scripts.cli", "bench", "--suite", *SUITES, "--planners", "boss", "--backend", "ray",
        "--out", str(out), "--no-progress",
        cwd=ROOT,
    )  # fmt: skip
    assert submitted.returncode == 0, submitted.stdout[-3000:] + submitted.stderr[-3000:]
    assert "2 run, 0 already done; 2/2 solved" in submitted.stdout
    listed = cluster.ray("list", "tasks", f"--address={cluster.dashboard}", "--filter", "name=run_guarded",
                         "--format=json", "--detail", cwd=tmp_path, timeout_s=60)  # fmt: skip
    assert listed.returncode == 0, listed.stderr[-3000:]
    tasks = json.loads(listed.stdout)
    assert len(tasks) == 2
    assert len({t["node_id"] for t in tasks}) == 2  # one instance on each node: the second node joined and worked
    # Ray's processes live in the nodes' sessions (so the check below covers them), and none outlives its node.
    assert {"gcs_server", "raylet"} <= cluster.processes()
    left = cluster.stop()
    assert left == []

    pool = run_bench(SUITES, ["boss"], tmp_path / "pool", jobs=2)
    assert comparable(read_results(out / "results.csv")) == comparable(pool.rows)
    assert sorted(p.name for p in (out / "plans").iterdir()) == sorted(
        p.name for p in (tmp_path / "pool" / "plans").iterdir()
    )
