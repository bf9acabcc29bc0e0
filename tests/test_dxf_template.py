"""write_dxf's document from the stored text (core/export/dxf_template.py) against ezdxf's own.

The order of ezdxf's CLASSES records follows Python's string hashing, and the
stored text has the order of PYTHONHASHSEED=0: the comparisons with ezdxf's
output run in a child process with that seed.
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from towerskel.core.export import dxf, dxf_template
from towerskel.core.lattice import NODE_END, NODE_JUNCTION, Lattice


def _child(code: str) -> str:
    env = dict(os.environ, PYTHONHASHSEED="0")
    out = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], env=env, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    return out.stdout.strip()


def test_the_stored_text_is_what_ezdxf_writes_now():
    # build_template checks itself on three documents; then the stored text must be its result
    got = _child("""
        from towerskel.core.export import dxf_template as t
        print(t.build_template() == t.TEMPLATE)
    """)
    assert got == "True", ("the stored DXF text is not ezdxf's: run "
                           "PYTHONHASHSEED=0 .venv/bin/python -m towerskel.core.export.dxf_template --write")


def test_whole_files_equal_ezdxfs_but_for_dates_and_guids(tmp_path):
    got = _child(f"""
        import numpy as np
        from pathlib import Path
        from towerskel.core.export import dxf, dxf_template
        from towerskel.core.lattice import Lattice
        tmp = Path({str(tmp_path)!r})
        nodes = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0.5], [0, 1, 0.5], [0.5, 0.5, 3.0]]) + 0.0012345
        edges = np.array([[0, 1], [1, 2], [2, 3], [3, 0], [0, 1], [2, 4]])
        paths = [nodes[[a, b]] for a, b in edges]
        paths[4] = np.array([nodes[0], [0.5, -0.1, 0.02], [0.8, -0.05, 0.01], nodes[1]])
        cases = [
            dict(offset=[1550000.0, 463000.0, 2.0], edge_class=None, meta={{"source": "C:/scans/tower 1.ply"}}),
            dict(offset=[0.0, 0.0, 0.0], edge_class=["leg", "diagonal", "", "plan", "other", "arm"], meta={{}}),
            dict(offset=[-12.5, 7.25, 0.1], edge_class=["leg"] * 6, meta={{"source": "a\\nb"}}),
        ]
        for i, c in enumerate(cases):
            lat = Lattice(nodes, edges, offset=np.array(c["offset"]), edge_paths=paths, edge_class=c["edge_class"],
                          meta=c["meta"])
            for paths_too in (True, False):
                dxf_template.ENABLED = True
                fast = dxf.write_dxf(lat, tmp / f"fast{{i}}{{paths_too}}.dxf", include_paths=paths_too).read_text()
                dxf_template.ENABLED = False
                slow = dxf.write_dxf(lat, tmp / f"slow{{i}}{{paths_too}}.dxf", include_paths=paths_too).read_text()
                a, b = dxf_template.mark_stamps(fast)[0], dxf_template.mark_stamps(slow)[0]
                print(i, paths_too, a == b, fast != slow)
    """)
    rows = got.splitlines()
    assert len(rows) == 6
    assert all(r.endswith("True True") for r in rows), rows  # equal but for the stamps, which differ


def _lattice(offset=(155000.0, 463000.0, 2.0)):
    nodes = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0.5]]) + 0.25
    edges = np.array([[0, 1], [1, 2]])
    return Lattice(nodes, edges, offset=np.array(offset), node_kind=[NODE_END, NODE_JUNCTION, NODE_END])


def test_the_stored_text_is_used_and_ezdxf_not_imported(tmp_path):
    got = _child(f"""
        import sys
        import numpy as np
        from towerskel.core.export.dxf import write_dxf
        from towerskel.core.lattice import Lattice
        lat = Lattice(np.array([[0.0, 0, 0], [1, 2, 3]]) + 1, np.array([[0, 1]]), offset=np.array([10.0, 20, 30]))
        write_dxf(lat, {str(tmp_path / "a.dxf")!r})
        print("ezdxf" in sys.modules)
    """)
    assert got == "False"
    back = dxf.read_dxf(tmp_path / "a.dxf")
    assert back.n_nodes == 2 and back.n_edges == 1
    np.testing.assert_allclose(back.nodes + back.offset, np.array([[11.0, 21, 31], [12, 23, 34]]))


@pytest.mark.parametrize("case", ["version", "no extents", "corner at origin", "source", "layer"])
def test_what_the_stored_text_does_not_cover_is_left_to_ezdxf(tmp_path, monkeypatch, case):
    layers = [("NODES", 7), ("BEAMS", 4)]
    ext = ((1.0, 2.0, 3.0), (4.0, 5.0, 6.0))
    args = [layers, "1.0 2.0 3.0", "tower.ply", ext, 10]
    assert dxf_template.document_text(*args) is not None
    if case == "version":
        monkeypatch.setattr(dxf_template, "_installed", "0.0.1")
    elif case == "no extents":
        args[3] = None
    elif case == "corner at origin":
        args[3] = ((0.0, 0.0, 0.0), (4.0, 5.0, 6.0))
    elif case == "source":
        args[2] = "tårn.ply"
    else:
        args[0] = layers + [("BEAMS WITH SPACE", 9)]
    assert dxf_template.document_text(*args) is None
    if case in ("version", "source"):  # and write_dxf still writes the file, through ezdxf
        lat = _lattice()
        lat.meta["source"] = args[2]
        back = dxf.read_dxf(dxf.write_dxf(lat, tmp_path / "b.dxf"))
        np.testing.assert_allclose(back.nodes + back.offset, lat.nodes + lat.offset)


def test_julian_date_is_ezdxfs():
    from datetime import datetime

    from ezdxf.tools.juliandate import juliandate

    for d in (datetime(2026, 12, 15, 4, 31, 58, 362265), datetime(2000, 1, 1), datetime(2031, 2, 28, 23, 59, 59)):
        assert dxf_template.juliandate(d) == juliandate(d)
