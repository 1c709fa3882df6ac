# One lent-GPU call of Table 2's training, run with carry [".gpu/site.tar.xz"] and the family's dataset,
# ".gpu/NAME.tar.xz" (packed by scripts/device_pack.sh; without it the call records the dataset, 60-120 s),
# which fit 64 MiB beside the tracked tree (8.5 MB on 2026-12-25; scripts/device_slim.sh takes checkpoints/ out):
#   BUDGET=560 FAMILY=door ROWS="leaf-critic" bash scripts/device_table2.sh
# Each row resumes its run dirs under results/runs (a warm machine keeps them) or starts fresh, trains
# within what is left of BUDGET seconds, and its run dirs come back as $OUT/FAMILY_ROW.tgz (16 MiB a
# file), written every minute of the training too (`snapshot`), so that a call killed at its limit still
# brings back its last minute's checkpoints.  COPY="meta-imitation" first copies those rows' run dirs from
# checkpoints/table2/FAMILY/ (or checkpoints/unfinished/table2/) under results/runs (the theta source of
# pick's LeaF rows, or a row to resume); COPY="SRC=ROW" starts ROW from row SRC's state.  Table 2's
# checkpoints no longer ship (checkpoints/ holds the recipes' parameters only, which cannot resume): check
# the resumable ones out of git history first, `git checkout 5bcbef7 -- checkpoints/table2/pick/meta-imitation`.
source scripts/device_lib.sh
FAMILY=${FAMILY:-door}
mkdir -p results/runs/table2/$FAMILY
for pair in ${COPY:-}; do  # a shipped cell, or a row's unfinished state kept to resume; SRC=ROW: SRC's as ROW's start
  row=${pair#*=} from=${pair%%=*}
  src=checkpoints/table2/$FAMILY/$from; [ -d "$src" ] || src=checkpoints/unfinished/table2/$FAMILY/$from
  [ -d results/runs/table2/$FAMILY/$row ] || cp -r "$src" results/runs/table2/$FAMILY/$row || exit 1
done
for row in $ROWS; do
  tgz="${FAMILY}_${row//+/_}.tgz" ran=1
  snapshot 60 "$tgz" results/runs/table2/$FAMILY/$row & snap=$!
  capped ${FAMILY}_rows.log 60 $row python -m experiments.table2 --stage train --families $FAMILY --rows $row --quiet \
    || ran=0
  kill $snap; wait $snap 2>/dev/null; rm -f "$OUT/$tgz.part"
  [ $ran = 1 ] || break
  for d in results/runs/table2/$FAMILY/$row/seed*; do echo "$d $(tail -n 1 $d/metrics.csv | cut -d, -f1-2)"; done
  tar_out "$tgz" results/runs/table2/$FAMILY/$row
done
ls -la $OUT
