"""Table 2: door opening and pick-and-place from demos that only gesture, every method.

``python -m experiments.table2 [--seeds 0 1 2] [--episodes 200] [--families door pick] [--rows ...]``
trains each row from its family's ``*-gesture`` preset on the GPU, evaluates each seed on the
held-out fold and writes ``results/table2.md``, ``results/table2.json`` and the bar chart
``results/table2.png``.  The second-to-last row meta-trains
and tests leaf-critic on door with mixed demos (each demo one of perfect, biased, noisy, truncated
or gesture); the one after it, door leaf-metric with PPO's early stop of the meta-updates, and the
last two, door leaf-metric with its meta learning rate a tenth after iteration 200, then after 100.  On
pick the LeaF rows start theta from the meta-imitation row's run of the same seed
(``--init-from``), as the paper did for picking, at a std of 0.05 (``PICK_LEAF``); leaf-metric's
alpha and phi start fresh, and leaf-critic starts from that run's whole procedure (``PICK_CRITIC``), as
pick's second leaf-metric row does, its residual's base that run's linear loss (``PICK_METRIC_LINEAR``);
pick's ``+linear-long`` and ``leaf-critic+long`` rows move the meta lr's step down to 600 of 800
iterations (``PICK_LONG``).  Door's mixed-demos ``+cap125`` rows pay the reward's progress to 25 cm
(the success line at 20), ``+cap125-step100`` with the meta lr a tenth after 100; ``+envs40`` rows
take 40 episodes of each task's adapted policy per iteration (the authors' value), not 20, and ``+tasks2000``
records 2000 tasks, not 1000; pick's ``+linear-envs40-long`` trains ``+linear-envs40`` on to 800, and
``leaf-critic+long-envs40`` is ``+long`` with ENVS_40, ``leaf-critic+envs40-step470`` that row with its
step down at 470 of 700.  Each row's comment
says what it was fixed from, before it trained.
"""

from experiments.table import Row, Table, main

# 40 episodes of each task's adapted policy per iteration, the authors' value, not _GPU_3D's 20 (reacher's
# preset took 40 after it nearly doubled success on a training fold; README).
ENVS_40 = {"envs_per_task": 40}

# Pick's LeaF rows start from the meta-imitation theta at std 0.05, the most at which those policies
# still pick (results/policy_noise_pick_*.md; at the source's 0.37 no training rollout picks), with
# the meta learning rate at which training success held there (results/pick_probes/, README), a
# tenth of it from iteration 430 on, where leaf-critic's training success had levelled off since
# about 300 (as reacher's preset steps down at its plateau).  Leaf-critic also takes that run's alpha
# and its linear loss as Q's base (--critic-base linear --init-from-loss), so its first adaptation
# is that run's; leaf-metric's alpha and metric start fresh.  Leaf-metric's settings were fixed on
# 2026-12-20 before the row trained (a first start at std 0.37, dropped, picked in none of its first
# 20 iterations' training rollouts).
PICK_LEAF = {"init_from_log_std": False, "init_log_std": -3.0, "meta_lr": 3e-4, "meta_lr_drop_at": 430,
             "meta_lr_drop": 0.1}
PICK_CRITIC = {"critic_base": "linear", "init_from_loss": True, **PICK_LEAF}

# Pick leaf-metric's second row: PICK_CRITIC's start for the metric, its residual's base the
# meta-imitation run's linear loss (W [mu, s*] + b, the ``metric-linear`` loss; its MLP 0 at init), so
# that, as leaf-critic's, its first adaptation is that run's.  Fixed on 2026-12-23 before it trained,
# with no new setting: the first row (alpha and metric fresh) picked in none of its 600 iterations'
# training rollouts and scored 0.0, where leaf-critic from the whole procedure scored 93.0; every other
# setting is PICK_CRITIC's.
PICK_METRIC_LINEAR = PICK_CRITIC

