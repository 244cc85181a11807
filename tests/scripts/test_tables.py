import pytest

from relopush_env.errors import RelopushError
from scripts.tables import pending, read_table, write_table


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


def _table(path, **kw):
    from scripts.tables import Table

    return Table(path, ("instance", "x", "digest"), "toy", key=lambda job: job[0],
                 row_key=lambda row: row["instance"], same_inputs=lambda job, old: old["digest"] == job[2],
                 conflict=lambda job: f"{job[0]} is of other inputs", **kw)  # fmt: skip


def _work(job):
    if job[1] == "boom":
        raise ValueError("boom")
    return {"instance": job[0], "x": job[1], "digest": job[2]}


def _fail(job, reason):
    return {"instance": job[0], "x": "", "digest": job[2]}


def test_the_runner_writes_a_row_per_job_resumes_and_holds_the_table_to_the_end(tmp_path):
    from scripts.tables import open_table

    path = tmp_path / "t.csv"
    jobs = [("toy#0", "a", "1"), ("toy#1", "boom", "1")]
    seen = []
    with open_table(_table(path)) as table:
        run = table.run(jobs, _work, _fail, progress=lambda done, total: seen.append((done, total)))
        # Still held: a second run is refused until the block ends.
        with pytest.raises(RelopushError, match="being written by another run"), open_table(_table(path)):
            pass
    assert (run.ran, run.skipped) == (2, 0)
    assert seen == [(1, 2), (2, 2)]
    assert read_table(path, ("instance", "x", "digest"), "toy") == [
        {"instance": "toy#0", "x": "a", "digest": "1"},
        {"instance": "toy#1", "x": "", "digest": "1"},
    ]
    # A rerun skips both; a failed row is made again when the table says so; other inputs are refused.
    with open_table(_table(path)) as table:
        assert table.run(jobs, _work, _fail).ran == 0
    with open_table(_table(path, redo=lambda job, old: not old["x"])) as table:
        again = table.run([("toy#1", "b", "1"), *jobs[:1]], _work, _fail)
    assert (again.ran, again.skipped, again.rows["toy#1"]["x"]) == (1, 1, "b")
    with pytest.raises(RelopushError, match="toy#0 is of other inputs"), open_table(_table(path)) as table:
        table.run([("toy#0", "a", "2")], _work, _fail)
    assert not (tmp_path / "t.csv.lock").exists()


def test_to_row_turns_a_result_into_its_row_in_the_driver(tmp_path):
    from scripts.tables import open_table

    with open_table(_table(tmp_path / "t.csv", order=None)) as table:
        run = table.run([("toy#0", "a", "1")], _work, _fail, to_row=lambda job, result: {**result, "x": "seen"})
    assert run.rows["toy#0"]["x"] == "seen"
