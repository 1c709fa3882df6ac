# One lent-GPU call measuring issue #63's rows, run with carry [".gpu/site.tar.xz"] (scripts/device_pack.sh):
#   BUDGET=530 bash scripts/device_bench63.sh
# Each part is capped by what is left of BUDGET seconds and skipped with 45 s or less left; PARTS picks and
# orders them (default all, in this order), each writing its JSON under $OUT:
#   tts      cold time to 0.95 held-out per seed, dataset recorded in the run (bench.time_to_success --seeds),
#            for each of TTS_PRESETS (default point_nav-biased), at most TTS_MAX s a seed (default 60)
#   record   dataset recording tasks/s, point_nav-biased and door-gesture (bench.recording)
#   compile  the train step's compile, point_nav-biased and door-gesture, with XLA's GPU autotuning on and off
#            (bench.compile_time --xla-flags)
#   second   a cold then a warm train.py process through the persistent cache (bench.second_run)
#   ratio    rollout vs raw jit(vmap(step)) at each recipe's batch, point_nav and door (bench.rollout_ratio)
#   split    meta-iteration vs plain PPO step and vs raw stepping, point_nav and door (bench.meta_split)
#   env      door / pick / mixed at 1024 / 4096 / 16384, compile and stepping apart (bench.env_throughput)
# The door and pick rows of tts take minutes a seed: a call of their own, a seed or two each, e.g.
#   BUDGET=530 PARTS=tts TTS_PRESETS=door-gesture TTS_SEEDS="0 1" TTS_MAX=200 bash scripts/device_bench63.sh
# On a CPU (the venv active, PYTHONPATH=$PWD) TINY=1 runs every part at the tiny preset and sizes, a smoke run:
#   OUT=/tmp/o TINY=1 BUDGET=1800 bash scripts/device_bench63.sh
source scripts/device_lib.sh
PARTS=${PARTS:-tts record compile second ratio split env}
if [ -n "$TINY" ]; then
  TTS_PRESETS=tiny; PRESETS=tiny; TTS_ARGS="--episodes 4 --eval-every 1 --target 1.01"; REC_ARGS="--tasks 20"
  ENV_ARGS="--families point_nav --batches 4 8 --steps 2 --repeats 1"; SEEDS="0 1"
else
  PRESETS="point_nav-biased door-gesture"; TTS_ARGS=""; REC_ARGS=""; SEEDS=${TTS_SEEDS:-0 1 2}
  ENV_ARGS="--families door pick mixed --batches 1024 4096 16384 --jobs 2 --cap-s 150"
fi
step() { capped bench63.log 45 "$@"; }
for part in $PARTS; do case $part in
  tts) for preset in ${TTS_PRESETS:-point_nav-biased}; do
         step "tts $preset" python -m bench.time_to_success --preset "$preset" --seeds $SEEDS \
             --max-seconds "${TTS_MAX:-60}" $TTS_ARGS --out "$OUT/time_to_success_$preset.json"
       done ;;
  record) step record python -m bench.recording --presets $PRESETS --against-chunked $REC_ARGS --out "$OUT/recording.json" ;;
  compile) step compile python -m bench.compile_time --presets $PRESETS --budget-s $(($(left) - 60)) \
               --xla-flags=,--xla_gpu_autotune_level=0 --out "$OUT/compile_time.json" ;;
  second) p=${PRESETS%% *}; step second python -m bench.second_run --preset $p --out "$OUT/second_run_$p.json" ;;
  ratio) for p in $PRESETS; do step "ratio $p" python -m bench.rollout_ratio --preset $p \
             --out "$OUT/rollout_ratio_$p.json"; done ;;
  split) for p in $PRESETS; do step "split $p" python -m bench.meta_split --preset $p \
             --out "$OUT/meta_split_$p.json"; done ;;
  env) step env python -m bench.env_throughput $ENV_ARGS --budget-s $(($(left) - 20)) \
           --out "$OUT/env_throughput.json" ;;
  *) echo "unknown part $part" | tee -a "$OUT/bench63.log" ;;
esac; done
echo "done at $SECONDS s; $(left) s left" | tee -a "$OUT/bench63.log"
ls -la "$OUT"
