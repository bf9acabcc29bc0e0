"""Real Blender versions for the tests: one throwaway virtualenv per ``bpy`` module, with Blender's numpy.

Each Blender release ships its own Python and numpy; the extension's wheels
must work with exactly those.  :data:`BLENDERS` lists the ``bpy`` modules the
tests run (each the Blender of that version as a Python module, from PyPI)
with the Python they are built for and the numpy that Blender version
bundles.  :func:`ensure_env` makes, once, a virtualenv holding only that
``bpy`` and that numpy (none of the project's libraries, so a wheel missing
from an archive cannot hide behind the developer's packages) under
:data:`CACHE`, a folder the tests create and keep between runs (about 1 GB
per version; delete it to start over).  Concurrent test processes wait for
each other on a lock file, so every environment is built once.

A test run takes :func:`selected_blenders`: by default one version of every
range, a different one each day (every range in every run, every version
within three days; a fresh machine builds three environments, not eight),
or the whole matrix with ``TOWERSKEL_BLENDER_VERSIONS=all`` (``python3
scripts/dev.py test-matrix``).

:func:`built_archives` builds the linux-x64 archives of every range once per
state of the shipped sources (a hash names the folder), under the same lock
discipline, so the extension tests and the version tests share one build.
"""

from __future__ import annotations

import fcntl
import hashlib
import importlib.util
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
CACHE = Path(tempfile.gettempdir()) / "towerskel-blender-versions"


@dataclass(frozen=True)
class Blender:
    """One Blender release as the ``bpy`` module: its Python and the numpy Blender bundles."""

    bpy: str
    python: str
    numpy: str

    @property
    def version(self) -> tuple[int, int, int]:
        return tuple(int(x) for x in self.bpy.split("."))


#: The Blender versions tested, with the numpy each bundles: 4.2 and 4.3 ship numpy 1.24.3, 4.4 to 5.0
#: numpy 1.26.4 (their bpy modules ask for numpy >= 1.26, < 2), 5.1 to 5.3 Python 3.13 with numpy 2.2
#: (their bpy modules ask for numpy >= 2.2, < 3).  The newest patch release of each line.
BLENDERS = (
    Blender("4.2.23", "3.11", "1.24.3"),
    Blender("4.3.0", "3.11", "1.24.3"),
    Blender("4.4.0", "3.11", "1.26.4"),
    Blender("4.5.17", "3.11", "1.26.4"),
    Blender("5.0.1", "3.11", "1.26.4"),
    Blender("5.1.2", "3.13", "2.2.6"),
    Blender("5.2.4", "3.13", "2.2.6"),
    Blender("5.3.1", "3.13", "2.2.6"),
)


#: Which versions a test run takes: "rotate" (the default: one version of every range, a different one each
#: day, so every range is tested in every run and every version within a few days), "all" (the whole matrix:
#: ``python3 scripts/dev.py test-matrix``), or a comma-separated list of bpy versions.
SELECT_ENV = "TOWERSKEL_BLENDER_VERSIONS"


def selected_blenders(choice: str | None = None, day: int | None = None, build=None) -> tuple:
    """The versions of :data:`BLENDERS` this run tests (see :data:`SELECT_ENV`); ``day``: the rotation's day
    number (default today's ordinal)."""
    import datetime

    choice = (choice if choice is not None else os.environ.get(SELECT_ENV, "rotate")).strip().lower()
    if choice in ("all", "full"):
        return BLENDERS
    if choice not in ("", "rotate"):
        want = [v.strip() for v in choice.split(",") if v.strip()]
        unknown = [v for v in want if v not in {b.bpy for b in BLENDERS}]
        if unknown:
            raise ValueError(f"{SELECT_ENV}: unknown Blender version(s) {', '.join(unknown)}; tested ones: "
                             f"{', '.join(b.bpy for b in BLENDERS)}")
        return tuple(b for b in BLENDERS if b.bpy in want)
    build = build or build_module()
    day = datetime.date.today().toordinal() if day is None else day
    out = []
    for wset in build.WHEEL_SETS:
        mine = [b for b in BLENDERS if wheel_set_for(b, build) is wset]
        if mine:
            out.append(mine[day % len(mine)])
    return tuple(out)