# Pick leaf-metric's third row: PICK_METRIC_LINEAR's start, its meta lr's step down moved from 430 to
# 600 and 200 iterations after it (800 in all).  Fixed on 2026-12-23 before it trained, from the second
# row's training logs alone (train_success in its shipped metrics.csv, per 100 iterations; no held-out
# episode chosen from): seeds 1 and 2, which started lower (0.27 and 0.39 over 1-100, against seed 0's
# 0.53), were still rising when the meta lr fell a tenth at 430 (0.82 -> 0.90 and 0.87 -> 0.92 from
# 331-430 to 431-530) and were flat after it (0.908 and 0.915 over 501-600), where seed 0, ahead, rose
# on to the end (0.954 over 501-600).  The step down is kept, later, as reacher's preset steps down at its
# plateau.  Every other setting is PICK_METRIC_LINEAR's.
PICK_LONG = {"iterations": 800, "meta_lr_drop_at": 600}
PICK_METRIC_LINEAR_LONG = {**PICK_METRIC_LINEAR, **PICK_LONG}

# Pick leaf-critic's second row: PICK_LONG's schedule, fixed on 2026-12-23 before it trained, from the first
# row's training logs alone: seed 1 rose over 401-500 and 501-600 (0.853, then 0.881) after the step down at
# 430, and seed 2 to 0.913 at 501-600, under seed 0's 0.951.  Every other setting is PICK_CRITIC's.
PICK_CRITIC_LONG = {**PICK_CRITIC, **PICK_LONG}

# Pick leaf-critic's third row: PICK_LONG's schedule with ENVS_40.  Fixed on 2026-12-24 before it trained (not
# trained that session), from training logs alone: +long's training success per 100 iterations was flat after
# its step down at 600 (0.950 -> 0.955, 0.886 -> 0.905, 0.933 -> 0.933 from 601-700 to 701-800), so more
# iterations at that rate are not indicated, while in pick leaf-metric's rows ENVS_40 ran ahead of the same
# settings with 20 episodes in all but two of eighteen windows of 100 (README).  Every other setting is +long's.
PICK_CRITIC_LONG_ENVS_40 = {**PICK_CRITIC_LONG, **ENVS_40}

# Pick leaf-critic's fourth row: the third's settings with the meta lr a tenth from 470, not 600, and 700
# iterations in all, so its 1-470 are the third row's and it resumes from the third row's iteration-470 state
# (kept in git at 34c1750 as checkpoints/unfinished/table2/pick/leaf-critic+long-envs40).  Fixed on
# 2026-12-24 before it trained, from the third row's training logs (its fold 4 and data seed 2 scored, the
# reason for a fourth row; neither chosen from): at the full meta lr and 40 episodes per task its training
# success per 10 iterations fell from 0.95, 0.90 and 0.92 over 461-470 to 0.60, 0.40 and 0.91 at its lowest
# over 491-530, with approximate KLs up to 0.2-1.0, and recovered only after its step down at 600 (+long, at 20
# episodes, had no such falls); 230 iterations after the step down, as the other rows' 170-200.  Its check on
# new tasks is data seed 3's, which no pick row has been scored on.
PICK_CRITIC_ENVS_40_STEP_470 = {**PICK_CRITIC_LONG_ENVS_40, "iterations": 700, "meta_lr_drop_at": 470}

# Pick leaf-metric's fourth row: PICK_METRIC_LINEAR (its schedule, the step down at 430 of 600) with
# ENVS_40.  Fixed on 2026-12-23 before it trained, from the second and third rows' training logs (no held-out
# episode chosen from): at the full meta lr past 430 +linear-long's seed 1 fell twice (0.617 over 451-500 and
# 0.387 over 551-600, per 50) and seed 2's approximate KL reached 1.8, while +linear's seeds 1 and 2 were still
# rising when the lr fell at 430; twice the episodes per task lower the meta-gradient's noise at the same lr.
PICK_METRIC_LINEAR_ENVS_40 = {**PICK_METRIC_LINEAR, **ENVS_40}

# Pick leaf-metric's fifth row: the fourth's settings trained 800 iterations, not 600 (the step down at 430
# kept, so iterations 1-600 are the fourth row's and the row resumes from its shipped iteration-600 state:
# the meta lr is constant but for that step, and each iteration's keys come from its index).  Fixed on
# 2026-12-24 before it trained, from the fourth row's training logs alone (no held-out or new-task episode
# chosen from): training success per 100 iterations rose from 401-500 to 501-600 in every seed (0.929 ->
# 0.966, 0.883 -> 0.922, 0.919 -> 0.942) at an approximate KL of 0.36 at most, so it had not levelled off.
PICK_METRIC_LINEAR_ENVS_40_LONG = {**PICK_METRIC_LINEAR_ENVS_40, "iterations": 800}

