"""The batch runner: failures become rows, dead workers are retried, Ctrl-C keeps what finished, Ray agrees."""

import signal
import sys

import batch_tasks
import pytest
from helpers import DATA

from relopush_env.errors import RelopushError
from scripts.batch import Batch, run_batch
from scripts.benchmarks.planners import run_bench

VOLATILE = {"planning_time_s"}


def collect(tasks, work, jobs, backend="process"):
    got = {}
    run_batch(Batch(tasks, work, got.__setitem__, lambda t, reason: f"failed: {reason}"), jobs, backend)
    return got


@pytest.mark.parametrize("jobs", [1, 2])
def test_every_task_ends_in_finish_and_exceptions_become_failures(jobs):
    got = collect(list(range(6)), batch_tasks.fail_on_three, jobs)
    assert set(got) == set(range(6))
    assert got[3].startswith("failed: error: ValueError: three is not allowed")
    assert [got[i] for i in (0, 1, 2, 4, 5)] == [0, 1, 2, 4, 5]


def test_a_reason_is_one_line_a_table_can_hold():
    from scripts.batch import REASON_CHARS

    got = collect([50], batch_tasks.raise_pages, 1)
    assert got[50].startswith("failed: error: RuntimeError: line 0: xxx")
    assert "\n" not in got[50]
    assert len(got[50]) == len("failed: ") + REASON_CHARS


def test_a_dead_worker_is_replaced_and_its_task_retried_once(tmp_path):
    markers = [str(tmp_path / name) for name in ("once", "a", "b")]
    got = collect(markers, batch_tasks.die_once, 2)
    assert got == dict.fromkeys(markers, "survived")
    always = collect(["x", "y"], batch_tasks.always_die, 2)
    # A worker that died (killed, out of memory) is of the machine, not of the task: a rerun runs it again.
    assert all(v == "failed: environment: the worker process died 2 times running it" for v in always.values())


def test_ctrl_c_cancels_what_has_not_started_and_keeps_what_finished():
    import multiprocessing

    got = {}
    tasks = list(range(40))

    def finish(task, result):
        got[task] = result
        if len(got) == 2:  # Ctrl-C arrives while the driver holds two results and the workers run others
            signal.raise_signal(signal.SIGINT)

    # Python's own SIGINT handler, whatever this process inherited (a shell's background job ignores SIGINT).
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        with pytest.raises(KeyboardInterrupt):
            run_batch(Batch(tasks, batch_tasks.slow, finish, lambda t, r: r), 2)
    finally:
        signal.signal(signal.SIGINT, previous)
    assert len(got) == 2  # every result handed over before the interrupt is kept; nothing after it ran on
    assert all(got[k] == k for k in got)
    assert multiprocessing.active_children() == []  # the workers were terminated, not waited for


def test_ray_without_the_extra_names_it(monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)
    with pytest.raises(RelopushError, match=r"relopush\[ray\]"):
        run_batch(Batch([1, 2], batch_tasks.square, lambda t, r: None, lambda t, r: r), 2, "ray")


def _rows(outcome):
    return sorted(tuple(sorted((k, v) for k, v in r.items() if k not in VOLATILE)) for r in outcome.rows)


@pytest.fixture(scope="module")
def local_ray():
    ray = pytest.importorskip("ray")
    from scripts.ray_backend import local_options

    ray.init(num_cpus=2, **local_options())
    yield ray
    ray.shutdown()


def test_ray_gives_the_rows_of_the_process_pool(local_ray, tmp_path):
    suites = [str(DATA / "blocker.json"), str(DATA / "straight_push.json")]
    pool = run_bench(suites, ["boss", "relopush"], tmp_path / "pool", jobs=2)
    on_ray = run_bench(suites, ["boss", "relopush"], tmp_path / "ray", jobs=2, backend="ray")
    assert len(on_ray.rows) == 4
    assert _rows(pool) == _rows(on_ray)
    assert sorted(p.name for p in (tmp_path / "ray" / "plans").iterdir()) == sorted(
        p.name for p in (tmp_path / "pool" / "plans").iterdir()
    )


def test_ray_retries_a_dead_worker_once_and_turns_failures_into_rows(local_ray, tmp_path):
    markers = [str(tmp_path / name) for name in ("once", "a")]
    got = collect(markers, batch_tasks.die_once, 2, "ray")
    assert got == dict.fromkeys(markers, "survived")
    always = collect(["x"], batch_tasks.always_die, 2, "ray")
    assert always["x"].startswith("failed: environment: the Ray task failed twice")
    raised = collect([3, 4], batch_tasks.fail_on_three, 2, "ray")
    assert raised[3].startswith("failed: error: ValueError: three is not allowed")
    assert raised[4] == 4


