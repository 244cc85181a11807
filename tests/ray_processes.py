"""The Ray tests' processes: each Ray runs in a session of its own, ended whole whatever the test does (Linux).

A process started here leads a new session; every process Ray starts under it (GCS, raylet, dashboard, agents,
workers) stays in that session, so the session id finds them all, and only them. A job's driver is the exception:
Ray starts it in a session of its own, so it is found by a path of the test's own on its command line.
"""

import contextlib
import os
import signal
import subprocess
import time
from collections.abc import Callable, Sequence
from pathlib import Path


def start(command: Sequence[str], env: dict[str, str], log: Path, cwd: Path) -> subprocess.Popen[bytes]:
    """Start ``command`` as the leader of a new session, its output into ``log``."""
    with log.open("wb") as out:
        return subprocess.Popen(command, env=env, cwd=cwd, stdout=out, stderr=subprocess.STDOUT, start_new_session=True)


def _live(keep: Callable[[int, str], bool]) -> list[int]:
    """The live processes (zombies, already dead, do not count) for which ``keep(session id, command line)``."""
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit() or int(entry.name) == os.getpid():
            continue
        try:
            stat = (entry / "stat").read_text()
            command = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
        except OSError:  # gone meanwhile
            continue
        # pid (comm) state ppid pgrp session ...: comm may hold spaces and parentheses, so split after the last ")".
        fields = stat[stat.rindex(")") + 2 :].split()
        if fields[0] != "Z" and keep(int(fields[3]), command):
            found.append(int(entry.name))
    return found


def in_session(sid: int) -> list[int]:
    """The live processes of session ``sid``."""
    return _live(lambda session, _: session == sid)


def naming(text: str) -> list[int]:
    """The live processes whose command line holds ``text`` (a folder of the test's own)."""
    return _live(lambda _, command: text in command)


def kill(pids: Sequence[int]) -> None:
    """SIGKILL each of ``pids`` (ours: found by session or by a folder of ours)."""
    for pid in pids:
        with contextlib.suppress(ProcessLookupError):  # ended meanwhile
            os.kill(pid, signal.SIGKILL)


def stop(process: subprocess.Popen[bytes], grace_s: float = 30.0) -> list[int]:
    """End the session ``process`` leads: SIGTERM to it, then, after ``grace_s``, SIGKILL to whatever is left.

    Returns:
        The processes still alive after the grace period (killed since): empty when the leader's own shutdown
        ended them all.
    """
    sid = process.pid
    if process.poll() is None:
        process.send_signal(signal.SIGTERM)
    deadline = time.monotonic() + grace_s
    while time.monotonic() < deadline and (process.poll() is None or in_session(sid)):
        time.sleep(0.2)
    left = in_session(sid)
    kill(left)
    process.wait()
    deadline = time.monotonic() + 10.0
    while in_session(sid) and time.monotonic() < deadline:
        time.sleep(0.1)
    return left
