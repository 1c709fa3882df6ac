#!/usr/bin/env bash
# Trains the default preset (point_nav from 10 cm biased demos) and evaluates it on the held-out
# fold: adapted (the method), and with no adaptation (--inner-steps 0, the control).
source "$(dirname "$0")/env.sh"
run=${RUN_DIR:-runs/quickstart}
python train.py --preset point_nav-biased --run-dir "$run" "$@"
python eval.py "$run" --episodes 200 | tail -n 1
python eval.py "$run" --episodes 200 --inner-steps 0 | tail -n 1
