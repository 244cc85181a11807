"""relopush microbench rearrange: steps per second, cache and resident memory of Rearrange-v0."""

from helpers import DATA

from scripts.benchmarks.rearrange import bench_rearrange
from scripts.cli import main


def test_the_benchmark_counts_steps_states_and_memory():
    result = bench_rearrange(4, str(DATA / "nonmonotone.json"), cache_mb=1.0, seed=0)
    assert result.steps == 4
    assert 1 <= result.planned <= 4 + result.episodes + 1
    assert 0 < result.cache_used_mb <= 1.0
    assert result.rss_start_mb > 0
    assert result.rss_end_mb > 0
    assert result.wall_s > 0
    assert result.cpu_s > 0


def test_the_command_prints_its_figures(capsys):
    assert main(["microbench", "rearrange", "--steps", "2", "--scenario", str(DATA / "nonmonotone.json"),
                 "--cache-mb", "0"]) == 0  # fmt: skip
    out = capsys.readouterr().out
    for label in ("machine:", "steps/s wall", "steps/s cpu", "cache: 0.0 MB", "rss:"):
        assert label in out
