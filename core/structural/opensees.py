"""The OpenSees model of a :class:`.model.FrameModel`: run in-process (openseespy) or written as a script.

One list of OpenSees commands serves both: :func:`model_commands`,
:func:`load_commands` and :data:`ANALYSIS_COMMANDS` are ``(name, args)``
pairs that :func:`run_case` calls on ``openseespy.opensees`` and
:func:`write_opensees_script` writes out as ``ops.name(args)`` lines, so the
script a modeller runs is the model the ``analyse`` command checked.

The model: ``model basic -ndm 3 -ndf 6``; nodes tagged 1..N in local
coordinates; supports ``fix``-ed (pinned: translations, fixed: all six);
nodes that no frame element meets with its bending held have their rotations
fixed (no element gives them rotational stiffness); frames are
``elasticBeamColumn`` elements (A, E, G, J, Iy = Iz = I of the estimated
section; ``-releasez``/``-releasey`` at an end pin-ended there, the truss
model's continuous braces) on ``Linear`` transformations, trusses ``Truss`` elements of an ``Elastic`` material; the
loads are nodal (the self weight lumped half to each end of every member);
one linear static step (``Plain`` constraints, ``RCM`` numbering,
``BandGeneral`` system, ``Linear`` algorithm, ``LoadControl`` 1).
Units: N, m, Pa.

openseespy 3.7.1 is a Linux wheel whose LAPACK needs a BLAS the wheel ships
but does not find on machines without a system one (``libblas.so.3: cannot
open shared object file``); :func:`import_opensees` loads the bundled one
first.  Without openseespy the commands that run an analysis stop with one
line saying what to install.
"""

from __future__ import annotations

import inspect
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..atomic_write import atomic_output
from ..errors import TowerSkelError
from .model import FRAME, FrameModel, inferred_words

#: what to install, said in every message about a missing or broken openseespy
OPENSEES_PIN = "openseespy==3.7.1.2"
MATERIAL_TAG = 1
SERIES_TAG, PATTERN_TAG = 1, 1
ANALYSIS_COMMANDS = [("constraints", ("Plain",)), ("numberer", ("RCM",)), ("system", ("BandGeneral",)),
                     ("algorithm", ("Linear",)), ("integrator", ("LoadControl", 1.0)), ("analysis", ("Static",))]


def preload_bundled_blas() -> None:
    """Load the BLAS that the openseespy Linux wheel ships (its LAPACK needs it and does not find it)."""
    import ctypes
    import importlib.util
    import os
    import sys

    if not sys.platform.startswith("linux"):
        return
    spec = importlib.util.find_spec("openseespylinux")
    if spec is None or not spec.origin:
        return
    lib = os.path.join(os.path.dirname(spec.origin), "lib", "libblas.so.3")
    if os.path.isfile(lib):
        ctypes.CDLL(lib, mode=ctypes.RTLD_GLOBAL)


def import_opensees():
    """``openseespy.opensees``, or a one-line :class:`TowerSkelError` saying what to install."""
    try:
        preload_bundled_blas()
        import openseespy.opensees as ops
    except ImportError:
        raise TowerSkelError(f"the OpenSees analysis needs openseespy, which is not installed: "
                             f"pip install {OPENSEES_PIN}") from None
    except (RuntimeError, OSError) as exc:
        raise TowerSkelError(f"openseespy is installed but does not load on this machine ({exc}): reinstall "
                             f"{OPENSEES_PIN}, or install the system BLAS and LAPACK") from None
    return ops


def model_commands(model: FrameModel) -> list[tuple[str, tuple]]:
    """The commands that build ``model`` (wipe, nodes, fixes, transformations, material, elements)."""
    cmds: list[tuple[str, tuple]] = [("wipe", ()), ("model", ("basic", "-ndm", 3, "-ndf", 6))]
    cmds += [("node", (i + 1, float(x), float(y), float(z))) for i, (x, y, z) in enumerate(model.nodes)]
    fix = model.restraints()
    cmds += [("fix", (int(i) + 1, *(int(v) for v in fix[i]))) for i in np.flatnonzero(fix.any(axis=1))]
    vec = model.vecxz()
    transf: dict[tuple, int] = {}
    for v in vec:
        transf.setdefault(tuple(float(c) for c in v), len(transf) + 1)
    cmds += [("geomTransf", ("Linear", tag, *v)) for v, tag in transf.items()]
    st = model.steel
    cmds.append(("uniaxialMaterial", ("Elastic", MATERIAL_TAG, float(st.E))))
    release = model.end_released() @ np.array([1, 2])  # OpenSees' code: 1 the first end, 2 the second, 3 both
    for k, (a, b) in enumerate(model.elements):
        s = model.sections[model.section_of[k]]
        if model.element_type[k] == FRAME:
            t = transf[tuple(float(c) for c in vec[k])]
            pins = ("-releasez", int(release[k]), "-releasey", int(release[k])) if release[k] else ()
            cmds.append(("element", ("elasticBeamColumn", k + 1, int(a) + 1, int(b) + 1, float(s.area), float(st.E),
                                     float(st.G), float(s.torsion), float(s.inertia), float(s.inertia), t, *pins)))
        else:
            cmds.append(("element", ("Truss", k + 1, int(a) + 1, int(b) + 1, float(s.area), MATERIAL_TAG)))
    return cmds


