# One lent-GPU call of times to success (bench/time_to_success.py), run with carry [".gpu/site.tar.xz"] (scripts/device_pack.sh) (and a
# dataset packed by scripts/device_pack.sh, if it fits: then that run finds it instead of recording it):
#   BUDGET=560 RUNS="pick-gesture,--row,leaf-critic,--eval-every,25 reacher-biased" bash scripts/device_tts.sh
# Each run is a preset and its flags, commas for spaces; it is capped by what is left of BUDGET seconds
# (less 40 s for its last evaluation and the JSON) and skipped with 90 s or less left.  Datasets go under
# data/ (recorded there when missing; the JSON says which).  Pick's LeaF rows start from pick's
# meta-imitation run, copied under results/runs first from checkpoints/table2/pick/meta-imitation, which no
# longer ships (`git checkout 5bcbef7 -- checkpoints/table2/pick/meta-imitation` before the call); with
# THETA=train, its seed 0 is trained in the call instead (dataset recording and training timed in the log: pick's time to success end to end).
# Each JSON and its log come back under $OUT.
source scripts/device_lib.sh
mkdir -p results/runs/table2/pick
if [ "${THETA:-copy}" = train ]; then
  t=$SECONDS
  capped tts.log 0 "pick meta-imitation seed 0" python -m experiments.table2 --stage train --families pick \
      --rows meta-imitation --seeds 0 --quiet
  echo "pick meta-imitation seed 0: dataset and training $((SECONDS - t)) s; $(left) s left" | tee -a $OUT/tts.log
  cp results/runs/table2/pick/meta-imitation/seed0/metrics.csv $OUT/pick_meta-imitation_seed0_metrics.csv
fi
[ -d results/runs/table2/pick/meta-imitation ] || cp -r checkpoints/table2/pick/meta-imitation results/runs/table2/pick/ || exit 1
for run in ${RUNS:-pick-gesture,--row,leaf-critic,--eval-every,25 reacher-biased}; do
  name=$(echo "$run" | tr -c 'A-Za-z0-9_.\n-' _)
  capped tts.log 90 "$run" python -m bench.time_to_success --preset ${run//,/ } --data-dir data \
      --max-seconds $(($(left) - 40)) --out "$OUT/tts_$name.json"
done
ls -la $OUT
