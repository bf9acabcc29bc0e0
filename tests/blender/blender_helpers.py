"""Shared by the Blender tests: run a scenario in a fresh interpreter and read its JSON result.

A scenario module (``scenarios.py``, ``survey_scenarios.py``) ends with
``run_scenario_main(globals())``: ``python MODULE NAME WORKDIR [ARGS...]``
calls ``scenario_NAME(WORKDIR)``, whose asserts are the test, and on success
writes ``{"scenario": NAME, "ok": true, **returned}`` to the file named by
the environment variable :data:`RESULT_ENV`.  :func:`run_scenario` starts that
process, checks the exit status and returns the result as a dict for the
test to assert on (no parsing of printed lines).

Every process started here sees an empty Blender user folder
(``BLENDER_USER_RESOURCES``) unless the test passes its own, so an extension
installed in the developer's Blender never stands in for this checkout.  The
add-on is found with ``scripts/find_addon.py``, the rule the scripts use.
"""

from __future__ import annotations

import atexit
import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
HERE = Path(__file__).resolve().parent
SCENARIOS = HERE / "scenarios.py"
SURVEY_SCENARIOS = HERE / "survey_scenarios.py"
VERSION_SCENARIOS = HERE / "version_scenarios.py"
RESULT_ENV = "TOWERSKEL_SCENARIO_RESULT"

if str(ROOT / "scripts") not in sys.path:
    sys.path.append(str(ROOT / "scripts"))
if str(ROOT / "tests") not in sys.path:  # the test helpers the scenarios share with the other tests
    sys.path.append(str(ROOT / "tests"))

from find_addon import find_towerskel  # noqa: E402,F401  (the scenarios import it from here)

_EMPTY_USER: list[str] = []


def _empty_user_folder() -> str:
    """An empty Blender user folder for this test process, removed at exit."""
    if not _EMPTY_USER:
        folder = tempfile.mkdtemp(prefix="towerskel-blender-user-")
        atexit.register(shutil.rmtree, folder, True)
        _EMPTY_USER.append(folder)
    return _EMPTY_USER[0]


def run_py(args, env=None, timeout=300, cwd=ROOT, python=None) -> subprocess.CompletedProcess:
    """``python ARGS`` (default: this interpreter) with an empty Blender user folder unless ``env`` names one."""
    full_env = dict(os.environ, PYTHONDONTWRITEBYTECODE="1", BLENDER_USER_RESOURCES=_empty_user_folder())
    full_env.update(env or {})
    return subprocess.run([str(python or sys.executable), *map(str, args)], capture_output=True, text=True,
                          env=full_env, timeout=timeout, cwd=cwd)


def run_scenario(name: str, workdir: Path, *extra, env=None, script: Path = SCENARIOS, timeout=300,
                 python=None) -> dict:
    """Run ``scenario_<name>`` of ``script`` in a fresh process (of ``python``); its JSON result (``ok`` is true)."""
    result = Path(workdir) / f"{name}_result.json"
    result.unlink(missing_ok=True)
    res = run_py([script, name, workdir, *extra], env={**(env or {}), RESULT_ENV: str(result)}, timeout=timeout,
                 python=python)
    out = res.stdout + res.stderr
    if res.returncode != 0 and "No module named 'bpy'" in out:
        raise AssertionError("the bpy module is not installed in this interpreter (pip install bpy==5.0.1): "
                             "the Blender tests cannot run")
    assert res.returncode == 0, out[-6000:]
    assert result.is_file(), f"scenario {name} exited 0 but wrote no result\n{out[-6000:]}"
    data = json.loads(result.read_text())
    assert data["scenario"] == name and data["ok"] is True, data
    return data


def run_scenario_main(namespace: dict) -> None:
    """The ``__main__`` of a scenario module: run the scenario named in argv, write its result."""
    name, workdir = sys.argv[1], Path(sys.argv[2])
    returned = namespace[f"scenario_{name}"](workdir) or {}
    data = {"scenario": name, "ok": True, **returned}
    path = os.environ.get(RESULT_ENV)
    if path:
        Path(path).write_text(json.dumps(data, indent=1))
    print(f"scenario {name}: ok")