def load_commands(loads: np.ndarray) -> list[tuple[str, tuple]]:
    """One linear load pattern of nodal forces ``loads`` (N, 3), newtons."""
    cmds: list[tuple[str, tuple]] = [("timeSeries", ("Linear", SERIES_TAG)), ("pattern", ("Plain", PATTERN_TAG, SERIES_TAG))]
    for i in np.flatnonzero(np.any(loads != 0, axis=1)):
        fx, fy, fz = (float(v) for v in loads[i])
        cmds.append(("load", (int(i) + 1, fx, fy, fz, 0.0, 0.0, 0.0)))
    return cmds


@dataclass
class CaseResult:
    """One static load case: did it converge, the support reactions and every node's displacement."""

    converged: bool
    reactions: np.ndarray  # (S, 3) N at model.support_nodes
    displacements: np.ndarray  # (N, 3) m
    code: int = 0
    message: str = ""
    extra: dict = field(default_factory=dict)


def run_case(model: FrameModel, loads: np.ndarray) -> CaseResult:
    """Build ``model`` in openseespy, apply ``loads`` (N, 3) and solve one linear static step."""
    ops = import_opensees()
    nan_r = np.full((len(model.support_nodes), 3), np.nan)
    nan_u = np.full((model.n_nodes, 3), np.nan)
    if model.n_elements == 0:
        return CaseResult(False, nan_r, nan_u, -1, "the model has no element")
    fd, log = tempfile.mkstemp(prefix="towerskel-opensees-", suffix=".log")
    os.close(fd)
    try:
        ops.logFile(log, "-noEcho")  # OpenSees' warnings go to the log, not the terminal
        for name, args in model_commands(model) + load_commands(loads) + ANALYSIS_COMMANDS:
            getattr(ops, name)(*args)
        code = int(ops.analyze(1))
        if code != 0:
            warn = next((ln.strip() for ln in Path(log).read_text(errors="replace").splitlines()
                         if "WARNING" in ln or "singular" in ln.lower()), "")
            return CaseResult(False, nan_r, nan_u, code, "the stiffness matrix is singular (a mechanism)"
                              + (f": OpenSees says {warn!r}" if warn else ""))
        ops.reactions()
        r = np.array([ops.nodeReaction(int(i) + 1)[:3] for i in model.support_nodes], dtype=np.float64).reshape(-1, 3)
        u = np.array([ops.nodeDisp(i + 1)[:3] for i in range(model.n_nodes)], dtype=np.float64).reshape(-1, 3)
        return CaseResult(True, r, u, 0)
    finally:
        ops.wipe()
        ops.logFile(os.devnull, "-noEcho")
        os.unlink(log)


def _ids_text(ids, most: int = 40) -> str:
    return " ".join(str(i) for i in ids[:most]) + (f" ... ({len(ids) - most} more)" if len(ids) > most else "")


def _call(name: str, args: tuple) -> str:
    return f"ops.{name}({', '.join(repr(a) for a in args)})"


def _block(cmds, indent: str = "    ") -> str:
    return "\n".join(indent + _call(n, a) for n, a in cmds)


