#!/usr/bin/env bash
# Runs the whole test suite (slow end-to-end tests included) on the CPU.
source "$(dirname "$0")/env.sh"
export JAX_PLATFORMS=cpu
python -m pytest -q "$@"