# Door leaf-metric's second row: PPO's early stop of the meta-updates, after the first row's seeds 0
# and 1 collapsed near iteration 580 (README).  0.2 from its training logs, fixed before it trained:
# above the last-update KL of 99% of the stable mixed-demos row's iterations (0.12-0.13), below the
# 0.31 that came two iterations before seed 0's collapse.
DOOR_METRIC_TARGET_KL = 0.2

# Door leaf-metric's third row: the meta learning rate a tenth after iteration 200 (from 201 on),
# fixed on 2026-12-22 before it trains, from the two rows' training logs (no held-out episode): their
# seeds that learned peaked by iterations 101-200 (training success 0.93 and 0.94 over 101-200 in the
# first row; 0.96 in the second's seed 2, whose seed 0 peaked at 130) and then fell as |alpha| grew
# (to 5.8 and 8.5 at the first row's collapses); in the second row the first update alone passed KL
# 0.2 in 590 and 596 of seeds 0 and 1's 600 iterations, so an early stop cannot bound a step at meta
# lr 0.01.  As pick's rows and reacher's preset step down at a plateau.
DOOR_METRIC_STEP_DOWN = {"meta_lr_drop_at": 200, "meta_lr_drop": 0.1}

# Door leaf-metric's fourth row: the step down at 100.  Fixed on 2026-12-22 beside two other schedules
# (scripts/jobs/door_metric_candidates.txt: this row's step down at 200, and a third of the meta lr with
# the step down at 200), each trained with validation fold 0 kept out and scored there, 200 episodes a
# seed (results/choose/door-*.json): step100 91.5, lr003-step200 88.8, step200 84.8.  The rule, written
# before they ran, was to train the highest as a row on all four folds and evaluate its held-out fold once.
DOOR_METRIC_STEP_DOWN_100 = {"meta_lr_drop_at": 100, "meta_lr_drop": 0.1}

# Door leaf-metric's fifth row: step100's schedule with the door reward's progress term paid to 1.25
# times the 20 cm of success (the threshold unchanged).  experiments.door_misses found every miss of
# the learned-metric rows pulling the right door 18-20 cm, where the reward stops paying.  A one-seed
# CPU probe on validation fold 0 (step100's candidate seed 0, 60 more iterations at meta lr 0.001)
# scored 171 of 200 at cap 1 and 189 at 1.25 (results/door_progress_cap_probe/).  Fixed on 2026-12-23
# before it trained: the plan had been to train caps 1.25 and 1.5 as candidates on fold 0 first, but
# that session's device time, after failed starts, could not hold both candidates and a row; the
# row trains directly, chosen from fold 0 alone, and its held-out fold is evaluated once.
DOOR_PROGRESS_CAP_125 = {"door_progress_cap": 1.25}
DOOR_METRIC_CAP_125 = {**DOOR_METRIC_STEP_DOWN_100, **DOOR_PROGRESS_CAP_125}

# Door leaf-critic with mixed demos, second row: the door reward's progress term paid to 1.25 x 20 cm
# (the success line unchanged), its schedule the first row's.  Fixed on 2026-12-23 before it trained,
# from the first row's shipped checkpoints on fold 0, one of their training folds (the held-out fold
# not looked at again; ``python -m experiments.door_misses checkpoints/table2/door/leaf-critic+mixed/seedS
# --fold 0``): of 600 episodes 541 succeeded, 49 pulled the right handle short of 20 cm and 10 reached it
# without pulling; the short pulls' 90th percentile was 19.8-20.5 cm, where the reward stops paying, as
# in the metric rows' misses.  Its training success had levelled at 0.83-0.89 from iteration 301 with no
# collapse, so the meta lr's step down of the metric rows is not taken.  One row, no candidates: the
# session's device time held one call.
DOOR_MIXED_CAP_125 = DOOR_PROGRESS_CAP_125

