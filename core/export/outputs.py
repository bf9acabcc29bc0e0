"""Overwrite policy for output files: never lose a hand-edited file.

TowerSkel keeps a small manifest, ``.towerskel-outputs.json``, in every
folder it writes outputs to, with the SHA-256 of each file it wrote.  Before
writing, :meth:`OutputSet.check` refuses when a target file exists, unless

* it is listed in the manifest and still has the content TowerSkel wrote
  (an untouched output of an earlier run: re-running just replaces it), or
* the user passed ``--force`` (``force=True``).

So a DXF or text lattice edited by hand, or any file TowerSkel did not write,
is never overwritten without the user asking.  The check runs before any
work starts, so a refused run costs nothing.  An output is never written
over the input cloud, even with ``--force``.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

from ..atomic_write import atomic_output, before_replace_hooks  # (some modules import atomic_output from here)
from ..errors import TowerSkelError

MANIFEST = ".towerskel-outputs.json"
LOCK = ".towerskel-lock"


def file_digest(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _load(folder: Path) -> tuple[dict[str, str], dict[str, str]]:
    """(files, pending) of a folder's manifest: name -> SHA-256 of what TowerSkel wrote, and of what it
    was about to rename into place (see :meth:`OutputSet.prepare`)."""
    try:
        data = json.loads((folder / MANIFEST).read_text(encoding="utf-8"))
        files = {str(k): str(v) for k, v in data.get("files", {}).items()}
        pending = {str(k): str(v) for k, v in data.get("pending", {}).items()}
        return files, pending
    except (OSError, ValueError, AttributeError):
        return {}, {}


def _load_manifest(folder: Path) -> dict[str, str]:
    return _load(folder)[0]


def _save(folder: Path, files: dict, pending: dict) -> None:
    text = json.dumps({"note": "files written by towerskel and their SHA-256; "
                               "an unchanged file here may be replaced by a new run",
                       "files": dict(sorted(files.items())),
                       **({"pending": dict(sorted(pending.items()))} if pending else {})}, indent=1) + "\n"
    try:
        with atomic_output(folder / MANIFEST, "w", encoding="utf-8") as fh:
            fh.write(text)
    except TowerSkelError:
        pass  # the manifest is a convenience; without it, re-runs ask for --force


def written_by_towerskel(path: Path) -> bool:
    """True when ``path`` is an output TowerSkel wrote and nobody has changed since.

    A file whose content TowerSkel was renaming into place when it was stopped (``pending`` in the
    manifest) counts as written by it too: a crash at any instant never makes a run refuse its own file.
    """
    path = Path(path)
    files, pending = _load(path.parent)
    wants = {files.get(path.name), pending.get(path.name)} - {None, ""}
    return bool(wants) and path.is_file() and file_digest(path) in wants


class FolderLock:
    """An exclusive, non-blocking lock on an output folder (``.towerskel-lock``), held by one process.

    Re-entrant within the process (counted); released by :meth:`release`, and by the operating system
    when the process ends, however it ends.
    """

    _held: dict = {}  # resolved folder -> [file object, count]

    def __init__(self, folder: Path):
        self.folder = Path(folder).resolve()

    def acquire(self) -> None:
        held = FolderLock._held.get(self.folder)
        if held is not None:
            held[1] += 1
            return
        try:
            fh = open(self.folder / LOCK, "a+")
        except OSError:
            return  # a folder we cannot write a lock into will refuse the outputs themselves, with a reason
        try:
            _lock_file(fh)
        except OSError:
            fh.close()
            raise TowerSkelError("another towerskel run is writing its outputs into this folder; wait for it to "
                                 "finish or write to another folder (-o)", self.folder) from None
        FolderLock._held[self.folder] = [fh, 1]

    def release(self) -> None:
        held = FolderLock._held.get(self.folder)
        if held is None:
            return
        held[1] -= 1
        if held[1] <= 0:
            del FolderLock._held[self.folder]
            try:
                _unlock_file(held[0])
            finally:
                held[0].close()


def _lock_file(fh) -> None:
    try:
        import fcntl
    except ImportError:  # Windows
        import msvcrt

        fh.seek(0)
        msvcrt.locking(fh.fileno(), msvcrt.LK_NBLCK, 1)
        return
    fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)


def _unlock_file(fh) -> None:
    try:
        import fcntl
    except ImportError:
        import msvcrt

        fh.seek(0)
        msvcrt.locking(fh.fileno(), msvcrt.LK_UNLCK, 1)
        return
    fcntl.flock(fh.fileno(), fcntl.LOCK_UN)


class OutputSet:
    """The files one command is about to write."""

    def __init__(self, paths, force: bool = False, protect=()):
        self.paths = [Path(p) for p in paths]
        self.force = force
        self.protect = [Path(p).resolve() for p in protect if p]
        self._locks: list[FolderLock] = []
        self._hook = None

    def check(self) -> None:
        """Raise :class:`TowerSkelError` if writing would clobber something worth keeping (or the file system
        refuses the name)."""
        for p in self.paths:
            try:
                self._check_one(p)
            except OSError as exc:  # a name too long, a folder we may not look into, ...
                import errno

                from ..atomic_write import name_too_long_text

                why = name_too_long_text(p) if exc.errno == errno.ENAMETOOLONG else exc.strerror or str(exc)
                raise TowerSkelError(f"cannot write: {why}", p) from None

    def _check_one(self, p: Path) -> None:
        rp = p.resolve()
        if rp in self.protect:
            raise TowerSkelError("the output would overwrite the command's input (never done, even with --force); "
                                 "write it to another file or folder", p)
        if p.is_dir():
            raise TowerSkelError("an output file name is taken by a folder", p)
        if p.exists() and not self.force and not written_by_towerskel(p):
            raise TowerSkelError("exists and was not written by this tool or was edited since; "
                                 "refusing to overwrite it (use --force, or write to another file or folder)", p)

    def prepare(self) -> None:
        """Check, create the output folders and lock them for this process until :meth:`record` (or
        :meth:`release`): a second run writing into the same folder at the same time is refused, so the
        outputs of one run are one consistent set.  From here on, every file of the set that is written
        (atomically) is noted in the manifest as *pending* just before it is renamed into place."""
        self.check()
        for folder in {p.parent for p in self.paths}:
            blocker = next((q for q in (folder, *folder.parents) if q.exists()), None)
            if blocker is not None and not blocker.is_dir():
                raise TowerSkelError("cannot create the output folder: a file of that name is in the way", blocker)
            try:
                folder.mkdir(parents=True, exist_ok=True)
            except OSError as exc:
                raise TowerSkelError(f"cannot create the output folder: {exc.strerror or exc}", folder) from None
        if self._hook is None:
            try:
                for folder in sorted({p.parent for p in self.paths}):
                    lock = FolderLock(folder)
                    lock.acquire()
                    self._locks.append(lock)
            except TowerSkelError:
                self.release()
                raise
            self.check()  # again, now that no other run can write here
            names = {p.resolve() for p in self.paths}
            self._hook = lambda path, tmp: self._pending(path, tmp) if Path(path).resolve() in names else None
            before_replace_hooks.append(self._hook)

    def _pending(self, path, tmp) -> None:
        path = Path(path)
        files, pending = _load(path.parent)
        pending[path.name] = file_digest(Path(tmp))
        _save(path.parent, files, pending)

    def release(self) -> None:
        """Unlock the folders (``record`` does it; call it when the writing failed)."""
        if self._hook is not None and self._hook in before_replace_hooks:
            before_replace_hooks.remove(self._hook)
        self._hook = None
        while self._locks:
            self._locks.pop().release()

    def record(self, written=None) -> None:
        """Remember the content of the files just written (default: all that exist), then unlock."""
        written = [Path(p) for p in (written if written is not None else self.paths) if Path(p).is_file()]
        by_folder: dict[Path, list[Path]] = {}
        for p in written:
            by_folder.setdefault(p.parent, []).append(p)
        try:
            for folder, files in by_folder.items():
                manifest, pending = _load(folder)
                for p in files:
                    manifest[p.name] = file_digest(p)
                    pending.pop(p.name, None)
                _save(folder, manifest, pending)
        finally:
            self.release()
