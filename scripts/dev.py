#!/usr/bin/env python3
"""One-command set-up and run, for a fresh machine with Python 3.11 and pip.

    python3 scripts/dev.py demo      # build .venv if needed, run the main job on the default tower
    python3 scripts/dev.py test      # build .venv if needed, run the whole test suite
    python3 scripts/dev.py test-matrix   # the Blender version tests on every tested Blender version
    python3 scripts/dev.py setup     # only build / refresh .venv

The virtual environment lives in ``.venv`` at the repository root.  It is
(re)installed from ``requirements.txt`` whenever that file or pyproject.toml
changes; otherwise these commands start at once.  Extra arguments after
``test`` go to pytest, after ``demo`` to the batch script.

``test`` runs the Blender version tests on one version of every Blender range
the archives claim, a different one each day (every range in every run, every
version within three days; see tests/blender/blender_versions.py);
``test-matrix`` runs them on all of them (each version's bpy environment is
built once into the system's temporary folder and kept).
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
VENV = ROOT / ".venv"
STAMP = VENV / ".towerskel-installed"
BIN = VENV / ("Scripts" if os.name == "nt" else "bin")
PY = BIN / ("python.exe" if os.name == "nt" else "python")


def _find_python311() -> str:
    if sys.version_info[:2] == (3, 11):
        return sys.executable
    for name in ("python3.11", "python3", "python"):
        exe = shutil.which(name)
        if exe:
            out = subprocess.run([exe, "-c", "import sys; print(sys.version_info[:2] == (3, 11))"],
                                 capture_output=True, text=True)
            if out.stdout.strip() == "True":
                return exe
    sys.exit("error: TowerSkel needs Python 3.11 (the bpy 5.0.1 module is built for it); none found on PATH")


def _fingerprint() -> str:
    h = hashlib.sha256()
    for name in ("requirements.txt", "pyproject.toml", "setup.py"):
        h.update((ROOT / name).read_bytes())
    return h.hexdigest()


def ensure_venv() -> None:
    want = _fingerprint()
    if PY.exists() and STAMP.exists() and STAMP.read_text().strip() == want:
        return
    if not PY.exists():
        print(f"[setup] creating {VENV}", flush=True)
        subprocess.run([_find_python311(), "-m", "venv", str(VENV)], check=True)
    print("[setup] installing requirements (first run takes about a minute)", flush=True)
    pip = [str(PY), "-m", "pip", "install", "--disable-pip-version-check", "-q"]
    subprocess.run(pip + ["-r", str(ROOT / "requirements.txt")], check=True)
    subprocess.run(pip + ["--no-deps", "-e", str(ROOT)], check=True)
    STAMP.write_text(want + "\n")


def main(argv: list[str]) -> int:
    if not argv or argv[0] in ("-h", "--help", "help"):
        print(__doc__)
        return 0
    cmd, rest = argv[0], argv[1:]
    if cmd not in ("demo", "test", "test-matrix", "setup"):
        print(f"error: unknown command {cmd!r}; use demo, test, test-matrix or setup", file=sys.stderr)
        return 2
    ensure_venv()
    if cmd == "setup":
        return 0
    env = dict(os.environ, PYTHONDONTWRITEBYTECODE="1")
    if cmd == "test":
        args = rest or ["-n", "2", "tests"]
        return subprocess.run([str(PY), "-m", "pytest", *args], cwd=ROOT, env=env).returncode
    if cmd == "test-matrix":
        args = rest or ["-n", "2", "tests/blender/test_blender_versions.py"]
        env["TOWERSKEL_BLENDER_VERSIONS"] = "all"
        return subprocess.run([str(PY), "-m", "pytest", *args], cwd=ROOT, env=env).returncode
    return subprocess.run([str(PY), str(ROOT / "scripts" / "batch.py"), "--default-tower", *rest],
                          cwd=ROOT, env=env).returncode


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
