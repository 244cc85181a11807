"""Loading trained models by kind and path: where each kind lives, and one error format for what cannot load."""

import json
import re
import shutil
import sys

import pytest

from agents.learning.policies import KINDS, ModelError, load_policy, model_file, require_extra
from agents.learning.scorer import LearnedScorer, default_model_dir, scorer_for
from planner.registry import resolve_planner
from relopush_env.errors import RelopushError


def test_sb3_models_are_model_zip_named_directly_or_in_their_folder(tmp_path):
    (tmp_path / "model.zip").write_bytes(b"")
    (tmp_path / "best.zip").write_bytes(b"")
    for kind in ("sac", "maskable-ppo"):
        assert model_file(kind, tmp_path) == tmp_path / "model.zip"
        assert model_file(kind, tmp_path / "best.zip") == tmp_path / "best.zip"


def test_folder_models_need_every_file(tmp_path):
    (tmp_path / "model.zip").write_bytes(b"")
    with pytest.raises(ModelError, match="no behaviour-cloning model"):
        model_file("bc", tmp_path)
    (tmp_path / "bc.json").write_text("{}")
    assert model_file("bc", tmp_path) == tmp_path
    assert model_file("scorer", default_model_dir()) == default_model_dir()


@pytest.mark.parametrize(
    ("kind", "expected"),
    [
        ("sac", "no SAC + HER model (expected model.zip; relopush train-sac --out or relopush train-bc --out{})"),
        ("bc", "no behaviour-cloning model (expected model.zip and bc.json; relopush train-bc --out{})"),
        ("maskable-ppo", "no MaskablePPO model (expected model.zip; relopush train-rearrange --out{})"),
        (
            "scorer",
            "no learned scorer (expected scorer.json and scorer.pt; relopush train-scorer --out; or a shipped"
            " scorer's name: dense)",
        ),
    ],
)
def test_a_missing_model_is_one_line_naming_the_path_the_files_and_the_command(kind, expected, tmp_path):
    from agents.learning.checkpoints import shipped_names

    assert set(KINDS) == {"sac", "bc", "maskable-ppo", "scorer"}
    shipped = ", ".join(shipped_names()) or "none"
    checkpoint = f"; or a checkpoint: a folder of checkpoint.json and policy.pt, or a shipped name: {shipped}"
    expected = expected.format(checkpoint)
    for path in (tmp_path, tmp_path / "nothing"):
        with pytest.raises(ModelError) as caught:
            model_file(kind, path)
        assert str(caught.value) == f"{path}: {expected}"
        with pytest.raises(ModelError, match="^" + str(path)):
            load_policy(kind, path)


@pytest.mark.parametrize("kind", ["sac", "bc", "maskable-ppo"])
def test_only_the_scorer_has_a_default_model(kind):
    with pytest.raises(ModelError, match=f"^no path of a {re.escape(KINDS[kind].what)} given$"):
        load_policy(kind)


@pytest.mark.parametrize(("kind", "what"), [("sac", "SAC \\+ HER model"), ("maskable-ppo", "MaskablePPO model")])
def test_a_corrupt_model_zip_is_unreadable(kind, what, tmp_path):
    pytest.importorskip("sb3_contrib")
    (tmp_path / "model.zip").write_bytes(b"not a zip file")
    with pytest.raises(ModelError, match=f"^{tmp_path / 'model.zip'}: unreadable {what}: "):
        load_policy(kind, tmp_path)


def test_a_corrupt_behaviour_cloning_record_is_unreadable(tmp_path):
    pytest.importorskip("stable_baselines3")
    (tmp_path / "model.zip").write_bytes(b"not a zip file")
    (tmp_path / "bc.json").write_text("{not json")
    with pytest.raises(ModelError, match=r"bc\.json: unreadable behaviour-cloning model: "):
        load_policy("bc", tmp_path)
    (tmp_path / "bc.json").write_text(json.dumps({"env_id": "relopush/PushOne-v0", "env_kwargs": {}}))
    with pytest.raises(ModelError, match=r"model\.zip: unreadable behaviour-cloning model: "):
        load_policy("bc", tmp_path)


def test_a_corrupt_scorer_is_unreadable(tmp_path):
    pytest.importorskip("torch")
    shutil.copy(default_model_dir() / "scorer.json", tmp_path / "scorer.json")
    (tmp_path / "scorer.pt").write_bytes(b"not weights")
    with pytest.raises(ModelError, match=r"scorer\.pt: unreadable learned scorer: "):
        load_policy("scorer", tmp_path)
    meta = json.loads((tmp_path / "scorer.json").read_text())
    del meta["stats"]
    (tmp_path / "scorer.json").write_text(json.dumps(meta))
    with pytest.raises(ModelError, match=r"scorer\.json: unreadable learned scorer: no 'stats'"):
        load_policy("scorer", tmp_path)
    (tmp_path / "scorer.json").write_text("[1, 2]")
    with pytest.raises(ModelError, match=r"scorer\.json: unreadable learned scorer: expected a JSON object, got list"):
        load_policy("scorer", tmp_path)


