# One lent-GPU call of Table 2's training, run with carry [".gpu/site.tar.xz"] and the family's dataset,
# ".gpu/NAME.tar.xz" (packed by scripts/device_pack.sh; without it the call records the dataset, 60-120 s),
# after `bash scripts/device_slim.sh checkpoints/table2/pick/meta-imitation` here, so that they fit 64 MiB:
#   BUDGET=560 FAMILY=door ROWS="leaf-metric+kl" bash scripts/device_table2.sh
# Each row resumes its run dirs under results/runs (a warm machine keeps them) or starts fresh, trains
# within what is left of BUDGET seconds, and its run dirs come back as $OUT/FAMILY_ROW.tgz (16 MiB a
# file), written every minute of the training too (`snapshot`), so that a call killed at its limit still
# brings back its last minute's checkpoints.  COPY="meta-imitation" first copies those rows' shipped
# checkpoints/ under results/runs (the theta source of pick's LeaF rows; or a row to resume from its
# shipped state, or from checkpoints/unfinished/table2/, where a row not yet trained to its end is kept);
# COPY="SRC=ROW" starts ROW from row SRC's shipped state (a row that trains SRC's config on for longer).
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
