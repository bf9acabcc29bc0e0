"""Large arrays handed from the comparison's second process to the first as files, not through the pipe.

The later survey's job runs in a second process (``compare --workers 2``,
:func:`.compare._load_both`) and comes back pickled through a pipe: its cloud
(6.2 M points: 149 MB of float64) and each point's voxel went through
``pickle.dumps`` in the child, the pipe, and ``pickle.loads`` in the parent
-- three copies, about 1 s of CPU between the two processes and 3 s of wall
time on a busy machine for a 6.2 M-point cloud.  Here the child writes each
such array once into a file of a folder the parent made (in memory where the
system has ``/dev/shm``), and what goes through the pipe is the file's name:
unpickling maps the file back (a private copy-on-write mapping: the same
bytes, writable, nothing copied until written) and removes its name.  The
arrays are the same bytes, so the comparison is the same.

A file that cannot be written (a full disk) leaves its array in the pickle,
as before.
"""

from __future__ import annotations

import itertools
import mmap
import os
import shutil
import tempfile

import numpy as np

#: arrays of at least this many bytes are handed over as files (smaller ones stay in the pickle)
MIN_BYTES = 1 << 20
#: where the folder is made when the system has it (memory, not disk)
MEMORY_DIR = "/dev/shm"

_numbers = itertools.count()


def make_folder() -> str:
    """A new folder for the second process's files: in :data:`MEMORY_DIR` when it is a writable folder, else the
    system's temporary folder.  The caller removes it (:func:`remove_folder`) once the process is done."""
    base = MEMORY_DIR if os.path.isdir(MEMORY_DIR) and os.access(MEMORY_DIR, os.W_OK) else None
    try:
        return tempfile.mkdtemp(prefix="towerskel-handover-", dir=base)
    except OSError:
        return tempfile.mkdtemp(prefix="towerskel-handover-")


def remove_folder(folder: str | None) -> None:
    if folder:
        shutil.rmtree(folder, ignore_errors=True)


class HandedOver:
    """An array written to a file of the hand-over folder; it pickles as the file's name and unpickles as the
    array (:func:`take_back`)."""

    def __init__(self, path: str, dtype: str, shape: tuple):
        self.path, self.dtype, self.shape = path, dtype, shape

    def __reduce__(self):
        return take_back, (self.path, self.dtype, self.shape)


def hand_over(a, folder: str | None):
    """``a`` as a :class:`HandedOver` file of ``folder`` when it is an array of :data:`MIN_BYTES` or more (else
    ``a`` itself, also when the file cannot be written)."""
    if folder is None or not isinstance(a, np.ndarray) or a.nbytes < MIN_BYTES or a.dtype.hasobject:
        return a
    path = os.path.join(folder, f"{os.getpid()}-{next(_numbers)}.bin")
    try:
        np.ascontiguousarray(a).tofile(path)
    except OSError:
        try:
            os.unlink(path)
        except OSError:
            pass
        return a
    return HandedOver(path, a.dtype.str, tuple(a.shape))


def take_back(path: str, dtype: str, shape: tuple) -> np.ndarray:
    """The array handed over in ``path`` (mapped copy-on-write: writable, the file's name removed)."""
    try:
        with open(path, "rb") as fh:
            mm = mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_COPY)
    finally:
        try:
            os.unlink(path)
        except OSError:
            pass
    return np.frombuffer(mm, dtype=np.dtype(dtype)).reshape(shape)