def test_the_shipped_scorer_is_loaded_once_per_process():
    pytest.importorskip("torch")
    scorer = load_policy("scorer")
    assert isinstance(scorer, LearnedScorer)
    assert load_policy("scorer") is scorer
    assert scorer_for(resolve_planner("boss-learned")) is scorer
    assert scorer_for(resolve_planner("boss")) is None


def test_a_missing_extra_names_what_needs_it(monkeypatch):
    monkeypatch.setitem(sys.modules, "sb3_contrib", None)  # import sb3_contrib now raises ImportError
    with pytest.raises(RelopushError, match=r"^MaskablePPO needs the 'rl' extra \(pip install 'relopush\[rl\]'\): "):
        require_extra("MaskablePPO", "sb3_contrib")
    monkeypatch.setitem(sys.modules, "torch", None)
    with pytest.raises(RelopushError, match=r"^the learned scorer needs the 'rl' extra"):
        load_policy("scorer", "unused")


def _scorer_copy(folder, edit=None, weights=None):
    from agents.learning.scorer import default_model_dir

    folder.mkdir(exist_ok=True)
    meta = json.loads((default_model_dir() / "scorer.json").read_text())
    if edit is not None:
        edit(meta)
    (folder / "scorer.json").write_text(json.dumps(meta))
    (folder / "scorer.pt").write_bytes(
        weights if weights is not None else (default_model_dir() / "scorer.pt").read_bytes()
    )
    return folder


@pytest.mark.parametrize(
    ("edit", "weights", "file", "reason"),
    [
        (None, b"text, not weights", "scorer.pt", r"not torch weights \("),
        (None, b"\x80\x04K\x01.", "scorer.pt", r"not torch weights \("),
        (None, "truncated", "scorer.pt", r"not torch weights \("),
        (
            lambda m: m["config"].update(width=16, heads=2),
            None,
            "scorer.pt",
            r"weights of another architecture than scorer\.json describes \(size mismatch for ",
        ),
        (lambda m: m["stats"].update(box_mean=["a"] * len(m["stats"]["box_mean"])), None, "scorer.json", "."),
        (lambda m: m.pop("stats"), None, "scorer.json", "no 'stats'"),
    ],
)
@pytest.mark.filterwarnings("ignore:Detected pickle protocol:UserWarning")  # torch's note on the foreign pickle
def test_every_corrupt_scorer_is_one_line_naming_its_file(tmp_path, edit, weights, file, reason):
    pytest.importorskip("torch")
    from agents.learning.scorer import default_model_dir, load_model

    if weights == "truncated":
        weights = (default_model_dir() / "scorer.pt").read_bytes()[:5000]
    folder = _scorer_copy(tmp_path / "scorer", edit, weights)
    with pytest.raises(ModelError) as caught:
        load_model(folder)
    message = str(caught.value)
    assert "\n" not in message
    assert re.match(f"^{re.escape(str(folder / file))}: unreadable learned scorer: {reason}", message), message


def test_a_scorer_record_without_a_box_order_plans_with_the_default(tmp_path):
    pytest.importorskip("torch")
    from agents.learning.scorer import LearnedScorer, ScorerConfig, load_model

    folder = _scorer_copy(tmp_path / "scorer", lambda m: m["config"].pop("box_order"))
    scorer = LearnedScorer(load_model(folder))
    assert scorer.saved.meta["config"]["box_order"] == ScorerConfig().box_order


def test_a_model_digest_is_of_its_files_content(tmp_path):
    from agents.learning.policies import model_digest
    from agents.learning.scorer import default_model_dir

    shipped = model_digest("scorer")
    assert shipped == model_digest("scorer", default_model_dir())
    copy = shutil.copytree(default_model_dir(), tmp_path / "a")
    assert model_digest("scorer", copy) == shipped
    other = _scorer_copy(tmp_path / "b", lambda m: m.update(command="another run"))
    assert model_digest("scorer", other) != shipped
    (tmp_path / "model.zip").write_bytes(b"weights")
    import hashlib

    assert model_digest("sac", tmp_path) == hashlib.sha256(b"weights").hexdigest()[:16]


def test_torch_threads_are_bounded_in_every_training_configuration():
    from agents.learning.bc import BcConfig
    from agents.learning.policies import MAX_THREADS
    from agents.learning.rl import SacHerConfig
    from agents.learning.scorer import ScorerConfig
    from agents.learning.task_policy import RearrangeTrainConfig
    from relopush_env.errors import ConfigError

    for config in (BcConfig, ScorerConfig, RearrangeTrainConfig, SacHerConfig):
        config(threads=MAX_THREADS)
        with pytest.raises(ConfigError, match=f"threads must be .*{MAX_THREADS}.*got 100000"):
            config(threads=100_000)
