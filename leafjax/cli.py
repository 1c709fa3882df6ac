"""Shared CLI plumbing: configs from presets + tyro overrides, and the exit-status contract.

Exit 0 on success, 2 on bad input (one line on stderr), 1 otherwise.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path

import tyro

from leafjax.config import Config
from leafjax.errors import ConfigError, DemoError, RunDirError
from leafjax.presets import DEFAULT_PRESET, catalogue, get_preset
from tasks.registry import UnknownName


class BadInput(ValueError):
    """A user error reported as one line and exit status 2."""


BAD_INPUT = (BadInput, ConfigError, DemoError, UnknownName, FileNotFoundError, RunDirError)


def program_name(script: str) -> str:
    """The name a command's usage line shows: ``leafjax-train`` when started as the installed command,
    else the script (``train.py``)."""
    started = Path(sys.argv[0]).name
    return started if started.startswith("leafjax-") else script


DIVERGED = FloatingPointError  # a run stopped on NaN/inf: not bad input, but said in one line too


def run_main(main: Callable[[list[str]], int], argv=None) -> None:
    """Runs ``main``; bad input exits 2 and a diverged run 1, each with a one-line reason on stderr."""
    try:
        code = main(sys.argv[1:] if argv is None else argv)
    except (*BAD_INPUT, DIVERGED) as e:
        print(f"error: {' '.join(str(e).split())}", file=sys.stderr)
        code = 1 if isinstance(e, DIVERGED) else 2
    sys.exit(code)


def parse_with_preset(argv: list[str], prog: str, extra: Callable[[argparse.ArgumentParser], None]):
    """``--preset NAME`` picks the defaults; every Config field can then be overridden by flag.

    Returns (the parsed extra arguments, the Config).
    """
    pre = argparse.ArgumentParser(prog=prog, add_help=False)
    pre.add_argument("--preset", default=DEFAULT_PRESET, help=f"a named config (default {DEFAULT_PRESET})")
    extra(pre)
    known, rest = pre.parse_known_args(argv)
    description = (f"--preset NAME picks a named config (default {DEFAULT_PRESET}); the flags below override "
                   "its fields. Presets, methods, task families and flaws are listed above.")
    if any(a in ("-h", "--help") for a in argv):
        pre.print_help()
        print(f"\n{catalogue()}\n")
    cfg = tyro.cli(Config, default=get_preset(known.preset), args=rest, prog=prog, description=description)
    return known, cfg
