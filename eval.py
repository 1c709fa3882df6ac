"""Evaluate a run on held-out demos: ``python eval.py DIR [--fold K] [--episodes N] ...``.

Adapts on each task's demos (the run's held-out fold by default, or ``--demos PATH``), rolls the
adapted policy out and prints, as its last stdout line, one JSON object with the success rate,
the number of episodes and a 95% Wilson interval.
"""

from __future__ import annotations

import argparse
import json

from leafjax.cli import BadInput, run_main


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="eval.py", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("run_dir", help="a run directory written by train.py")
    p.add_argument("--fold", type=int, default=None, help="fold to evaluate (default: the run's held-out fold)")
    p.add_argument("--demos", default=None, help="a dataset folder to adapt on instead of the run's own")
    p.add_argument("--episodes", type=int, default=200, help="episodes (episode e is task e mod N)")
    p.add_argument("--inner-steps", type=int, default=None,
                   help="inner steps (default: the run's; 0 evaluates theta with no adaptation)")
    p.add_argument("--seed", type=int, default=0, help="seed of the start states (and of BC's init)")
    return p


def main(argv: list[str]) -> int:
    import jax

    from leafjax import checkpoint, demos, evaluate
    from leafjax.demos import N_FOLDS
    from leafjax.meta import Learner
    from leafjax.trainer import dataset_path
    from tasks.registry import make

    args = parser().parse_args(argv)
    if not checkpoint.config_path(args.run_dir).exists():
        raise BadInput(f"{args.run_dir}: no config.json (not a run directory written by train.py)")
    cfg = checkpoint.read_config(args.run_dir)
    fold = cfg.heldout_fold if args.fold is None else args.fold
    if not 0 <= fold < N_FOLDS:
        raise BadInput(f"--fold {fold}: folds are 0..{N_FOLDS - 1}")
    if args.episodes < 1:
        raise BadInput(f"--episodes {args.episodes}: must be at least 1")
    family = make(cfg.data.family)
    learner = Learner(cfg, family)
    inner_steps = cfg.inner_steps if args.inner_steps is None else args.inner_steps
    if not 0 <= inner_steps <= cfg.inner_steps and learner.method.kind == "leaf":
        raise BadInput(f"--inner-steps {inner_steps}: the run meta-learned rates for 0..{cfg.inner_steps} steps")

    params, used = None, None
    if learner.method.kind == "leaf":
        mgr = checkpoint.manager(args.run_dir, cfg.keep_checkpoints)
        params_state, used = checkpoint.restore_latest(mgr, learner.init_state(cfg.seed))
        if params_state is None:
            raise BadInput(f"{args.run_dir}: no usable checkpoint under checkpoints/")
        params = params_state.params
        print(f"using checkpoint {mgr.directory / str(used)} (iteration {used})")
    path = args.demos or dataset_path(cfg, family)
    meta = demos.read_metadata(path, family)
    demo_set = demos.load_fold(path, fold, family)

    succ = evaluate.episode_successes(learner, params, demo_set, args.episodes, inner_steps,
                                      jax.random.PRNGKey(args.seed))
    result = {
        "task": family.name,
        "method": cfg.method,
        "flaw": meta["flaw"],
        "fold": fold,
        "heldout": args.demos is not None or fold == cfg.heldout_fold,
        "tasks": demo_set.n_tasks,
        "inner_steps": inner_steps,
        "adaptation": (f"{cfg.bc_steps if inner_steps else 0} Adam steps of BC from scratch"
                       if learner.method.kind == "bc" else f"{inner_steps} meta-learned SGD steps"),
        "checkpoint_iteration": used,
        "seed": args.seed,
        "deterministic_policy": True,
        **evaluate.summarise(succ),
    }
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    run_main(main)
