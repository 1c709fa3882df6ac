# Sourced by the one-call device scripts (device_experiments.sh, device_table2.sh, device_tts.sh, device_bench.sh, device_determinism.sh): the clock of
# BUDGET seconds, the packages the GPU image lacks (scripts/device_env.sh, where there is a GPU), `capped`,
# `tar_out` and `snapshot`.  A call's limit can be under BUDGET (the machine's start counts against the session's time):
# keep BUDGET 60-90 s under the budget_left_s that status gives before a cold start.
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
# tar_out NAME DIR: tars DIR as $OUT/NAME through $OUT/NAME.part, so a half-written tar never replaces a whole one.
tar_out() { tar czf "$OUT/$1.part" "$2" && mv "$OUT/$1.part" "$OUT/$1"; }
# snapshot SECS NAME DIR: every SECS s, until killed (run it in the background), tars DIR under $OUT as NAME
# (`tar_out`) and prints the last iteration and wall time of each seed*/metrics.csv under DIR.  A call killed
# at its limit then still brings back DIR as it was at the last snapshot (its newest whole checkpoints),
# where the tar after the training would be lost.
snapshot() {
  local secs=$1 name=$2 dir=$3 m
  while sleep "$secs"; do
    [ -d "$dir" ] || continue
    tar_out "$name" "$dir" 2>/dev/null
    for m in "$dir"/seed*/metrics.csv; do
      [ -f "$m" ] && echo "   $SECONDS s: $m at $(tail -n 1 "$m" | cut -d, -f1-2)"
    done
  done
}
