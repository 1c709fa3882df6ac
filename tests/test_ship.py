"""The shipped checkpoints: parameters only, each file in checkpoints/MANIFEST.json, each seed its
preset's config, and its count the one results/seeds scored."""

import dataclasses
import json
import re
import shutil
from pathlib import Path

import pytest
from clitools import last_json, run_process

from experiments import ship
from experiments.table import config_fingerprint
from leafjax import adapt, bc, checkpoint, dataset, demos, losses, meta, networks, ppo
from leafjax.config import V3_CONSTANTS, VERSION, from_dict, to_dict, to_json
from leafjax.errors import ConfigError, RunDirError
from leafjax.evaluate import evaluate_runs, evaluate_runs_at_steps
from leafjax.presets import get_preset
from leafjax.trainer import train, train_checked

ROOT = Path(__file__).resolve().parents[1]
CHECKPOINTS = ROOT / "checkpoints"
MANIFEST = ship.read_manifest(CHECKPOINTS)["runs"]


def test_every_shipped_file_is_the_manifests():
    assert MANIFEST, "checkpoints/MANIFEST.json lists no run"
    assert ship.verify(CHECKPOINTS) == []


@pytest.mark.parametrize("name", sorted(MANIFEST))
def test_a_shipped_seed_is_its_preset_and_its_scored_count(name):
    entry = MANIFEST[name]
    assert checkpoint.read_config(CHECKPOINTS / name) == dataclasses.replace(get_preset(entry["cell"]), seed=entry["seed"])
    result = json.loads((ROOT / "results" / "seeds" / f"{entry['cell']}.json").read_text())
    (scored,) = [s for s in result["seeds"] if s["seed"] == entry["seed"]]
    assert (entry["successes"], entry["control_successes"], entry["checkpoint_iteration"], entry["episodes"]) == (
        scored["successes"], scored["control"]["successes"], scored["checkpoint_iteration"], 200)
    assert entry["fold"] == result["fold"] == 4 and not result["validation"]
    assert not (CHECKPOINTS / name / "checkpoints").exists()  # parameters only, no optimiser state


def test_a_shipped_config_is_in_the_current_layout_and_its_manifest_fingerprint_the_presets():
    for name, entry in MANIFEST.items():
        text = checkpoint.config_path(CHECKPOINTS / name).read_text()
        cfg = checkpoint.read_config(CHECKPOINTS / name)
        assert json.loads(text)["version"] == VERSION and text == to_json(cfg), name
        assert entry["config_fingerprint"] == config_fingerprint(get_preset(entry["cell"])), name


def _version_3(cfg) -> dict:
    """``cfg`` as version 3 wrote it: the fields version 4 made constants at the constants' values."""
    d = to_dict(cfg)
    data = {**d["data"], **{k[5:]: v for k, v in V3_CONSTANTS.items() if k.startswith("data.")}}
    return {**d, **{k: v for k, v in V3_CONSTANTS.items() if not k.startswith("data.")}, "init_from": "",
            "keep_checkpoints": 3, "version": 3, "data": data}


def _version_2(cfg) -> dict:
    """``cfg`` as version 2 wrote it: version 3's layout and the init-from options at their defaults."""
    return {**_version_3(cfg), "version": 2, "critic_base": "l2", "init_from_loss": False, "init_from_log_std": True}


def _version_1(cfg) -> dict:
    """``cfg`` as version 1 wrote it: no version key, the removed fields at the values it behaves as."""
    d = {k: v for k, v in _version_2(cfg).items() if k not in ("version", "meta_lr_scales")}
    (at, factor), = cfg.meta_lr_scales or ((0, 1.0),)
    cap = 1.25 if cfg.data.family in ("door", "mixed") else 1.0
    return {**d, "hidden": list(cfg.hidden), "meta_lr_drop_at": at, "meta_lr_drop": factor, "target_kl": 0.0,
            "mask_obs": [], "shard_tasks": True, "door_progress_cap": cap}


