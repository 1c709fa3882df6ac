"""Running the project's commands from tests: as a real process, or in this one.

A real process costs a Python and JAX start (5-20 s on the 2-core CI machine, more than most of
what it checks), so each command keeps a few real-process tests (the end-to-end runs, one
bad-input check) and its other cases call the command's ``main`` through ``run_main``, as its
``__main__`` does: the same exit status, stdout and stderr.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import pytest

from leafjax.cli import run_main

ROOT = Path(__file__).resolve().parents[1]


def run_process(*args, env: dict | None = None, timeout: float = 900) -> subprocess.CompletedProcess:
    """``python ARGS...`` in the repository root, in a new process; output captured as text."""
    return subprocess.run([sys.executable, *map(str, args)], cwd=ROOT, capture_output=True, text=True,
                          timeout=timeout, env={**os.environ, **(env or {})})


def run_in_process(main: Callable[[list[str]], int], argv, capsys) -> tuple[int, str, str]:
    """``main(argv)`` as its ``__main__`` runs it: (exit status, stdout, stderr)."""
    capsys.readouterr()
    with pytest.raises(SystemExit) as exit_:
        run_main(main, [str(a) for a in argv])
    out, err = capsys.readouterr()
    return exit_.value.code or 0, out, err


def last_json(stdout: str) -> dict:
    """The JSON object on a command's last stdout line."""
    return json.loads(stdout.strip().splitlines()[-1])


def error_lines(stderr: str) -> list[str]:
    return [line for line in stderr.strip().splitlines() if line.startswith("error")]
