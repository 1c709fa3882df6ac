"""Progress bars with an ETA for the long commands, and the one switch (``--quiet``) that hides them.

The bars go to stderr, so a command's stdout (eval.py's JSON line) is unchanged.  Work that is one
big jitted call is cut into equal chunks (:func:`map_chunks`) so that a bar can move: one compile
serves every chunk, and the first chunk's time (which includes the compile) is the only slow one.
"""

from __future__ import annotations

from collections.abc import Callable

import jax
import numpy as np
from tqdm import tqdm

_state = {"quiet": False}


def set_quiet(quiet: bool) -> None:
    """Hides (or shows again) every bar made by :func:`bar` in this process."""
    _state["quiet"] = bool(quiet)


def is_quiet() -> bool:
    return _state["quiet"]


def bar(iterable=None, **kw) -> tqdm:
    """A tqdm bar (on stderr), hidden under ``--quiet``."""
    kw["disable"] = kw.get("disable", False) or _state["quiet"]
    return tqdm(iterable, dynamic_ncols=True, **kw)


def chunks(n: int, size: int) -> list[np.ndarray]:
    """``range(n)`` in pieces of exactly ``min(size, n)`` indices; the last is padded with ``n - 1``."""
    size = max(1, min(size, n))
    return [np.minimum(np.arange(start, start + size), n - 1) for start in range(0, n, size)]


def map_chunks(fn: Callable, n: int, size: int, desc: str, unit: str = "it"):
    """``fn(idx) -> pytree`` with leading axis ``len(idx)``, over ``range(n)`` in chunks, under a bar.

    Returns the pytree for all ``n`` indices (leading axis ``n``), as numpy arrays.
    """
    parts = []
    with bar(total=n, desc=desc, unit=unit) as b:
        for idx in chunks(n, size):
            valid = min(len(idx), n - int(idx[0]))
            out = jax.device_get(fn(idx))
            parts.append(jax.tree.map(lambda x, v=valid: np.asarray(x)[:v], out))
            b.update(valid)
    return jax.tree.map(lambda *xs: np.concatenate(xs), *parts)