@pytest.mark.parametrize("preset", ["reacher-biased", "door-gesture", "pick-gesture", "tiny"])
def test_a_version_1_config_upgrades_to_its_preset(preset):
    cfg = get_preset(preset)
    assert from_dict(_version_1(cfg)) == cfg == from_dict(json.loads(to_json(cfg)))


@pytest.mark.parametrize("field, value", [("target_kl", 0.2), ("mask_obs", [3]), ("shard_tasks", False),
                                          ("door_progress_cap", 1.0)])
def test_a_version_1_config_whose_removed_field_changed_behaviour_is_refused_naming_it(field, value):
    with pytest.raises(ConfigError, match=f"version 1: {field}="):
        from_dict({**_version_1(get_preset("door-gesture")), field: value})
    with pytest.raises(ConfigError, match="newer"):
        from_dict({**to_dict(get_preset("tiny")), "version": VERSION + 1})


@pytest.mark.parametrize("field, value", [("critic_base", "linear"), ("init_from_loss", True),
                                          ("init_from_log_std", False)])
def test_a_version_2_config_upgrades_unless_an_init_from_option_changed_behaviour(field, value):
    """Version 3 replaced the init-from options by the warm start: at their old defaults they drop."""
    v2 = _version_2(get_preset("door-gesture"))
    assert from_dict(v2) == get_preset("door-gesture")
    with pytest.raises(ConfigError, match=f"version 2: {field}="):
        from_dict({**v2, field: value})


@pytest.mark.parametrize("preset", ["reacher-biased", "door-gesture", "pick-gesture", "tiny"])
def test_a_version_3_config_upgrades_to_its_preset(preset):
    """Version 4 made fields no preset, test or documented command set into module constants: at the
    constants' values they drop; ``keep_checkpoints`` at any value (it changed nothing a run computed)."""
    cfg = get_preset(preset)
    assert from_dict(_version_3(cfg)) == cfg == from_dict({**_version_3(cfg), "keep_checkpoints": 5})


@pytest.mark.parametrize("field, value", [("gamma", 0.99), ("ppo_clip", 0.3), ("inner_lr", 0.1), ("heldout_fold", 2),
                                          ("init_from", "runs/mi{seed}"), ("data.aim_noise", 0.05)])
def test_a_version_3_config_whose_constant_field_changed_behaviour_is_refused_naming_it(field, value):
    def changed(d):
        return {**d, "data": {**d["data"], field[5:]: value}} if field.startswith("data.") else {**d, field: value}

    for version, layout in ((3, _version_3), (1, _version_1)):  # version 1 through the chain of upgrades
        with pytest.raises(ConfigError, match=f"version {version}: {re.escape(field)}="):
            from_dict(changed(layout(get_preset("door-gesture"))))


def test_each_version_3_field_made_a_constant_is_at_its_constants_value():
    """The upgrade accepts a version-3 field at the value version 4 behaves as: its constant's."""
    assert V3_CONSTANTS == {
        "mean_init_scale": networks.MEAN_INIT_SCALE, "inner_lr": adapt.INNER_LR, "inner_grad_clip": adapt.INNER_GRAD_CLIP,
        "loss_hidden": losses.LOSS_HIDDEN, "weight_decay": meta.WEIGHT_DECAY, "meta_grad_clip": meta.META_GRAD_CLIP,
        "ppo_clip": ppo.CLIP, "gamma": ppo.GAMMA, "gae_lambda": ppo.GAE_LAMBDA, "baseline_reg": ppo.BASELINE_REG,
        "bc_lr": bc.BC_LR, "bc_many_steps": bc.BC_MANY_STEPS, "bc_batch": bc.BC_BATCH,
        "heldout_fold": dataset.HELDOUT_FOLD,
        "data.action_noise": demos.NOISY_ACTION_STD, "data.aim_noise": demos.NOISY_AIM_STD,
    }
    assert checkpoint.KEEP_CHECKPOINTS == 3  # version 3's default keep_checkpoints