def write_opensees_script(model: FrameModel, path, lateral_force: float, azimuth_deg: float = 0.0,
                          title: str = "") -> Path:
    """A runnable openseespy script of ``model`` with two load cases: self weight and ``lateral_force``
    newtons at the top nodes (``python <script>`` prints the reactions and the top displacement).

    The script holds the part of the model that supports hold (:func:`.mechanisms.analysed_part`); its
    docstring lists the members left out."""
    from .. import __version__
    from . import analysis
    from .mechanisms import analysed_part

    path = Path(path)
    model, left_out = analysed_part(model)
    cases = {"self weight": model.self_weight_loads(), "lateral": model.lateral_loads(lateral_force, azimuth_deg)}
    applied = {k: [float(v) for v in loads.sum(axis=0)] for k, loads in cases.items()}
    scale = {k: float(np.abs(loads).sum()) or 1.0 for k, loads in cases.items()}
    size = float(np.linalg.norm(np.ptp(model.nodes, axis=0))) if model.n_nodes else 1.0
    inferred = model.inferred()
    frames = sum(1 for t in model.element_type if t == FRAME)
    off = ", ".join(repr(float(v)) for v in model.offset)
    doc = (f'"""OpenSees model of {title or model.source or "a TowerSkel lattice"}: written by towerskel {__version__}.\n\n'
           f"Run it with ``python {path.name}`` (needs {OPENSEES_PIN.split('==')[0]}).  Units: N, m, Pa.\n"
           f"Nodes are local: real-world = local + OFFSET (CRS {model.crs or 'not known'}).\n"
           f"{model.n_nodes} nodes, {model.n_elements} elements ({frames} frames, {model.n_elements - frames} trusses), "
           f"{len(model.support_nodes)} {model.support} supports at the leg feet, steel {model.steel.name}.\n"
           f"Load case 1: self weight, {model.weight() / 1e3:.3f} kN lumped at the nodes.\n"
           + (f"Load case 2: {lateral_force / 1e3:g} kN horizontal at azimuth {azimuth_deg:g} deg, shared by the "
              f"{len(model.top_nodes)} top nodes.\n" if len(model.top_nodes) else
              "Load case 2: none: no top node in the part the supports hold (no leg reaches the top there).\n")
           + (f"Left out: {len(left_out)} lattice beam(s) no support holds: {_ids_text(left_out)}.\n" if left_out else "")
           + (f"Inferred: {int(inferred.sum())} element(s) are members the points do not back "
              f"({inferred_words(model.inferred_origins())}): INFERRED lists their tags.\n" if inferred.any() else "")
           + 'See docs/bim-and-structural.md (towerskel) for the model and its limits.\n"""')
    text = "\n".join([
        "#!/usr/bin/env python3",
        doc,
        "",
        "",
        inspect.getsource(preload_bundled_blas).replace("def preload_bundled_blas", "def _preload_bundled_blas"),
        "",
        "_preload_bundled_blas()",
        "import math  # noqa: E402",
        "import statistics  # noqa: E402",
        "",
        "import openseespy.opensees as ops  # noqa: E402",
        "",
        f"OFFSET = ({off})",
        f"CRS = {model.crs!r}",
        f"SUPPORTS = {[int(i) + 1 for i in model.support_nodes]!r}",
        f"TOP = {[int(i) + 1 for i in model.top_nodes]!r}",
        f"WEIGHT_N = {model.weight()!r}",
        "# the elements whose members the points do not back (template, bridge, unsupported, ...)",
        f"INFERRED = {[int(k) + 1 for k in np.flatnonzero(inferred)]!r}",
        "# a case is solved only when the reactions balance these loads and no part runs away (towerskel analyse's"
        " check)",
        f"APPLIED_N = {applied!r}",
        f"LOAD_SCALE_N = {scale!r}",
        f"MODEL_SIZE_M = {size!r}",
        f"LATTICE_NODE = {[int(v) for v in model.node_of]!r}",
        f"EQUILIBRIUM_TOL = {analysis.EQUILIBRIUM_TOL!r}",
        f"MAX_DISPLACEMENT_SHARE = {analysis.MAX_DISPLACEMENT_SHARE!r}",
        f"LOCAL_RATIO = {analysis.LOCAL_RATIO!r}",
        f"BLOWUP_RATIO = {analysis.BLOWUP_RATIO!r}",
        f"NOT_SOLVED = {analysis.NOT_SOLVED!r}",
        "",
        "",
        inspect.getsource(analysis.solution_problems).rstrip(),
        "",
        "",
        "def build_model():",
        _block(model_commands(model)),
        "",
        "",
        "def self_weight():",
        _block(load_commands(model.self_weight_loads())),
        "",
        "",
        "def lateral():",
        _block(load_commands(model.lateral_loads(lateral_force, azimuth_deg))),
        "",
        "",
        "def analyse(loads):",
        "    build_model()",
        "    loads()",
        _block(ANALYSIS_COMMANDS),
        "    code = ops.analyze(1)",
        "    ops.reactions()",
        "    return code",
        "",
        "",
        "def main():",
        "    for name, loads in (('self weight', self_weight), ('lateral', lateral)):",
        "        code = analyse(loads)",
        "        if code != 0:",
        "            print(f'{name}: did not converge (analyze returned {code})')",
        "            continue",
        "        reactions = [sum(ops.nodeReaction(t)[k] for t in SUPPORTS) for k in range(3)]",
        "        tags = ops.getNodeTags()",
        "        norms = [math.sqrt(sum(c * c for c in ops.nodeDisp(t)[:3])) for t in tags]",
        "        problems = solution_problems(APPLIED_N[name], LOAD_SCALE_N[name], reactions, norms, MODEL_SIZE_M,",
        "                                     [LATTICE_NODE[t - 1] for t in tags])",
        "        if problems:  # the solver returned, but this is no solution: no figures of it",
        "            print(f'{name}: did not converge: {NOT_SOLVED}' + '; '.join(problems))",
        "            continue",
        "        r = [v / 1e3 for v in reactions]",
        "        if not TOP:  # no leg reaches the top in the part the supports hold: no top displacement",
        "            print(f'{name}: reactions {r[0]:.6f} {r[1]:.6f} {r[2]:.6f} kN; no top node'"
        " + (' (the lateral load is applied to nothing)' if name == 'lateral' else ''))",
        "            continue",
        "        u = [sum(ops.nodeDisp(t)[k] for t in TOP) / len(TOP) * 1e3 for k in range(3)]",
        "        print(f'{name}: reactions {r[0]:.6f} {r[1]:.6f} {r[2]:.6f} kN; '",
        "              f'mean top displacement {u[0]:.6f} {u[1]:.6f} {u[2]:.6f} mm')",
        "    ops.wipe()",
        "",
        "",
        'if __name__ == "__main__":',
        "    main()",
        "",
    ])
    with atomic_output(path, "w", encoding="utf-8") as fh:
        fh.write(text)
    return path
