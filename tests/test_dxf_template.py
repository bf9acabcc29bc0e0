"""The DXF writer's document template (core/export/_dxf_template.py) against ezdxf.

write_dxf fills a stored copy of the document ezdxf writes for a new R2010
drawing instead of importing ezdxf (half a second per process).  These tests
check that the stored copy is what the installed ezdxf writes, that a file
written from it reads back in ezdxf with the same header, layers, application
ids and entities as an ezdxf-built document, passes the audit, and that
writing never imports ezdxf.
"""

from __future__ import annotations

import re
import subprocess
import sys

import ezdxf
import numpy as np

from towerskel.core.export import _dxf_template, dxf
from towerskel.core.lattice import Lattice

_VOLATILE = ("$TDCREATE", "$TDUPDATE", "$FINGERPRINTGUID", "$VERSIONGUID", "$HANDSEED")


def _normalise(text: str) -> str:
    # ezdxf writes its CLASSES in an order that varies between processes (set iteration): sort them
    head, sep, rest = text.partition("  2\nCLASSES\n")
    if sep:
        body, end, tail = rest.partition("  0\nENDSEC\n")
        entries = sorted(body.split("  0\nCLASS\n"))
        text = head + sep + "  0\nCLASS\n".join(entries) + end + tail
    text = re.sub(r"(\$(?:TDCREATE|TDUPDATE)\n 40\n)[^\n]*", r"\1T", text)
    text = re.sub(r"\{[0-9A-F-]{36}\}", "{GUID}", text)
    return re.sub(r"(\d+\.\d+\.\d+) @ [^\n]*", r"\1 @ STAMP", text)


def _lattice() -> Lattice:
    nodes = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 2.0]])
    edges = np.array([[0, 1], [1, 2]])
    paths = [nodes[[0, 1]], np.array([nodes[1], [1.1, 0.5, 1.0], nodes[2]])]
    return Lattice(nodes=nodes, edges=edges, offset=np.array([155000.0, 463000.0, 10.0]),
                   node_points=np.array([3, 4, 5]), edge_paths=paths, edge_voxels=np.array([0, 1]),
                   meta={"source": "tower.ply"})


def test_template_is_what_the_installed_ezdxf_writes():
    assert _dxf_template.EZDXF_VERSION == ezdxf.__version__, \
        "regenerate core/export/_dxf_template.py: dxf.write_template_module()"
    # in a fresh process, as the template was generated
    code = "from towerskel.core.export.dxf import template_module_text; print(template_module_text(), end='')"
    text = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True).stdout
    ns: dict = {}
    exec(text, ns)
    assert ns["MODEL_SPACE"] == _dxf_template.MODEL_SPACE
    assert _normalise(ns["TEXT"]) == _normalise(_dxf_template.TEXT)


def test_written_file_matches_an_ezdxf_document(tmp_path):
    lat = _lattice()
    out = dxf.write_dxf(lat, tmp_path / "t.dxf")
    ours = ezdxf.readfile(out)
    auditor = ours.audit()
    assert not auditor.errors and not auditor.fixes

    ref = dxf._ezdxf_base_document()  # what write_dxf did with ezdxf itself
    ref.header.custom_vars.append(dxf.OFFSET_PROPERTY, "155000.0 463000.0 10.0")
    ref.header.custom_vars.append("TOWERSKEL_SOURCE", "tower.ply")
    for name in ("NODES", "BEAMS", "PATHS"):
        ref.layers.add(name, color=dxf.LAYER_COLOURS[name])
    ref.saveas(tmp_path / "ref.dxf")
    ref = ezdxf.readfile(tmp_path / "ref.dxf")

    def header(doc):
        return {k: doc.header[k] for k in doc.header.varnames() if k not in _VOLATILE + ("$EXTMIN", "$EXTMAX")}

    assert header(ours) == header(ref)
    assert list(ours.header.custom_vars) == list(ref.header.custom_vars)

    def layers(doc):
        return [(la.dxf.name, la.dxf.color, la.dxf.linetype, la.dxf.get("lineweight"),
                 la.dxf.get("plotstyle_handle"), la.dxf.get("material_handle")) for la in doc.layers]

    assert layers(ours) == layers(ref)
    assert [a.dxf.name for a in ours.appids] == [a.dxf.name for a in ref.appids]
    np.testing.assert_allclose(ours.header["$EXTMIN"], [155000.0, 463000.0, 10.0])
    np.testing.assert_allclose(ours.header["$EXTMAX"], [155001.0, 463001.0, 12.0])
    kinds = [e.dxftype() for e in ours.modelspace()]
    assert kinds == ["POINT"] * 3 + ["LINE"] * 2 + ["POLYLINE"]
    handles = [int(e.dxf.handle, 16) for e in ours.entitydb.values()]
    assert len(set(handles)) == len(handles) and max(handles) < int(ours.header["$HANDSEED"], 16)
    back = dxf.read_dxf(out)
    np.testing.assert_allclose(back.nodes + back.offset, lat.nodes + lat.offset, rtol=0, atol=1e-9)
    assert back.edges.tolist() == lat.edges.tolist()


def test_writing_does_not_import_ezdxf(tmp_path):
    code = ("import sys, numpy as np\n"
            "from towerskel.core.export.dxf import write_dxf\n"
            "from towerskel.core.lattice import Lattice\n"
            "lat = Lattice(nodes=np.array([[0., 0, 0], [1, 0, 0]]), edges=np.array([[0, 1]]))\n"
            f"write_dxf(lat, {str(tmp_path / 'x.dxf')!r})\n"
            "assert 'ezdxf' not in sys.modules, 'ezdxf was imported'\n")
    subprocess.run([sys.executable, "-c", code], check=True)
    doc = ezdxf.readfile(tmp_path / "x.dxf")
    assert len(doc.modelspace()) == 3 and not doc.audit().errors
