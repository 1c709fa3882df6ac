"""Task families (MJX scenes behind a Brax env API) and their registry."""

import contextlib
import sys

# mujoco.mjx prints "Failed to import warp" to stdout when its optional Warp backend is absent (we
# use the JAX one); eval.py's stdout is its JSON lines, so that goes to stderr, before anything
# below (or brax) imports mjx.
with contextlib.redirect_stdout(sys.stderr):
    from mujoco import mjx  # noqa: F401

from tasks.registry import FAMILIES, make  # noqa: E402

__all__ = ["FAMILIES", "make"]
