"""Maps family names to constructors; an unknown name fails listing the valid ones.

A family from your own module is usable by name once registered (``leafjax.register_family``), or
by its import path ``module:Class`` (``train.py --data.family mymodule:MyFamily``), imported on
demand: a run's config.json keeps that string, so ``eval.py`` imports it again.
"""

from __future__ import annotations

import argparse
import functools
import importlib
from collections.abc import Callable

from tasks.base import TaskFamily
from tasks.gripper import Door, Mixed, Pick
from tasks.point_nav import PointNav
from tasks.reacher import Reacher

# name -> (constructor, one-line description)
FAMILIES: dict[str, tuple[Callable[[], TaskFamily], str]] = {
    "point_nav": (PointNav, "point mass; reach the goal of two targets in a 40x40 cm box (50 steps)"),
    "door": (Door, "gripper before 3 hinged doors; open the goal door's handle >= 20 cm (100 steps)"),
    "pick": (Pick, "gripper and 3 boxes on a table; lift the goal box 10 cm, held, to within 2 cm (100 steps)"),
    "mixed": (Mixed, "3 doors and 3 boxes in one scene; open the goal door or lift the goal box (100 steps)"),
    "reacher": (Reacher, "2-link planar arm; put the fingertip on the goal of two targets within reach (50 steps)"),
}


class UnknownName(ValueError):
    """A name that is not in a registry; the message lists the valid names."""


def check_name(kind: str, name: str, valid) -> None:
    if name not in valid:
        raise UnknownName(f"unknown {kind} {name!r}; valid: {', '.join(sorted(valid))}")


def register_family(name: str, family: Callable[..., TaskFamily], description: str = "") -> None:
    """Makes ``family`` (a TaskFamily subclass, or any callable returning one) the family called ``name``
    in this process: ``make(name)``, ``--data.family name`` and the catalogue then know it."""
    if not name or ":" in name:
        raise UnknownName(f"task family name {name!r}: must be non-empty and without ':' (that marks module:Class)")
    if not callable(family):
        raise UnknownName(f"task family {name!r}: {family!r} is not a class or constructor")
    doc = (getattr(family, "__doc__", None) or "").strip()
    FAMILIES[name] = (family, description or (doc.splitlines()[0] if doc else f"registered: {family!r}"))
    make.cache_clear()  # a name registered anew must not give the family it named before


def import_family(path: str) -> Callable[..., TaskFamily]:
    """The constructor at ``module:attribute`` (``mypackage.tasks:MyFamily``), imported now."""
    module, _, attribute = path.partition(":")
    if not module or not attribute:
        raise UnknownName(f"task family {path!r}: an import path is module:Class")
    try:
        found = getattr(importlib.import_module(module), attribute)
    except ImportError as e:
        raise UnknownName(f"task family {path!r}: cannot import module {module!r} ({e}; is it on PYTHONPATH?)") from None
    except AttributeError:
        raise UnknownName(f"task family {path!r}: module {module!r} has no {attribute!r}") from None
    if not callable(found):
        raise UnknownName(f"task family {path!r}: {attribute!r} is not a class or constructor")
    return found


def constructor(name: str) -> Callable[..., TaskFamily]:
    """The constructor of a registered family, or of the one at import path ``module:Class``."""
    if name in FAMILIES:
        return FAMILIES[name][0]
    if ":" in name:
        return import_family(name)
    raise UnknownName(f"unknown task family {name!r}; valid: {', '.join(sorted(FAMILIES))}, or an import path module:Class")


@functools.cache
def make(name: str, **options) -> TaskFamily:
    """The (cached, immutable) family called ``name`` (registered, or ``module:Class``); ``options`` go to
    its constructor (the gripper families take a ``config`` or fields of it, e.g. ``door_progress_cap``)."""
    family = constructor(name)(**options)
    if not isinstance(family, TaskFamily):
        raise UnknownName(f"task family {name!r}: made a {type(family).__name__}, not a tasks.base.TaskFamily")
    return family


def family_arg(name: str) -> str:
    """An argparse ``type`` for a family name or import path: a bad one exits 2 saying why."""
    try:
        constructor(name)
    except UnknownName as e:
        raise argparse.ArgumentTypeError(str(e)) from None
    return name