# Door leaf-critic with mixed demos, third row: the second's cap with door leaf-metric's step down of the
# meta lr at 100 (DOOR_METRIC_STEP_DOWN_100).  Fixed on 2026-12-23 before it trained, from the second row's
# training logs and its shipped checkpoints on fold 0, one of their training folds (no held-out episode
# chosen from; results/door_mixed_cap125/fold0_misses.txt): its training success levelled from iteration 101
# (0.91-0.93 over 101-200, 0.93-0.95 over 501-600), the plateau at which the metric rows and reacher's preset
# step down; on fold 0 its seeds opened 191, 190 and 192 of 200, and the misses' largest displacements
# spread from under 1 cm to 26 cm (some past 20 cm and back), so no cap is taken from them.
DOOR_MIXED_CAP_125_STEP_DOWN_100 = {**DOOR_MIXED_CAP_125, **DOOR_METRIC_STEP_DOWN_100}

# Door leaf-critic with mixed demos, fourth row: the third's settings with ENVS_40.  Fixed on 2026-12-23
# before it trained, from the third row's training logs (no held-out episode chosen from): at a tenth of the
# meta lr from 101 its training success stayed flat at 0.94-0.98 per 100 iterations to 600, its approximate
# KL under 0.13, so more iterations at that rate would not lift it and its updates were not unstable; the
# misses on fold 0, a training fold (195 / 190 / 193 of 200), stalled early in the pull (median largest
# displacement 6-15 cm), not near the line, so no cap is taken from them.  More episodes per task lower the
# noise of each task's advantage estimates, which the step down alone lowers only by taking smaller steps.
DOOR_MIXED_CAP_125_STEP_DOWN_100_ENVS_40 = {**DOOR_MIXED_CAP_125_STEP_DOWN_100, **ENVS_40}

# Door leaf-critic with mixed demos, fifth row: the fourth's settings on a dataset of 2000 tasks, not 1000
# (1600 to train on; the most whose packed dataset, 40 MB, still fits an accelerator call's carry beside the
# site).  Fixed on 2026-12-24 before it trained, from the fourth row's figures on tasks it trained on and on
# new tasks it did not, no held-out fold of this row's dataset looked at: its shipped checkpoints open 197,
# 191 and 192 of 200 on fold 0, a training fold (results/door_mixed_envs40_more/fold0_misses.txt), 96.7% in
# all, and 92.3% on the new tasks of data seed 1 (experiments.fresh_tasks, which this row takes as a
# validation set now); that gap is one of fitting the training tasks, not of learning to pull (training
# success 0.96-0.98 per 100 iterations from 101 on).  Its check on unseen tasks is data seed 2's.
DOOR_MIXED_TASKS_2000 = {"n_tasks": 2000}

# Pick's meta-imitation cell, the theta source of pick's LeaF rows, trained 100 iterations (2026-12-15,
# 864 s on the 2-core CPU: all it had time for, of the preset's 600) and every pick LeaF row started from
# those; the row says so, so that training it again gives the same source.  Its meta lr is constant, so
# those 100 are a 100-iteration run's.  Trained on, the source changes: an H100 run of the preset's 600
# (2026-12-22) ended with |alpha| 18.3 (4.3 at 100), and leaf-critic from it trained at 0.02-0.04
# success over 150 iterations where from the shipped 100-iteration source it trained at 0.43-0.94 (README).
PICK_META_IMITATION = {"iterations": 100}

