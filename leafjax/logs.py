"""TensorBoard event files of a training run, beside its ``metrics.csv``.

Every row of ``metrics.csv`` is also written as TensorBoard scalars into the run directory, at the
meta-iteration as the step; ``tensorboard --logdir runs`` shows every run below ``runs/``.  The
tags group the metrics of :func:`leafjax.leaf.make_outer_step` by kind.
"""

from __future__ import annotations

from pathlib import Path

from tensorboardX import SummaryWriter

TAGS = {  # metrics.csv column -> TensorBoard tag
    "train_success": "success/post_adaptation",
    "pre_success": "success/pre_adaptation",
    "train_return": "return/meta_train",
    "loss_first": "loss/outer_first_update",
    "loss_last": "loss/outer_last_update",
    "approx_kl": "ppo/approx_kl",
    "clip_frac": "ppo/clip_frac",
    "entropy": "ppo/entropy",
    "grad_norm": "ppo/grad_norm",
    "alpha_mean": "alpha/mean",
    "alpha_min": "alpha/min",
    "alpha_max": "alpha/max",
    "alpha_abs_max": "alpha/abs_max",
    "wall_time": "time/wall_s",
    "iteration_s": "time/iteration_s",
}
STEP = "iteration"


def tag(name: str) -> str:
    """The TensorBoard tag of a metric (``train/NAME`` for one without a group)."""
    return TAGS.get(name, f"train/{name}")


class TensorBoardLog:
    """Scalars of one run, one event file per process; a resumed run first drops later steps."""

    def __init__(self, run_dir, resume_step: int = 0):
        # purge_step: TensorBoard hides the events a crashed earlier process logged past the resume point
        self.writer = SummaryWriter(str(Path(run_dir)), purge_step=resume_step + 1 if resume_step else None,
                                    flush_secs=30)

    def append(self, row: dict) -> None:
        step = int(row[STEP])
        for name, value in row.items():
            if name != STEP:
                self.writer.add_scalar(tag(name), float(value), step)

    def flush(self) -> None:
        self.writer.flush()

    def close(self) -> None:
        self.writer.close()


def read_scalars(run_dir) -> dict[str, list[tuple[int, float]]]:
    """Every scalar tag in ``run_dir``'s event files -> [(step, value)], read with TensorBoard's own
    event reader (what ``tensorboard --logdir`` loads)."""
    # heavy (~0.4 s), and only for reading a run back (the tests): not paid by every training run
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    acc = EventAccumulator(str(run_dir), size_guidance={"scalars": 0})
    acc.Reload()
    return {t: [(e.step, e.value) for e in acc.Scalars(t)] for t in acc.Tags()["scalars"]}
