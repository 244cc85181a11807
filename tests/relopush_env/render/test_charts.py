from relopush_env.render import (
    SuccessBar,
    save_bench_picture,
    save_curve_picture,
    save_curves_picture,
    save_success_picture,
)

PNG = b"\x89PNG\r\n\x1a\n"


def test_charts_are_written_as_pictures_and_nothing_else(tmp_path):
    one = save_curve_picture([0, 1, 2], [0.0, 0.5, 0.9], tmp_path / "one.png", "steps", "success")
    curves = {"loss": ([0, 1], [2.0, 1.0]), "score": ([0, 1], [0.1, 0.4])}
    two = save_curves_picture(curves, tmp_path / "two.png", "epoch", title="training")
    # A planner without a row for a family is left out of that group (its bars are NaN).
    bars = [
        ("boss-8", "boss", 1.0, 0.5, 12.0),
        ("boss-8", "mp-only", 0.4, 3.0, 15.0),
        ("icra-4", "boss", 0.9, 0.2, 8.0),
    ]
    bench = save_bench_picture(bars, tmp_path / "bench.svg")
    # Success bars: a deterministic agent's one run, a stochastic agent's three seeds, rates of 0 and 1.
    runs = [SuccessBar("boss", 1.0, ((1.0, 0.9, 1.0),)), SuccessBar("random", 0.5, tuple((r, r - 0.1, r + 0.1)
            for r in (0.4, 0.5, 0.6))), SuccessBar("mp-only", 0.0, ((0.0, 0.0, 0.2),))]  # fmt: skip
    success = save_success_picture([("rooms-6-8", runs), ("rooms-10-12", runs[1:])], tmp_path / "success.png")
    assert [p.read_bytes()[:8] for p in (one, two, success)] == [PNG, PNG, PNG]
    assert b"<svg" in bench.read_bytes()[:1000]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bench.svg", "one.png", "success.png", "two.png"]