TABLE2 = Table(
    name="table2",
    title="Table 2: learning from gesture demonstrations (held-out fold)",
    presets={"door": "door-gesture", "pick": "pick-gesture"},
    rows=[
        Row("learning from scratch (few-shot)", "bc-few", {"door": 0, "pick": 0}),
        Row("learning from scratch (many)", "bc-many", {"door": 0, "pick": 0}),
        Row("meta-imitation", "meta-imitation", {"door": 14, "pick": 0}, config={"pick": PICK_META_IMITATION}),
        Row("LeaF, L2 loss", "leaf-l2", {"door": 0, "pick": 0}),
        Row("LeaF, learned metric", "leaf-metric", {"door": 100, "pick": 100}, init_from={"pick": "meta-imitation"},
            config={"pick": PICK_LEAF}),
        Row("LeaF, learned critic", "leaf-critic", {"door": 100, "pick": 100}, init_from={"pick": "meta-imitation"},
            config={"pick": PICK_CRITIC}),
        Row("LeaF, learned metric, from the meta-imitation run's whole procedure", "leaf-metric", {"pick": 100},
            init_from={"pick": "meta-imitation"}, config={"pick": PICK_METRIC_LINEAR}, variant="linear"),
        Row("LeaF, learned metric, from the meta-imitation run's whole procedure, meta lr a tenth after 600 of 800",
            "leaf-metric", {"pick": 100}, init_from={"pick": "meta-imitation"}, config={"pick": PICK_METRIC_LINEAR_LONG},
            variant="linear-long"),
        Row("LeaF, learned critic, meta lr a tenth after 600 of 800", "leaf-critic", {"pick": 100},
            init_from={"pick": "meta-imitation"}, config={"pick": PICK_CRITIC_LONG}, variant="long"),
        Row("LeaF, learned critic, meta lr a tenth after 600 of 800, 40 episodes per task", "leaf-critic", {"pick": 100},
            init_from={"pick": "meta-imitation"}, config={"pick": PICK_CRITIC_LONG_ENVS_40}, variant="long-envs40"),
        Row("LeaF, learned critic, 40 episodes per task, meta lr a tenth after 470 of 700", "leaf-critic", {"pick": 100},
            init_from={"pick": "meta-imitation"}, config={"pick": PICK_CRITIC_ENVS_40_STEP_470}, variant="envs40-step470"),
        Row("LeaF, learned metric, from the meta-imitation run's whole procedure, 40 episodes per task", "leaf-metric",
            {"pick": 100}, init_from={"pick": "meta-imitation"}, config={"pick": PICK_METRIC_LINEAR_ENVS_40},
            variant="linear-envs40"),
        Row("LeaF, learned metric, from the meta-imitation run's whole procedure, 40 episodes per task, 800 iterations",
            "leaf-metric", {"pick": 100}, init_from={"pick": "meta-imitation"},
            config={"pick": PICK_METRIC_LINEAR_ENVS_40_LONG}, variant="linear-envs40-long"),
        Row("LeaF, learned critic, mixed demos", "leaf-critic", {"door": 100}, flaw="mixed"),
        Row("LeaF, learned critic, mixed demos, progress paid to 25 cm", "leaf-critic", {"door": 100}, flaw="mixed",
            config={"door": DOOR_MIXED_CAP_125}, variant="cap125"),
        Row("LeaF, learned critic, mixed demos, progress paid to 25 cm, meta lr a tenth after 100", "leaf-critic",
            {"door": 100}, flaw="mixed", config={"door": DOOR_MIXED_CAP_125_STEP_DOWN_100}, variant="cap125-step100"),
        Row("LeaF, learned critic, mixed demos, progress paid to 25 cm, meta lr a tenth after 100, 40 episodes per task",
            "leaf-critic", {"door": 100}, flaw="mixed", config={"door": DOOR_MIXED_CAP_125_STEP_DOWN_100_ENVS_40},
            variant="cap125-step100-envs40"),
        Row("LeaF, learned critic, mixed demos, progress paid to 25 cm, meta lr a tenth after 100, 40 episodes per task, "
            "2000 tasks", "leaf-critic", {"door": 100}, flaw="mixed", config={"door": DOOR_MIXED_CAP_125_STEP_DOWN_100_ENVS_40},
            data={"door": DOOR_MIXED_TASKS_2000}, variant="cap125-step100-envs40-tasks2000"),
        Row("LeaF, learned metric, PPO early stop at KL 0.2", "leaf-metric", {"door": 100},
            config={"door": {"target_kl": DOOR_METRIC_TARGET_KL}}, variant="kl"),
        Row("LeaF, learned metric, meta lr a tenth after 200", "leaf-metric", {"door": 100},
            config={"door": DOOR_METRIC_STEP_DOWN}, variant="step200"),
        Row("LeaF, learned metric, meta lr a tenth after 100", "leaf-metric", {"door": 100},
            config={"door": DOOR_METRIC_STEP_DOWN_100}, variant="step100"),
        Row("LeaF, learned metric, meta lr a tenth after 100, progress paid to 25 cm", "leaf-metric", {"door": 100},
            config={"door": DOOR_METRIC_CAP_125}, variant="step100-cap125"),
    ],
)

if __name__ == "__main__":
    main(TABLE2, __doc__)
