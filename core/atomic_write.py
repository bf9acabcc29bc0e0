"""Writing a file all at once or not at all: the one place outputs are written.

:func:`atomic_output` opens ``<name>.part`` and renames it over ``<name>``
only when the writing block completes, so a failure or an interruption
never leaves half a file (the earlier content, if any, stays) and never
leaves the ``.part`` behind.  An ``OSError`` while writing (a read-only
folder, a full disk, a missing folder) becomes a one-line
:class:`TowerSkelError` naming the file.

This module imports nothing of TowerSkel but :mod:`.errors`, so every part
of the package (readers, exporters, reports, the command line) may use it.
"""

from __future__ import annotations

import os
from contextlib import contextmanager
from pathlib import Path

from .errors import TowerSkelError


#: Functions ``hook(path, part_path)`` called just before a finished ``.part`` is renamed over ``path``
#: (the output policy notes the new content as pending there, so a crash between the rename and its
#: record never makes the next run refuse the file as edited by hand).  A hook returning True has moved
#: the finished file itself (an output set kept aside until the whole set is written) and no rename follows.
before_replace_hooks: list = []


#: The longest file name most file systems take (bytes); ``os.pathconf`` says it where it can.
NAME_MAX = 255


def fit_name(name: str, limit: int, suffix: str = "") -> str:
    """``name + suffix`` when it is at most ``limit`` bytes long; else ``name`` cut to fit, then ``~`` and
    a hash of the whole name (two long names stay apart), then ``suffix``."""
    import hashlib

    if len(os.fsencode(name + suffix)) <= limit:
        return name + suffix
    tag = "~" + hashlib.sha1(os.fsencode(name)).hexdigest()[:10] + suffix
    head = os.fsencode(name)[: max(limit - len(os.fsencode(tag)), 1)].decode("utf-8", "ignore")  # whole characters
    return head + tag


def part_path(path: Path) -> Path:
    """``<name>.part`` beside ``path``; for a name so long that ``.part`` would pass the file system's limit,
    the name cut to fit (see :func:`fit_name`)."""
    try:
        limit = int(os.pathconf(path.parent if str(path.parent) else ".", "PC_NAME_MAX"))
    except (OSError, ValueError, AttributeError):
        limit = NAME_MAX
    return path.with_name(fit_name(path.name, limit, ".part"))


@contextmanager
def atomic_output(path, mode: str = "w", **open_kwargs):
    """Open ``<path>.part`` for writing (``open(..., mode, **open_kwargs)``); it becomes ``path`` when the block completes.

    Raises :class:`TowerSkelError` ``"<path>: cannot write: <reason>"`` when the
    file cannot be created, written or renamed; ``path`` then keeps its earlier
    content and no ``.part`` is left.  Any other exception from the block
    propagates unchanged, with the same clean-up.
    """
    path = Path(path)
    tmp = part_path(path)
    try:
        try:
            with open(tmp, mode, **open_kwargs) as fh:
                yield fh
            for hook in list(before_replace_hooks):
                if hook(path, tmp):  # the hook took the finished file (an output set moved in whole at its end)
                    break
            else:
                os.replace(tmp, path)
        except OSError as exc:
            raise TowerSkelError(f"cannot write: {_reason(exc, path)}", path) from None
    finally:
        try:
            tmp.unlink()
        except OSError:
            pass  # renamed (the usual case), never created, or its folder is gone


def _reason(exc: OSError, path: Path) -> str:
    """The OSError's reason; for a name too long, how long and what the limit is."""
    import errno

    if exc.errno == errno.ENAMETOOLONG:
        return name_too_long_text(path)
    return exc.strerror or str(exc)


def name_too_long_text(path) -> str:
    """Why the file system refuses ``path`` as too long: a name of it, or the whole path."""
    longest = max((len(os.fsencode(part)) for part in Path(path).parts), default=0)
    if longest > NAME_MAX:
        return (f"file name too long ({longest} bytes in one name, the file system allows {NAME_MAX}; "
                "give a shorter name or folder)")
    return f"path too long ({len(os.fsencode(os.fspath(path)))} bytes; give a shorter name or folder)"
