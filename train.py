"""Meta-train a method: ``python train.py --preset NAME --run-dir DIR [overrides]``.

Writes DIR/config.json, orbax checkpoints under DIR/checkpoints/ and DIR/metrics.csv; resumes
from the latest checkpoint when DIR already holds one.
"""

from __future__ import annotations

from leafjax.cli import BadInput, parse_with_preset, run_main


def _args(p):
    p.add_argument("--run-dir", help="run directory (created; resumed if it holds a run)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def check_bookkeeping(cfg) -> None:
    """Counts that must be positive (a zero ``checkpoint_every`` would divide by zero mid-run)."""
    for name in ("iterations", "checkpoint_every", "keep_checkpoints"):
        if getattr(cfg, name) < 1:
            raise BadInput(f"--{name.replace('_', '-')} {getattr(cfg, name)}: must be at least 1")


def main(argv: list[str]) -> int:
    from leafjax import compile_cache, progress
    from leafjax.presets import run_config_changes
    from leafjax.trainer import train, train_folds

    compile_cache.enable()  # on by default: docs/speed.md
    args, cfg = parse_with_preset(argv, "train.py", _args)
    progress.set_quiet(args.quiet)
    if not args.run_dir:
        raise BadInput("--run-dir DIR is required")
    check_bookkeeping(cfg)
    train_folds(cfg)  # a bad --validation-fold fails here, before any dataset is recorded
    diff = run_config_changes(args.run_dir, cfg)
    if diff:
        raise BadInput(f"{args.run_dir} holds a run with a different config ({', '.join(diff)}); use a new --run-dir")
    train(cfg, args.run_dir, quiet=args.quiet)
    return 0


if __name__ == "__main__":
    run_main(main)
