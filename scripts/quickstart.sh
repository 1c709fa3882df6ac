#!/usr/bin/env bash
# Trains the default preset (point_nav from 10 cm biased demos) and evaluates it on the held-out
# fold: adapted (the method), and with no adaptation (--inner-steps 0, the control).
source "$(dirname "$0")/env.sh"
run=${RUN_DIR:-runs/quickstart}
python train.py --preset point_nav-biased --run-dir "$run" "$@"
# the preset's 4 inner steps and 0, in one program: a JSON line each
python eval.py "$run" --episodes 200 --inner-steps 4 0 | tail -n 2
