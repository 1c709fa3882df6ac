"""Maps family names to constructors; an unknown name fails listing the valid ones."""

from __future__ import annotations

import functools
from collections.abc import Callable

from tasks.base import TaskFamily


def _point_nav() -> TaskFamily:
    from tasks.point_nav import PointNav

    return PointNav()


def _reacher() -> TaskFamily:
    from tasks.reacher import Reacher

    return Reacher()


def _door(**options) -> TaskFamily:
    from tasks.gripper import Door

    return Door(**options)


def _pick(**options) -> TaskFamily:
    from tasks.gripper import Pick

    return Pick(**options)


def _mixed(**options) -> TaskFamily:
    from tasks.gripper import Mixed

    return Mixed(**options)


# name -> (constructor, one-line description)
FAMILIES: dict[str, tuple[Callable[[], TaskFamily], str]] = {
    "point_nav": (_point_nav, "point mass; reach the goal of two targets in a 40x40 cm box (50 steps)"),
    "door": (_door, "gripper before 3 hinged doors; open the goal door's handle >= 20 cm (100 steps)"),
    "pick": (_pick, "gripper and 3 boxes on a table; lift the goal box 10 cm, held, to within 2 cm (100 steps)"),
    "mixed": (_mixed, "3 doors and 3 boxes in one scene; open the goal door or lift the goal box (100 steps)"),
    "reacher": (_reacher, "2-link planar arm; put the fingertip on the goal of two targets within reach (50 steps)"),
}


class UnknownName(ValueError):
    """A name that is not in a registry; the message lists the valid names."""


def check_name(kind: str, name: str, valid) -> None:
    if name not in valid:
        raise UnknownName(f"unknown {kind} {name!r}; valid: {', '.join(sorted(valid))}")


@functools.cache
def make(name: str, **options) -> TaskFamily:
    """The (cached, immutable) family called ``name``; ``options`` go to its constructor (the gripper
    families take a ``config`` or fields of it, e.g. ``door_progress_cap``)."""
    check_name("task family", name, FAMILIES)
    return FAMILIES[name][0](**options)


def family_arg(name: str) -> str:
    """An argparse ``type`` for a family name: a bad one exits 2 listing the valid names."""
    import argparse

    try:
        check_name("task family", name, FAMILIES)
    except UnknownName as e:
        raise argparse.ArgumentTypeError(str(e)) from None
    return name
