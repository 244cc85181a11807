"""``relopush train-sac``: the flags of SAC + HER training, the baselines, bad input in one line."""

import pytest

from scripts import train_sac_cmd
from scripts.cli import build_parser, main

pytest.importorskip("stable_baselines3")


def test_the_defaults_are_those_of_the_training_settings():
    from agents.learning.rl import SacHerConfig

    c = SacHerConfig()
    assert {"env": c.env_id, "steps": c.total_steps, "seed": c.seed,
                                      "eval_every": c.eval_every, "eval_episodes": c.eval_episodes,
                                      "eval_seed": c.eval_seed} == train_sac_cmd.DEFAULTS  # fmt: skip
    args = build_parser().parse_args(["train-sac"])
    assert (args.env, args.steps, args.eval_seed, args.out, args.plain) == (c.env_id, 60_000, 1_000_000,
                                                                           "out/pushone", False)  # fmt: skip


def test_help_explains_every_flag(capsys):
    with pytest.raises(SystemExit):
        main(["train-sac", "--help"])
    text = capsys.readouterr().out
    for flag in ("--env ", "--env-kwargs", "--eval-env ", "--eval-env-kwargs", "--steps", "--seed", "--eval-every",
                 "--eval-episodes", "--eval-seed", "--out", "--plain", "--baselines", "--evaluate"):  # fmt: skip
        assert flag in text
    assert "(default 60000)" in text


def test_the_baselines_are_printed(capsys):
    assert main(["train-sac", "--baselines", "--eval-episodes", "4"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert [line.split()[0] for line in out] == ["random", "straight", "steer-to-goal"]
    # A preset, with the success by box count.
    assert main(["train-sac", "--env", "relopush/PushFew-v0", "--env-kwargs", '{"goal_tol_xy": 0.6}', "--baselines",
                 "--eval-episodes", "6"]) == 0  # fmt: skip
    out = capsys.readouterr().out.splitlines()
    assert len(out) == 3
    assert all(" by boxes 1:" in line for line in out)


def test_bad_env_kwargs_and_models_are_refused_in_one_line(capsys, tmp_path):
    with pytest.raises(SystemExit):
        main(["train-sac", "--env-kwargs", "[1, 2]", "--baselines"])
    assert "expected a JSON object" in capsys.readouterr().err
    assert main(["train-sac", "--env", "relopush/PushFew-v0", "--env-kwargs", '{"n_boxs": 2}', "--baselines"]) == 2
    assert "n_boxs" in capsys.readouterr().err
    assert main(["train-sac", "--evaluate", str(tmp_path)]) == 2
    assert capsys.readouterr().err == f"relopush: error: {tmp_path}: no SAC + HER model (expected model.zip; " \
        "relopush train-sac --out or relopush train-bc --out)\n"  # fmt: skip
    assert main(["train-sac", "--steps", "0", "--out", str(tmp_path)]) == 2
    assert "total_steps must be >= 1" in capsys.readouterr().err


def test_a_training_folder_that_cannot_be_replaced_is_refused_before_training(tmp_path, capsys):
    out = tmp_path / "sac"
    out.mkdir()
    (out / "model.zip").write_bytes(b"an older model")
    (out / "curve.png").symlink_to(tmp_path / "elsewhere.png")
    assert main(["train-sac", "--steps", "1", "--eval-episodes", "1", "--out", str(out)]) == 2
    assert capsys.readouterr().err.startswith(f"relopush: error: {out / 'curve.png'}: is a symbolic link")
    assert (out / "model.zip").read_bytes() == b"an older model"
    assert sorted(p.name for p in out.iterdir()) == ["curve.png", "model.zip"]  # nothing trained, nothing written
