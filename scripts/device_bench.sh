# One lent-GPU call re-measuring issue #6's bounds on the current code, run with carry [".whl"]:
#   BUDGET=560 bash scripts/device_bench.sh
# point_nav-biased's time to success (<= 60 s), the rollout / raw MJX ratio (>= 0.8), the meta-iteration
# against plain PPO (<= 1.5x), then the task-batch and n_meta sweeps, each capped by what is left of
# BUDGET seconds and skipped with 60 s or less left.  PRESET=tiny runs the same on a CPU (a smoke run:
# `OUT=/tmp/o PRESET=tiny RATIO_TASKS=4 BUDGET=900 bash scripts/device_bench.sh`, the venv active).
# Each JSON and the log come back under $OUT.
set -o pipefail; END=$((SECONDS+${BUDGET:-560})); PRESET=${PRESET:-point_nav-biased}
if command -v nvidia-smi >/dev/null; then source scripts/device_env.sh || exit 1; fi
mkdir -p "$OUT"
left() { echo $((END - SECONDS)); }
step() {  # a name, then its command
  local name=$1; shift
  [ "$(left)" -gt 60 ] || { echo "skipped $name: $(left) s left" | tee -a "$OUT/bench.log"; return; }
  echo "== $name at $SECONDS s" | tee -a "$OUT/bench.log"
  timeout "$(left)" "$@" 2>&1 | grep -v warp | tee -a "$OUT/bench.log"
}
step time_to_success python -m bench.time_to_success --preset "$PRESET" --max-seconds 60 \
    --out "$OUT/time_to_success_$PRESET.json"
step rollout_ratio python -m bench.rollout_ratio --family point_nav reacher --tasks ${RATIO_TASKS:-20 256} \
    --preset "$PRESET" --out "$OUT/rollout_ratio.json"
step meta_split python -m bench.meta_split --preset "$PRESET" --out "$OUT/meta_split.json"
step scaling python -m bench.scaling --preset "$PRESET" --budget-s $(($(left) - 60)) --out "$OUT/scaling.json"
echo "done at $SECONDS s; $(left) s left" | tee -a "$OUT/bench.log"
ls -la "$OUT"
