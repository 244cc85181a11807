from relopush_env.render import save_bench_picture, save_curve_picture, save_curves_picture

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
    assert [p.read_bytes()[:8] for p in (one, two)] == [PNG, PNG]
    assert b"<svg" in bench.read_bytes()[:1000]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bench.svg", "one.png", "two.png"]
