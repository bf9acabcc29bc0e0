"""Shared by the Blender tests: run a scenario of scenarios.py in a fresh interpreter."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SCENARIOS = Path(__file__).with_name("scenarios.py")


def run_py(args, env=None, timeout=300, cwd=ROOT) -> subprocess.CompletedProcess:
    full_env = dict(os.environ, PYTHONDONTWRITEBYTECODE="1", **(env or {}))
    return subprocess.run([sys.executable, *map(str, args)], capture_output=True, text=True, env=full_env,
                          timeout=timeout, cwd=cwd)


def run_scenario(name: str, workdir: Path, *extra, env=None) -> str:
    res = run_py([SCENARIOS, name, workdir, *extra], env=env)
    out = res.stdout + res.stderr
    assert res.returncode == 0 and f"scenario {name}: ok" in res.stdout, out[-6000:]
    return res.stdout
