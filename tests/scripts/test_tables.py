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


def test_a_table_that_is_not_text_or_holds_an_endless_field_is_one_line(tmp_path):
    path = tmp_path / "t.csv"
    path.write_bytes(b"instance,x\nboss-8#0,\xff\n")
    with pytest.raises(RelopushError, match=r"t\.csv: not a readable results file \(.*utf-8.*\); use another folder"):
        read_table(path, ("instance", "x"), "results")
    path.write_text("instance,x\nboss-8#0," + "y" * 200_000 + "\n")
    with pytest.raises(RelopushError, match=r"t\.csv: not a readable results file \(field larger than field limit"):
        read_table(path, ("instance", "x"), "results")


def _files_table(path, **kw):
    return _table(path, files=lambda key: (f"out/{key.replace('#', '_')}.json",), **kw)


def test_two_rows_that_would_write_one_file_are_refused_before_any_job(tmp_path):
    from scripts.tables import open_table

    ran = []

    def work(job):
        ran.append(job)
        return _work(job)

    path = tmp_path / "t.csv"
    with (
        pytest.raises(RelopushError, match=r"out/toy_0\.json: both toy#0 and toy_0 would write this file"),
        open_table(_files_table(path)) as table,
    ):
        table.run([("toy#0", "a", "1"), ("toy_0", "b", "1")], work, _fail)
    assert ran == []
    # A row of an earlier run counts too.
    with open_table(_files_table(path)) as table:
        table.run([("toy#0", "a", "1")], work, _fail)
    with pytest.raises(RelopushError, match="both toy#0 and toy_0"), open_table(_files_table(path)) as table:
        table.run([("toy_0", "b", "1")], work, _fail)
    assert ran == [("toy#0", "a", "1")]


def test_every_output_is_checked_before_any_job(tmp_path):
    from scripts.tables import open_table

    (tmp_path / "elsewhere").write_text("keep")
    ran = []

    def work(job):
        ran.append(job)
        return _work(job)

    for name in ("t.csv", "summary.md", "out/toy_1.json"):
        link = tmp_path / name
        link.parent.mkdir(exist_ok=True)
        link.symlink_to(tmp_path / "elsewhere")
        with (
            pytest.raises(RelopushError, match=f"{link}: is a symbolic link"),
            open_table(_files_table(tmp_path / "t.csv", summaries=("summary.md",))) as table,
        ):
            table.run([("toy#0", "a", "1"), ("toy#1", "b", "1")], work, _fail)
        link.unlink()
    assert ran == []
    assert (tmp_path / "elsewhere").read_text() == "keep"


def test_a_row_whose_task_failed_because_of_its_surroundings_runs_again(tmp_path):
    from relopush_env.files import OutputError
    from scripts.tables import open_table

    disk_full = True

    def work(job):
        if disk_full:
            raise OutputError(f"out/{job[0]}.json: cannot write: No space left on device")
        return _work(job)

    def fail(job, reason):
        return {"instance": job[0], "x": "", "digest": job[2], "reason": reason}

    def table(path):
        from scripts.tables import Table

        return Table(path, ("instance", "x", "digest", "reason"), "toy", key=lambda job: job[0],
                     row_key=lambda row: row["instance"], same_inputs=lambda job, old: old["digest"] == job[2],
                     conflict=lambda job: "other inputs")  # fmt: skip

    jobs = [("toy#0", "a", "1"), ("toy#1", "boom", "1")]
    with open_table(table(tmp_path / "t.csv")) as held:
        rows = held.run(jobs, work, fail).rows
    assert rows["toy#0"]["reason"].startswith("environment: OutputError: out/toy#0.json: cannot write: No space")
    disk_full = False
    with open_table(table(tmp_path / "t.csv")) as held:
        again = held.run(jobs, work, fail)
    assert (again.ran, again.skipped) == (2, 0)
    assert again.rows["toy#0"]["x"] == "a"
    assert again.rows["toy#1"]["reason"].startswith("error: ValueError: boom")  # a failure of the task itself stays
    with open_table(table(tmp_path / "t.csv")) as held:
        assert held.run(jobs, work, fail).ran == 0
