# One lent-GPU call re-measuring issue #6's bounds on the current code, run with carry [".gpu/site.tar.xz"] (scripts/device_pack.sh):
#   BUDGET=560 bash scripts/device_bench.sh
# point_nav-biased's time to success (<= 60 s), the rollout / raw MJX ratio (>= 0.8), the meta-iteration
# against plain PPO (<= 1.5x), then the task-batch and n_meta sweeps, each capped by what is left of
# BUDGET seconds and skipped with 60 s or less left.  PRESET=tiny runs the same on a CPU (a smoke run, the
# venv active and PYTHONPATH=$PWD: `OUT=/tmp/o PRESET=tiny RATIO_TASKS=4 BUDGET=900 bash scripts/device_bench.sh`).
# Each JSON and the log come back under $OUT.
source scripts/device_lib.sh; PRESET=${PRESET:-point_nav-biased}
step() { capped bench.log 60 "$@"; }
step time_to_success python -m bench.time_to_success --preset "$PRESET" --max-seconds 60 \
    --out "$OUT/time_to_success_$PRESET.json"
step rollout_ratio python -m bench.rollout_ratio --family point_nav reacher --tasks ${RATIO_TASKS:-20 256} \
    --preset "$PRESET" --out "$OUT/rollout_ratio.json"
step meta_split python -m bench.meta_split --preset "$PRESET" --out "$OUT/meta_split.json"
step scaling python -m bench.scaling --preset "$PRESET" --budget-s $(($(left) - 60)) --out "$OUT/scaling.json"
echo "done at $SECONDS s; $(left) s left" | tee -a "$OUT/bench.log"
ls -la "$OUT"
