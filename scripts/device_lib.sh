# Sourced by the one-call device scripts (device_experiments.sh, device_table2.sh, device_tts.sh, device_bench.sh, device_determinism.sh): the clock of
# BUDGET seconds, the GPU image's wheels (scripts/device_env.sh, where there is a GPU) and `capped`.
set -o pipefail; END=$((SECONDS+${BUDGET:-560}))
if command -v nvidia-smi >/dev/null; then source scripts/device_env.sh || exit 1; fi
mkdir -p "$OUT"
left() { echo $((END - SECONDS)); }
# capped LOG MIN NAME CMD...: runs CMD within what is left of BUDGET, or skips it (status 1) with MIN s or
# less left; its output (less warp's warnings) and when it stopped go to $OUT/LOG.
capped() {
  local log=$OUT/$1 min=$2 name=$3; shift 3
  if [ "$(left)" -le "$min" ]; then echo "skipped $name: $(left) s left" | tee -a "$log"; return 1; fi
  echo "== $name at $SECONDS s" | tee -a "$log"
  timeout "$(left)" "$@" 2>&1 | grep -v warp | tee -a "$log"
  echo "$name stopped at $SECONDS s; $(left) s left" | tee -a "$log"
}
