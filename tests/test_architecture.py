"""docs/architecture.md's worked examples run as written, so the doc cannot rot: its ``python``
blocks add a method of a new kind and a family, each trained at the tiny preset's size."""

import re

import pytest
from clitools import ROOT

from leafjax import algorithms, methods
from tasks.registry import FAMILIES, make

DOC = ROOT / "docs" / "architecture.md"


def section_blocks(heading: str) -> list[str]:
    """The ```python blocks of the doc's ``## heading`` section."""
    text = DOC.read_text()
    section = text.split(f"\n## {heading}\n", 1)[1].split("\n## ", 1)[0]
    return re.findall(r"```python\n(.*?)```", section, re.S)


@pytest.fixture
def in_tmp(tmp_path, monkeypatch, tiny_data_dir):
    """A fresh working folder whose ``data/`` holds the tiny preset's recorded dataset (so the blocks'
    relative ``runs/`` and ``data/`` stay in it); the registrations the blocks make are undone after."""
    (tmp_path / "data").mkdir()
    for entry in tiny_data_dir.iterdir():
        (tmp_path / "data" / entry.name).symlink_to(entry)
    monkeypatch.chdir(tmp_path)
    yield tmp_path
    methods.METHODS.pop("leaf-cloning", None)
    algorithms.ALGORITHMS.pop("leaf-cloning", None)
    FAMILIES.pop("slider", None)
    make.cache_clear()


def run_blocks(heading: str) -> dict:
    blocks = section_blocks(heading)
    assert len(blocks) == 1, f"{DOC.name} '{heading}': {len(blocks)} python blocks"
    scope = {"__name__": "architecture_doc"}
    exec(compile(blocks[0], f"{DOC}:{heading}", "exec"), scope)
    return scope


def test_how_to_add_a_method(in_tmp):
    scope = run_blocks("How to add a method")
    assert (in_tmp / "runs" / "leaf-cloning" / "metrics.csv").exists()
    assert scope["report"]["adaptation"] == "4 meta-learned SGD steps on the task's demos"


def test_how_to_add_a_family(in_tmp):
    run_blocks("How to add a family")
    assert (in_tmp / "runs" / "slider" / "metrics.csv").exists()