def test_workers_exit_when_their_driver_is_killed(tmp_path):
    import os
    import subprocess
    import time
    from pathlib import Path

    tests_dir = Path(batch_tasks.__file__).parent
    code = (
        f"import sys; sys.path.insert(0, {str(tests_dir)!r})\n"
        "import batch_tasks\n"
        "from scripts.batch import Batch, run_batch\n"
        f"run_batch(Batch([{str(tmp_path)!r}] * 2, batch_tasks.report_pid_then_sleep, print, print), 2)\n"
    )
    driver = subprocess.Popen([sys.executable, "-c", code])
    try:
        deadline = time.monotonic() + 60
        while len(list(tmp_path.glob("*.pid"))) < 2 and time.monotonic() < deadline:
            time.sleep(0.1)
        pids = [int(p.stem) for p in tmp_path.glob("*.pid")]
        assert len(pids) == 2
        # Every process the driver started: the two workers and multiprocessing's resource tracker.
        children = _children(driver.pid)
        assert set(pids) < children
        tracker = [c for c in children - set(pids) if b"resource_tracker" in Path(f"/proc/{c}/cmdline").read_bytes()]
        assert len(tracker) == 1
    finally:
        driver.kill()
        driver.wait()
    pids = sorted(children)

    def alive(pid):  # an exited worker that no one has reaped yet (a zombie) counts as gone
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return False
        status = Path(f"/proc/{pid}/status")
        return not (status.exists() and "\nState:\tZ" in status.read_text())

    deadline = time.monotonic() + 30  # they poll for their driver every 0.5 s
    while any(alive(p) for p in pids) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not any(alive(p) for p in pids)


def _children(pid):
    """The processes whose parent is ``pid`` (Linux: /proc)."""
    from pathlib import Path

    found = set()
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            found.add(int(stat.parent.name))
    return found


def test_a_ray_task_out_of_time_is_an_environmental_failure(local_ray, tmp_path):
    from scripts.ray_backend import run_on_ray

    got = {}
    folder = str(tmp_path)
    run_on_ray(Batch([folder], batch_tasks.report_pid_then_sleep, got.__setitem__, lambda t, r: r), 2, timeout_s=0.5)
    assert got == {folder: "environment: timed out after 0.5 s on Ray"}


def test_a_task_timeout_that_is_not_a_number_of_seconds_is_one_line(monkeypatch):
    from scripts.ray_backend import DEFAULT_TIMEOUT_S, task_timeout

    monkeypatch.delenv("RELOPUSH_TASK_TIMEOUT_S", raising=False)
    assert task_timeout() == DEFAULT_TIMEOUT_S
    monkeypatch.setenv("RELOPUSH_TASK_TIMEOUT_S", "90")
    assert task_timeout() == 90.0
    for bad in ("abc", "-1", "nan", "inf", "0"):
        monkeypatch.setenv("RELOPUSH_TASK_TIMEOUT_S", bad)
        with pytest.raises(
            RelopushError, match=f"^RELOPUSH_TASK_TIMEOUT_S: expected a number of seconds > 0, got '{bad}'$"
        ):
            task_timeout()


def test_a_cluster_address_is_tried_with_a_deadline():
    import socket
    import types

    from scripts.ray_backend import check_reachable

    ray = types.SimpleNamespace(util=types.SimpleNamespace(get_node_ip_address=lambda: "127.0.0.2"))
    with socket.socket() as listening:
        listening.bind(("127.0.0.2", 0))
        listening.listen()
        port = listening.getsockname()[1]
        check_reachable(ray, f"127.0.0.2:{port}")
        check_reachable(ray, f"localhost:{port}")  # Ray's own reading: this machine's outward address
    with pytest.raises(RelopushError, match=rf"^ray: cannot reach the cluster at 127\.0\.0\.2:{port} within 1 s: "):
        check_reachable(ray, f"127.0.0.2:{port}", timeout_s=1.0)
    check_reachable(ray, "auto")  # Ray's to resolve


def test_a_run_on_a_cluster_that_does_not_answer_stops_at_once(tmp_path):
    import subprocess

    pytest.importorskip("ray")
    code = (
        "from scripts.cli import main\n"
        f"raise SystemExit(main(['bench', '--suite', {str(DATA / 'straight_push.json')!r}, '--out', {str(tmp_path)!r},"
        " '--backend', 'ray', '--address', '127.0.0.1:1', '--no-progress']))\n"
    )
    # Ray alone retries such an address for minutes; the deadline of the test is far above the command's own.
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 2
    assert done.stderr.splitlines()[-1].startswith("relopush: error: ray: cannot reach the cluster at 127.0.0.1:1 ")
    assert not (tmp_path / "results.csv").exists()