def build_module():
    """``scripts/build_extension.py`` as a module (its wheel sets and names)."""
    spec = importlib.util.spec_from_file_location("build_extension", ROOT / "scripts" / "build_extension.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules.setdefault("build_extension", mod)
    spec.loader.exec_module(mod)
    return mod


def _version(text: str) -> tuple[int, ...]:
    return tuple(int(x) for x in text.split("."))


def wheel_set_for(blender: Blender, build=None):
    """The build's wheel set whose Blender range holds ``blender`` (None: no archive claims it)."""
    build = build or build_module()
    for wset in build.WHEEL_SETS:
        if _version(wset.blender_min) <= blender.version < _version(wset.blender_max):
            return wset
    return None


@contextmanager
def locked(name: str):
    """An exclusive lock ``CACHE/<name>.lock`` shared by every test process."""
    CACHE.mkdir(parents=True, exist_ok=True)
    with open(CACHE / f"{name}.lock", "w") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


def find_python(version: str) -> str | None:
    """A Python ``version`` ("3.13") interpreter on this machine: on PATH, else one pyenv installed."""
    candidates = [shutil.which(f"python{version}")]
    if sys.version_info[:2] == tuple(map(int, version.split("."))):
        candidates.insert(0, sys.executable)
    pyenv_root = Path(os.environ.get("PYENV_ROOT", Path.home() / ".pyenv"))
    candidates += sorted(str(p) for p in pyenv_root.glob(f"versions/{version}*/bin/python{version}"))
    for exe in filter(None, candidates):
        res = subprocess.run([exe, "-c", "import sys, venv; print('%d.%d' % sys.version_info[:2])"],
                             capture_output=True, text=True)
        if res.returncode == 0 and res.stdout.strip() == version:
            return exe
    return None


def env_python(blender: Blender) -> Path:
    return CACHE / f"bpy-{blender.bpy}" / "bin" / "python"


def ensure_env(blender: Blender) -> Path:
    """The interpreter of a virtualenv with ``bpy==blender.bpy`` and ``numpy==blender.numpy`` only."""
    folder = CACHE / f"bpy-{blender.bpy}"
    stamp = folder / ".towerskel-env.json"
    want = {"bpy": blender.bpy, "numpy": blender.numpy}
    with locked(folder.name):
        if stamp.is_file() and json.loads(stamp.read_text()) == want:
            return env_python(blender)
        base = find_python(blender.python)
        if base is None:
            raise LookupError(f"no Python {blender.python} on this machine for bpy {blender.bpy}")
        shutil.rmtree(folder, ignore_errors=True)
        subprocess.run([base, "-m", "venv", str(folder)], check=True)
        # --no-compile: byte-compiling bpy's thousands of scripts would triple the time
        res = subprocess.run([str(env_python(blender)), "-m", "pip", "install", "-q", "--disable-pip-version-check",
                              "--no-compile", f"bpy=={blender.bpy}", f"numpy=={blender.numpy}"],
                             capture_output=True, text=True)
        if res.returncode != 0:
            raise RuntimeError(f"pip install bpy=={blender.bpy} numpy=={blender.numpy} failed:\n{res.stderr[-3000:]}")
        stamp.write_text(json.dumps(want))
    return env_python(blender)


def _sources_hash() -> str:
    """Hash of everything that goes into an archive (sources, manifest, build script)."""
    h = hashlib.sha256()
    files = [ROOT / "scripts" / "build_extension.py", ROOT / "blender_manifest.toml", ROOT / "__init__.py",
             ROOT / "LICENSE"]
    for package in ("core", "towerskel_addon"):
        files += sorted(p for p in (ROOT / package).rglob("*") if p.is_file() and "__pycache__" not in p.parts
                        and p.suffix != ".pyc")
    for p in files:
        h.update(p.relative_to(ROOT).as_posix().encode())
        h.update(p.read_bytes())
    return h.hexdigest()[:16]


def built_archives() -> dict[str, Path]:
    """Wheel-set name -> the linux-x64 archive for it, built once for the current sources."""
    build = build_module()
    digest = _sources_hash()
    out = CACHE / f"archives-{digest}"
    info = out / "build-info.json"
    with locked("archives"):
        if not info.is_file():
            # builds of earlier sources: removed when unused for half an hour (a test process that
            # still uses one touched it when it took it)
            for old in CACHE.glob("archives-*"):
                if time.time() - old.stat().st_mtime > 1800:
                    shutil.rmtree(old, ignore_errors=True)
            res = subprocess.run([sys.executable, str(ROOT / "scripts" / "build_extension.py"), "--platform",
                                  "linux-x64", "--output-dir", str(out)], capture_output=True, text=True,
                                 env=dict(os.environ, PYTHONDONTWRITEBYTECODE="1"), cwd=ROOT)
            if res.returncode != 0:
                shutil.rmtree(out, ignore_errors=True)
                raise RuntimeError("scripts/build_extension.py failed:\n" + (res.stdout + res.stderr)[-4000:])
        os.utime(out)  # in use
    made = json.loads(info.read_text())
    found = {}
    for entry in made["sets"]:
        assert entry["ok"] and len(entry["archives"]) == 1, entry
        found[entry["blender"]] = out / entry["archives"][0]
    assert set(found) == {w.name for w in build.WHEEL_SETS}, found
    return found
