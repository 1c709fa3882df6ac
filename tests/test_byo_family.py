"""A family from the user's own module: registered by name (``leafjax.register_family``), or named by its
import path ``module:Class``, which train.py records in config.json and eval.py imports again."""

import json

import pytest
from byo_family import Family as ByoFamily
from clitools import error_lines, last_json, run_process

import leafjax
from tasks.registry import FAMILIES, UnknownName, family_arg, make

IMPORT_PATH = "tests.byo_family:Family"


@pytest.fixture
def registered():
    leafjax.register_family("byo", ByoFamily, "point_nav with a 3 cm success radius")
    yield make("byo")
    FAMILIES.pop("byo")
    make.cache_clear()


def test_a_registered_family_is_made_and_listed(registered):
    from leafjax.presets import catalogue

    assert isinstance(registered, ByoFamily) and registered.name == "byo_point_nav"
    assert family_arg("byo") == "byo" and "point_nav with a 3 cm success radius" in catalogue()


def test_an_import_path_is_imported_on_demand():
    family = make(IMPORT_PATH)
    assert type(family).__name__ == "Family" and family.name == "byo_point_nav"
    assert (family.observation_size, family.action_size, family.horizon) == (12, 2, 50)


@pytest.mark.parametrize("name, why", [
    ("nosuch_family", "or an import path module:Class"),
    ("nosuch_module:Family", "cannot import module 'nosuch_module'"),
    ("tests.byo_family:Nope", "has no 'Nope'"),
    ("tests.byo_family:SUCCESS_RADIUS", "not a class or constructor"),
])
def test_a_bad_family_says_why(name, why):
    with pytest.raises(UnknownName, match=why):
        make(name)


def test_a_bad_name_is_refused():
    with pytest.raises(UnknownName, match="without ':'"):
        leafjax.register_family("a:b", ByoFamily)


@pytest.mark.slow
def test_train_and_eval_a_family_from_an_import_path(tmp_path):
    """The tiny preset through the real train.py on the user's family, then eval.py on the run dir."""
    run_dir = tmp_path / "run"
    r = run_process("train.py", "--preset", "tiny", "--data.family", IMPORT_PATH, "--run-dir", run_dir,
                    "--data-dir", tmp_path / "data", "--quiet")
    assert r.returncode == 0, r.stderr
    assert json.loads((run_dir / "config.json").read_text())["data"]["family"] == IMPORT_PATH
    (dataset,) = (tmp_path / "data").iterdir()
    assert json.loads((dataset / "metadata.json").read_text())["family"] == "byo_point_nav"
    r = run_process("eval.py", run_dir, "--episodes", "8", "--quiet")
    assert r.returncode == 0, r.stderr
    out = last_json(r.stdout)
    assert out["task"] == "byo_point_nav" and out["episodes"] == 8 and out["fold"] == 4
    bad = run_process("train.py", "--preset", "tiny", "--data.family", "nosuch_module:Family", "--run-dir",
                      tmp_path / "bad", "--quiet")
    assert bad.returncode == 2 and "cannot import module 'nosuch_module'" in error_lines(bad.stderr)[0], bad.stderr
