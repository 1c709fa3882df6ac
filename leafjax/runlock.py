"""A run directory in use is locked: ``DIR/train.lock`` holds the pid of the process training into it.

The lock is an ``fcntl.flock`` on that file, kept for the run's duration.  The kernel drops a
flock when its process ends, however it ends, so a lock file whose flock can be taken belongs to
a process that is gone (killed, say): it is taken over, with a warning.  A second training of a
directory in use fails with :class:`RunDirLocked`, bad input that names the holder's pid.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import sys
from collections.abc import Iterator
from pathlib import Path

from leafjax.errors import RunDirError

LOCK_FILE = "train.lock"


class RunDirLocked(RunDirError):
    """The run directory is being trained into by another process."""


def lock_path(run_dir) -> Path:
    return Path(run_dir) / LOCK_FILE


def _read_pid(fd: int) -> int | None:
    """The pid written in an open lock file, or None (empty or unreadable: its writer died writing it)."""
    text = os.pread(fd, 64, 0).decode(errors="replace").strip()
    return int(text) if text.isdigit() else None


def _holder_message(path: Path, fd: int) -> str:
    pid = _read_pid(fd)
    who = f"process {pid}" if pid is not None else "another process"
    return f"{path.parent} is in use: {who} is training into it (lock {path}); wait for it to end or use another --run-dir"


def _same_file(fd: int, path: Path) -> bool:
    """Whether ``path`` still names the file open as ``fd`` (a holder ending unlinks it)."""
    try:
        return os.stat(path).st_ino == os.fstat(fd).st_ino
    except FileNotFoundError:
        return False


def acquire(run_dir) -> int:
    """Locks ``run_dir`` (created if need be) for this process; returns the lock file's descriptor.

    Raises :class:`RunDirLocked` naming the holder's pid when another process holds it; a lock
    left by a process that is gone is taken over with a warning on stderr.
    """
    path = lock_path(run_dir)
    path.parent.mkdir(parents=True, exist_ok=True)
    while True:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            message = _holder_message(path, fd)
            os.close(fd)
            raise RunDirLocked(message) from None
        if _same_file(fd, path):
            break
        os.close(fd)  # locked a file its holder unlinked on release: lock the one the path names now
    stale = _read_pid(fd)
    if stale is not None and stale != os.getpid():
        print(f"warning: {path}: taking over the lock of process {stale}, which is gone", file=sys.stderr)
    os.ftruncate(fd, 0)
    os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
    return fd


def release(run_dir, fd: int) -> None:
    """Removes the lock file (while still holding it, so no other process holds that file) and unlocks."""
    with contextlib.suppress(FileNotFoundError):
        lock_path(run_dir).unlink()
    os.close(fd)


@contextlib.contextmanager
def locked(run_dirs) -> Iterator[None]:
    """Holds the lock of every directory in ``run_dirs`` for the block, releasing them however it ends."""
    with contextlib.ExitStack() as stack:
        for d in run_dirs:
            fd = acquire(d)
            stack.callback(release, d, fd)
        yield
