"""JAX's persistent compilation cache, on by default in the command-line tools.

A second run of the same preset (same shapes, same code, same jax and card) reads its compiled
programs from disk instead of compiling them again.  The folder, first match wins:

1. ``$JAX_COMPILATION_CACHE_DIR``: jax's own setting, read by jax itself; left as it is;
2. ``$LEAFJAX_CACHE_DIR``; ``off`` (or ``0``, ``none``, ``false``, empty) turns the cache off;
3. ``$XDG_CACHE_HOME/leafjax/jax``, else ``~/.cache/leafjax/jax``.

Every compile is kept (no minimum compile time) unless ``$JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS``
says otherwise: a run makes hundreds of small compiles (each eager op's), which on a GPU add up to
seconds.  Deleting the folder is always safe.  See docs/speed.md.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Mapping
from pathlib import Path

import jax
from jax.experimental.compilation_cache import compilation_cache

ENV = "LEAFJAX_CACHE_DIR"
JAX_ENV = "JAX_COMPILATION_CACHE_DIR"
MIN_TIME_ENV = "JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS"
OFF = frozenset({"", "0", "off", "none", "false"})


def cache_dir(environ: Mapping[str, str] = os.environ) -> str | None:
    """The cache folder the environment asks for (see the module's docstring), None when off."""
    if environ.get(JAX_ENV):
        return environ[JAX_ENV]
    if ENV in environ:
        chosen = environ[ENV].strip()
        return None if chosen.lower() in OFF else str(Path(chosen).expanduser())
    base = environ.get("XDG_CACHE_HOME") or str(Path(environ.get("HOME", "~")).expanduser() / ".cache")
    return str(Path(base) / "leafjax" / "jax")


def enable(environ: Mapping[str, str] = os.environ) -> str | None:
    """Turns the persistent cache on in this process (before its first compile, ideally); the folder or None."""
    folder = cache_dir(environ)
    if folder is None:
        return None
    if not environ.get(JAX_ENV):
        jax.config.update("jax_compilation_cache_dir", folder)
        # jax decides once, at its first compile, whether a cache is in use: a compile made before
        # this call (an import's) found no folder
        compilation_cache.reset_cache()
    if MIN_TIME_ENV not in environ:
        jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
    return folder


def started_as_module(package: str, argv: list[str] | None = None) -> bool:
    """Whether this interpreter was started as ``python -m <package>.<module>`` (``sys.orig_argv``)."""
    argv = sys.orig_argv if argv is None else argv
    return any(a == "-m" and b.startswith(f"{package}.") for a, b in zip(argv, argv[1:]))
