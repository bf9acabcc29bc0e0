"""Survey tools in real headless Blender: each scenario of survey_scenarios.py in a fresh process.

The scenarios register the add-on in the ``bpy`` module (5.0.1) and drive
the survey operators: load the surveyed CSV, place empties at the 3-D
cursor, solve (one blunder excluded), apply to cloud + lattices (float64
offsets, georeferenced PLY copy, edited state kept), import/export measured
CSVs, errors as one-line reports, calibrated bar.
"""

import subprocess
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
SCRIPT = HERE / "survey_scenarios.py"


def _has_bpy() -> bool:
    r = subprocess.run([sys.executable, "-c", "import bpy"], capture_output=True)
    return r.returncode == 0


@pytest.mark.parametrize("name", ["registered", "solve_apply", "import_and_errors", "bar"])
def test_survey_scenario(name, tmp_path):
    if not _has_bpy():
        pytest.fail("the bpy module is not installed in this interpreter (pip install bpy==5.0.1): "
                    "the Blender tests cannot run")
    r = subprocess.run([sys.executable, str(SCRIPT), name, str(tmp_path)], capture_output=True, text=True,
                       timeout=600)
    assert r.returncode == 0, f"scenario {name} failed:\n{r.stdout[-3000:]}\n{r.stderr[-6000:]}"
    assert f"survey scenario {name}: ok" in r.stdout
