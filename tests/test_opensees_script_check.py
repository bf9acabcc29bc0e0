"""The written OpenSees script checks each case as `towerskel analyse` does before it prints figures.

It printed the reactions and 'mean top displacement' of whatever the solver returned: the AHN pylon's
edited lattice printed a lateral top displacement of 279 m (nodes moving 1e6 mm) where `analyse` says
'did not converge'."""

import subprocess
import sys

import numpy as np

from towerskel.core.export.bim import BimOptions, frame_model, member_measures, write_bim_outputs
from towerskel.core.lattice import Lattice
from towerskel.core.structural.analysis import analyse


def _box(lift: float) -> Lattice:
    """A 2 x 2 x 3 m box of four legs, its top a square of horizontals with one more node 0.5 m off the top's
    diagonal, ``lift`` metres above the top, held only by two horizontals from the diagonal's ends, 30 degrees
    out of line (no member runs straight through it): with truss bracing nothing holds that node up but the
    lift (a mechanism the solver factors when the lift is not zero)."""
    nodes = [(x, y, z) for z in (0.0, 3.0) for x, y in ((0, 0), (2, 0), (2, 2), (0, 2))] + [(1.0, 0.5, 3.0 + lift)]
    edges = [(i, i + 4) for i in range(4)] + [(4, 5), (5, 6), (6, 7), (7, 4), (4, 8), (8, 6)] + \
        [(0, 5), (1, 6), (2, 7), (3, 4)]
    return Lattice(nodes=np.array(nodes), edges=np.array(edges),
                   edge_class=["leg"] * 4 + ["horizontal"] * 6 + ["diagonal"] * 4)


def _script_output(lat: Lattice, opts: BimOptions, tmp_path) -> str:
    path = tmp_path / "m_opensees.py"
    write_bim_outputs(lat, {"opensees": str(path)}, options=opts)
    res = subprocess.run([sys.executable, str(path)], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr[-2000:]
    return res.stdout


def test_the_script_says_a_case_that_is_no_solution_did_not_converge(tmp_path):
    lat, opts = _box(1e-5), BimOptions(bracing="truss", support="fixed")
    out = _script_output(lat, opts, tmp_path)
    result = analyse(frame_model(lat, member_measures(lat), opts), opts.lateral_kn * 1e3)
    assert not result["self_weight"]["converged"] and not result["lateral"]["converged"], result
    lines = out.splitlines()
    assert lines[0].startswith("self weight: did not converge: the stiffness matrix is singular or nearly so"), out
    assert lines[1].startswith("lateral: did not converge: the stiffness matrix is singular or nearly so"), out
    assert "mean top displacement" not in out, out
    # the same check: the script names the nodes and displacements analyse names
    assert lines[0].split("(a mechanism): ")[1] in result["self_weight"]["message"], (out, result)


def test_the_script_of_a_sound_model_prints_its_figures(tmp_path):
    lat, opts = _box(0.0), BimOptions(bracing="frame", support="fixed")
    out = _script_output(lat, opts, tmp_path)
    result = analyse(frame_model(lat, member_measures(lat), opts), opts.lateral_kn * 1e3)
    assert result["self_weight"]["converged"] and result["lateral"]["converged"], result
    sw = out.splitlines()[0]
    assert sw.startswith("self weight: reactions ") and "mean top displacement" in sw, out
    assert abs(float(sw.split()[5]) - result["self_weight"]["weight_kN"]) < 1e-5, (out, result)
