"""relopush traces: one trace file per instance, resumable; two instances never share a file."""

import pytest
from helpers import DATA, twin_scenarios

from relopush_env.errors import RelopushError
from scripts.traces import run_traces


def test_an_instance_is_traced_once_and_resumed(tmp_path):
    suite = [str(DATA / "straight_push.json")]
    first = run_traces(suite, tmp_path)
    assert (first.ran, first.skipped, first.solved) == (1, 0, 1)
    assert (tmp_path / "straight-push.json").is_file()
    again = run_traces(suite, tmp_path)
    assert (again.ran, again.skipped) == (0, 1)


def test_two_instances_that_would_write_one_trace_file_are_refused_before_planning(tmp_path):
    with pytest.raises(RelopushError, match=r"straight_0\.json: both straight#0 and straight_0 would write this file"):
        run_traces(twin_scenarios(tmp_path), tmp_path / "out")
    assert not (tmp_path / "out" / "index.csv").exists()
