"""``leafjax-train`` (and ``python train.py``): ``--preset NAME --run-dir DIR [overrides]`` meta-trains a method.

Writes DIR/config.json, orbax checkpoints under DIR/checkpoints/ and DIR/metrics.csv; resumes
from the latest checkpoint when DIR already holds one.
"""

from __future__ import annotations

from leafjax import compile_cache, progress
from leafjax.cli import BadInput, parse_with_preset, program_name, run_main
from leafjax.trainer import train_checked


def _args(p):
    p.add_argument("--run-dir", help="run directory (created; resumed if it holds a run)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def main(argv: list[str]) -> int:
    compile_cache.enable()  # on by default: docs/speed.md
    args, cfg = parse_with_preset(argv, program_name("train.py"), _args)
    progress.set_quiet(args.quiet)
    if not args.run_dir:
        raise BadInput("--run-dir DIR is required")
    train_checked(cfg, args.run_dir, quiet=args.quiet)
    return 0


def entry() -> None:
    """The command: :func:`main` on ``sys.argv`` under the exit-status contract (:func:`leafjax.cli.run_main`)."""
    run_main(main)
