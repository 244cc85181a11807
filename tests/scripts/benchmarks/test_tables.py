import pytest

from relopush_env.errors import RelopushError
from scripts.benchmarks.tables import pending, read_table, write_table


def test_table_round_trip_and_foreign_header(tmp_path):
    path = tmp_path / "t.csv"
    assert read_table(path, ("instance", "x"), "results") == []
    write_table(path, [{"instance": "boss-10#0", "x": "1"}, {"instance": "boss-8#0"}], ("instance", "x"))
    assert read_table(path, ("instance", "x"), "results") == [
        {"instance": "boss-8#0", "x": ""},
        {"instance": "boss-10#0", "x": "1"},
    ]
    with pytest.raises(RelopushError, match="not a results file"):
        read_table(path, ("instance", "y"), "results")


def test_pending_runs_what_has_no_row_or_must_be_redone_and_refuses_rows_of_other_inputs():
    rows = {"a": {"digest": "1", "ok": "1"}, "b": {"digest": "1", "ok": ""}, "c": {"digest": "2", "ok": ""}}

    def todo(jobs, digest="1"):
        return pending(jobs, rows, key=str, same_inputs=lambda j, old: old["digest"] == digest,
                       conflict=lambda j: f"row {j} is of other inputs", redo=lambda j, old: not old["ok"])  # fmt: skip

    assert todo(["a", "b", "c", "d"]) == ["b", "c", "d"]  # a failed row is redone whatever its inputs
    with pytest.raises(RelopushError, match="row a is of other inputs"):
        todo(["a"], digest="3")
    assert pending(["b"], rows, key=str, same_inputs=lambda j, old: True, conflict=str) == []