def test_verify_names_an_altered_missing_or_extra_file(tmp_path):
    name = sorted(MANIFEST)[0]
    root = tmp_path / "checkpoints"
    shutil.copytree(CHECKPOINTS / name, root / name)
    ship.write_manifest(root, {"runs": {name: MANIFEST[name]}})
    assert ship.verify(root) == []
    (root / name / "metrics.csv").write_text("altered\n")
    (root / name / "learning_curve.png").unlink()
    (root / name / "notes.txt").write_text("x")
    shutil.copytree(root / name, root / "other" / "seed0")
    problems = "\n".join(ship.verify(root))
    assert "metrics.csv: sha256 differs" in problems and "learning_curve.png: missing" in problems
    assert "notes.txt: not in the manifest" in problems and "other/seed0: a run dir not in the manifest" in problems


@pytest.fixture(scope="module")
def shipped_tiny(tmp_path_factory, tiny_data_dir):
    """A tiny run and its parameters-only copy."""
    base = tmp_path_factory.mktemp("ship")
    cfg = dataclasses.replace(get_preset("tiny"), data_dir=str(tiny_data_dir))
    train(cfg, base / "run", quiet=True)
    assert ship.ship_run(base / "run", base / "shipped") == 3
    return cfg, base / "run", base / "shipped"


def test_a_shipped_run_evaluates_as_the_run_and_cannot_be_resumed(shipped_tiny):
    cfg, run, shipped = shipped_tiny
    ours, theirs = (evaluate_runs([d], episodes=8, log=lambda *_: None)[0] for d in (run, shipped))
    assert ours["successes"] == theirs["successes"] and theirs["checkpoint_iteration"] == 3
    with pytest.raises(ConfigError, match="cannot be resumed"):
        train_checked(cfg, shipped, quiet=True)
    with pytest.raises(ConfigError, match="cannot be resumed"):  # the experiments' path too
        train(cfg, shipped, quiet=True)


def test_damaged_shipped_parameters_are_named(shipped_tiny, tmp_path):
    _, _, shipped = shipped_tiny
    broken = tmp_path / "broken"
    shutil.copytree(shipped, broken)
    data = sorted(p for p in (broken / "params").rglob("*") if p.is_file() and p.stat().st_size > 100)[-1]
    data.write_bytes(b"\0" * data.stat().st_size)
    with pytest.raises(RunDirError, match="differs from what was written"):
        evaluate_runs([broken], episodes=2, log=lambda *_: None)


@pytest.mark.slow
def test_eval_py_gives_a_shipped_point_nav_seed_its_count():
    name = "point_nav-biased/seed100"
    r = run_process("eval.py", CHECKPOINTS / name, "--episodes", "200", "--quiet")
    assert r.returncode == 0, r.stderr[-2000:]
    assert abs(last_json(r.stdout)["successes"] - MANIFEST[name]["successes"]) <= 3


def test_recount_compares_each_shipped_seed_with_its_count(shipped_tiny, tmp_path):
    """--recount evaluates a shipped seed as its count was made and says when it is off by more than 3."""
    cfg, _, shipped = shipped_tiny
    root = tmp_path / "checkpoints"
    shutil.copytree(shipped, root / "tiny" / "seed0")
    (adapted,), (alone,) = evaluate_runs_at_steps([root / "tiny" / "seed0"], [None, 0], fold=4, episodes=8,
                                                  log=lambda *_: None)
    entry = {"cell": "tiny", "seed": 0, "fold": 4, "episodes": 8, "successes": adapted["successes"],
             "control_successes": alone["successes"]}
    ship.write_manifest(root, {"runs": {"tiny/seed0": entry}})
    assert [r["within"] for r in ship.recount(root=root)] == [True]
    off = {**entry, "successes": adapted["successes"] + 4 if adapted["successes"] <= 4 else adapted["successes"] - 4}
    ship.write_manifest(root, {"runs": {"tiny/seed0": off}})
    assert [r["within"] for r in ship.recount(root=root)] == [False]
    assert ship.recount(["another-cell"], root=root) == []
