"""scripts/device_slim.sh: a GPU call's tree without the shipped checkpoints it does not read, and back."""

import shutil
import subprocess
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "device_slim.sh"


def git(repo, *args):
    return subprocess.run(["git", *args], cwd=repo, check=True, capture_output=True, text=True).stdout


@pytest.fixture
def repo(tmp_path):
    if shutil.which("git") is None:
        pytest.skip("no git")
    git(tmp_path, "init", "-q")
    for f in ("checkpoints/keep/seed0/a.bin", "checkpoints/drop/seed0/b.bin", "code.py"):
        (tmp_path / f).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / f).write_text(f)
    git(tmp_path, "add", "-A")
    git(tmp_path, "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "init")
    return tmp_path


def slim(repo, *args):
    return subprocess.run(["bash", str(SCRIPT), *args], cwd=repo, capture_output=True, text=True)


def test_slim_keeps_only_the_named_folders_and_restore_brings_the_rest_back(repo):
    assert slim(repo, "checkpoints/keep").returncode == 0
    assert (repo / "checkpoints/keep/seed0/a.bin").is_file() and (repo / "code.py").is_file()
    assert not (repo / "checkpoints/drop").exists()  # the file and its emptied folders
    assert slim(repo, "--restore").returncode == 0
    assert (repo / "checkpoints/drop/seed0/b.bin").read_text() == "checkpoints/drop/seed0/b.bin"
    assert git(repo, "status", "--porcelain") == ""


def test_slim_refuses_uncommitted_checkpoints_and_unknown_folders(repo):
    (repo / "checkpoints/drop/seed0/b.bin").write_text("changed")
    out = slim(repo, "checkpoints/keep")
    assert out.returncode == 2 and "uncommitted" in out.stderr
    assert (repo / "checkpoints/drop/seed0/b.bin").read_text() == "changed"  # nothing deleted
    git(repo, "checkout", "--", "checkpoints")
    out = slim(repo, "checkpoints/nope")
    assert out.returncode == 2 and "no folder" in out.stderr
    assert (repo / "checkpoints/drop/seed0/b.bin").is_file()
