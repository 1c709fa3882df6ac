"""``leafjax-eval`` (and ``python eval.py``): ``DIR [--fold K] [--episodes N] ...`` evaluates a run on held-out demos.

Adapts on each task's demos (the run's held-out fold by default, or ``--demos PATH``), rolls the
adapted policy out and prints, as its last stdout line, one JSON object with the success rate,
the number of episodes and a 95% Wilson interval.  ``--inner-steps 4 0`` evaluates both counts in
one program (the same start states) and prints a line for each, in that order.
"""

from __future__ import annotations

import argparse
import json
import os
import sys


def prefer_offscreen_gl(argv: list[str]) -> None:
    """MuJoCo picks its OpenGL backend when first imported: a video needs an offscreen one, and
    Mesa's EGL runs on a CPU machine.  Must run before anything imports mujoco."""
    if any(a == "--video" or a.startswith("--video=") for a in argv):
        os.environ.setdefault("MUJOCO_GL", "egl")


# Here, before the imports below (which import mujoco): eval.py and the leafjax-eval command both import
# this module first, so the command's own arguments choose the backend.
prefer_offscreen_gl(sys.argv[1:])

from leafjax import compile_cache, progress, video  # noqa: E402
from leafjax.cli import program_name, run_main  # noqa: E402
from leafjax.evaluate import evaluate_runs_at_steps  # noqa: E402
from leafjax.presets import catalogue  # noqa: E402


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=program_name("eval.py"), description=__doc__, epilog=catalogue(),
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("run_dir", help="a run directory written by train.py")
    p.add_argument("--fold", type=int, default=None, help="fold to evaluate (default: the run's held-out fold)")
    p.add_argument("--demos", default=None, help="a dataset folder to adapt on instead of the run's own")
    p.add_argument("--episodes", type=int, default=200, help="episodes (episode e is task e mod N)")
    p.add_argument("--inner-steps", type=int, nargs="+", default=None, metavar="N",
                   help="inner steps (default: the run's; 0 evaluates theta with no adaptation); several "
                        "counts: one JSON line each, from one compiled program")
    p.add_argument("--seed", type=int, default=0, help="seed of the start states (and of BC's init)")
    p.add_argument("--quiet", action="store_true", help="no progress bar (stdout holds only the JSON line either way; the checkpoint used is "
                        "still said on stderr)")
    p.add_argument("--video", default=None, metavar="PATH",
                   help="also write a video (.gif, or .mp4 with imageio-ffmpeg) of the adapted policy on the fold's "
                        "first tasks, their demos' paths drawn faintly; rendered offscreen (MUJOCO_GL=egl)")
    p.add_argument("--video-episodes", type=int, default=3, help="episodes in the video (default 3)")
    return p


def main(argv: list[str]) -> int:
    compile_cache.enable()  # on by default: docs/speed.md
    args = parser().parse_args(argv)
    progress.set_quiet(args.quiet)
    if args.video:
        video.check_path(args.video)
        try:
            video.check_offscreen_gl()  # before the evaluation, not after it
        except video.NoOffscreenGL as e:
            print(f"error: {e}", file=sys.stderr)
            return 1
    results = [r for (r,) in evaluate_runs_at_steps([args.run_dir], args.inner_steps or [None], args.fold, args.demos,
                                                    args.episodes, args.seed, log=lambda m: print(m, file=sys.stderr))]
    if args.video:  # of the first count's policy
        first = results[0]
        first["video"] = video.write_video(args.run_dir, args.video, first["fold"], args.demos, first["inner_steps"],
                                           args.video_episodes, args.seed)
    for result in results:
        print(json.dumps(result))
    return 0


def entry() -> None:
    """The command: :func:`main` on ``sys.argv`` under the exit-status contract (MuJoCo's OpenGL backend
    was chosen from the same arguments when this module was imported)."""
    run_main(main)
