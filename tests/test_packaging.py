"""pyproject.toml's commands are the programs train.py and eval.py run, and constraints.txt pins a version
within pyproject's range for every requirement, for each Python version the markers tell apart."""

import importlib
import tomllib

import pytest
from clitools import ROOT
from packaging.requirements import Requirement

import eval as eval_cli
import train as train_cli

PROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]


def target(spec: str):
    """The object a ``module:attribute`` entry point names."""
    module, attribute = spec.split(":")
    return getattr(importlib.import_module(module), attribute)


@pytest.mark.parametrize("command, script", [("leafjax-train", train_cli), ("leafjax-eval", eval_cli)])
def test_the_commands_run_the_scripts_programs(command, script):
    entry = target(PROJECT["scripts"][command])
    module = importlib.import_module(entry.__module__)
    assert callable(entry) and module.main is script.main  # the script runs the same main
    assert f"from {entry.__module__} import entry" in (ROOT / script.__file__).read_text()  # under the same entry


def requirements() -> list[Requirement]:
    extras = [r for name, reqs in PROJECT["optional-dependencies"].items() if name != "cuda" for r in reqs]
    return [Requirement(r) for r in [*PROJECT["dependencies"], *extras]]


def pins() -> list[Requirement]:
    lines = (ROOT / "constraints.txt").read_text().splitlines()
    return [Requirement(line) for line in lines if line.strip() and not line.startswith("#")]


@pytest.mark.parametrize("python", ["3.11", "3.12"])
def test_every_requirement_is_pinned_within_its_range(python):
    env = {"python_version": python, "python_full_version": f"{python}.0"}
    applies = lambda r: r.marker is None or r.marker.evaluate(env)
    pinned = {}
    for pin in filter(applies, pins()):
        (spec,) = pin.specifier
        assert spec.operator == "==", pin
        pinned[pin.name] = spec.version
    for req in filter(applies, requirements()):
        assert req.name in pinned, f"constraints.txt pins no {req.name}"
        assert req.specifier.contains(pinned[req.name]), f"{req.name}=={pinned[req.name]} is outside {req}"
