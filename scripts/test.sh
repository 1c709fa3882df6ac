#!/usr/bin/env bash
# Runs the whole test suite (slow end-to-end tests included) on the CPU.
source "$(dirname "$0")/env.sh"
export JAX_PLATFORMS=cpu
# The CLI tests start fresh processes on the same tiny preset: a persistent compilation cache
# lets later ones reuse the first one's compiles.
export JAX_COMPILATION_CACHE_DIR=${JAX_COMPILATION_CACHE_DIR:-$PWD/.cache/jax}
export JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS=1
# Two worker processes by default (CI's 2 cores; each XLA compile runs on one core), a test file
# per worker at a time so that its module fixtures are built once; LEAFJAX_TEST_WORKERS=0 runs in
# this process alone.
python -m pytest -q -n "${LEAFJAX_TEST_WORKERS:-2}" --dist loadfile "$@"
