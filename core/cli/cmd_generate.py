"""``towerskel generate``: a synthetic lattice tower as a noisy cloud plus its ground truth."""

from __future__ import annotations

import time
from pathlib import Path

from . import arguments, summary

NAME = "generate"
HELP = "write a synthetic lattice tower: an SfM-like cloud (PLY) and its ground-truth lattice"
ORDER = 50


DESCRIPTION = """\
Generate a synthetic steel lattice tower and sample it as a noisy
Structure-from-Motion-like point cloud.  The default tower is 35 m tall,
4 x 3.57 m at the ground, tapering over five levels to 1.80 m, then four
levels of equal size, X bracing on the four faces, horizontals at
the level joints, plan bracing at four levels, an antenna pole 3 m above the
top with three panel antennas on arms, and a ladder inside; 6.2 M points
with 1.5 cm jitter, fuzzy blobs, outliers, uneven density and occlusion gaps.
The preset case-study is calibrated to the method's published case-study
cloud (its voxel statistics and threshold sweep, see docs/case-study.md).

Files written to DIR (NAME defaults to "tower"):
  NAME.ply         the cloud, binary PLY, real-world double coordinates
  NAME_truth.txt   the ground truth in the TowerSkel lattice text format:
                   true joints (nodes) and members (beams) with their class
                   (leg, diagonal, horizontal, plan; other = pole, arms,
                   antennas, ladder: ancillary items)
  NAME_truth.dxf   the same truth as DXF, one layer per member class
  NAME.json        the tower's parameters, the cloud options, counts, seconds

The same --seed gives the same cloud.  Score a lattice against the truth
with `towerskel score DIR/NAME_truth.txt LATTICE`.

With --pylon TYPE, a transmission pylon scanned from the air instead
(airborne laser scanning: pulses on scan lines from above, --density pulses
per square metre, fewer points on vertical faces, one side shadowed; ground,
trees and bushes; conductors, earth wires and insulator strings at the arm
tips, a share of their points near the pylon labelled as pylon).  Files:
NAME.laz (global coordinates, classes 2 ground, 3/5 vegetation, 14 wires,
15 pylon), NAME_truth.txt / .dxf (the pylon's members: leg, diagonal,
horizontal, plan, arm) and NAME.json (the scorer's truth: body, arm levels,
attachment points).  With --scan uav the pylon is scanned by a drone's
LiDAR instead: a rotating line scanner flown along the line on --passes
flight lines (--offsets beside the pylon, --heights above its top), so
members are lines of points 0.1-0.3 m apart, 2-3 cm range noise, all four
faces seen, the two sides at different density, a near member hiding the
one behind it (docs/generator-and-scoring.md).  Pylon families (--bracing
LOWER [UPPER]: X, diamond, K, single or X+redundant below / above the waist;
--random-tower draws the sizes, body shape, knee, bracing, horizontals and a
UAV flight by --seed):
{pylons}

presets (--preset):
{presets}

examples:
  towerskel generate -o towers/default                      the default tower, 6.2 M points
  towerskel generate --preset case-study -o towers/cs       the published cloud's look-alike
  towerskel generate --preset k-brace --points 1e6 --seed 3 -o towers/k
  towerskel generate --preset triangular --noise 0.03 --tilt 2 -o towers/tri
  towerskel generate --georef 500000 5400000 100 -o towers/utm
  towerskel generate --pylon donau --density 20 --seed 1 -o pylons/donau
                                                            an airborne scan of a pylon
  towerskel generate --pylon barrel --scan uav --passes 2 -o pylons/uav
                                                            a UAV LiDAR scan of a pylon
  towerskel generate --pylon single --scan uav --offsets 25 --heights 12 -o pylons/one
                                                            one flight line 25 m beside it
"""


def _default_passes():
    from ..synthetic.uav import DEFAULT_PASSES

    return DEFAULT_PASSES


def _pylon_kind(text: str) -> str:
    """--pylon's value: a family of :data:`.pylon_families.FAMILIES`, or ``<family>+real`` / ``+heavy`` (not the
    portal)."""
    import argparse

    from ..errors import ParameterError
    from ..synthetic.pylon_families import family_spec

    try:
        family_spec(text)
    except ParameterError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return text.strip().lower()


def add_arguments(parser) -> None:
    from ..synthetic.presets import PRESET_NOTES, PRESETS
    from ..synthetic.pylon_families import BRACINGS, FAMILIES, FAMILY_NOTES, HEAVY_SUFFIX, REAL_SUFFIX

    width = max(len(n) for n in PRESETS)
    parser.description = DESCRIPTION.format(
        presets="\n".join(f"  {n:<{width}}  {PRESET_NOTES.get(n, '')}" for n in PRESETS),
        pylons="\n".join(f"  {n:<{width}}  {FAMILY_NOTES[n]}" for n in FAMILIES))
    parser.add_argument("-o", "--outdir", metavar="DIR", required=True, help="output folder (created if missing)")
    parser.add_argument("--preset", metavar="NAME", default="default",
                        help=f"tower preset: {', '.join(PRESETS)} (default: default)")
    parser.add_argument("--points", metavar="N", type=arguments.number,
                        help="number of points (default 6200000; case-study: 6192088; 1e6 is accepted)")
    parser.add_argument("--seed", metavar="S", type=int, default=0, help="random seed (default 0)")
    parser.add_argument("--name", metavar="NAME", default="tower", help="file name stem (default: tower)")
    g = parser.add_argument_group("cloud options (default: the preset's)")
    g.add_argument("--noise", metavar="M", type=arguments.number, help="gaussian jitter per axis, metres (default 0.015)")
    g.add_argument("--blobs", metavar="F", type=arguments.number, help="share of points in fuzzy blobs (default 0.03)")
    g.add_argument("--outliers", metavar="F", type=arguments.number,
                   help="share of points scattered in the bounding box (default 0.005)")
    g.add_argument("--ground", metavar="F", type=arguments.number,
                   help="share of points on the ground around the base (default 0: no ground; preset site: 0.15)")
    g.add_argument("--gaps", metavar="F", type=arguments.number,
                   help="share of members with an occlusion gap (default 0.12)")
    g.add_argument("--falloff", metavar="F", type=arguments.number,
                   help="density loss from the ground to the top, 0..1 (default 0.5: half the density at the top)")
    g.add_argument("--vegetation", metavar="F", type=arguments.number,
                   help="share of points in bushes up to 2 m around the legs' feet (default 0; not in the truth)")
    g.add_argument("--fuzz", metavar="F", type=arguments.number,
                   help="share of member points with a further 8 cm jitter, stray matches (default 0)")
    g.add_argument("--spacing", metavar="M", type=arguments.number,
                   help="at most one member or blob point per cube of this side, metres, as a cloud subsampled "
                        "by space (default 0: off; case-study: 0.012)")
    g.add_argument("--quantize", metavar="Q", type=arguments.number,
                   help="round the real-world coordinates to multiples of Q metres, as LAS stores them "
                        "(e.g. 0.001; default 0: off)")
    t = parser.add_argument_group("tower options (override the preset)")
    t.add_argument("--height", metavar="M", type=arguments.number, help="tower height without the pole, metres")
    t.add_argument("--bracing", metavar="P", nargs="+",
                   help="X, K or single, for all faces or one per face; with --pylon: the body's bracing below and "
                        f"above the waist, one or two of {', '.join(BRACINGS)}")
    t.add_argument("--section", choices=("rectangular", "square", "triangular"), help="section shape")
    t.add_argument("--tilt", metavar="DEG", type=arguments.number,
                   help="tilt of the tower axis from vertical, degrees (towards +x unless the preset says otherwise)")
    t.add_argument("--tilt-azimuth", metavar="DEG", type=arguments.number,
                   help="direction the axis tilts towards, degrees counter-clockwise from +x")
    t.add_argument("--twist", metavar="DEG", type=arguments.number,
                   help="twist of the top about the axis, degrees counter-clockwise (linear with height)")
    t.add_argument("--bow", metavar="M", type=arguments.number,
                   help="bow one leg panel by this rise at mid-panel, metres (see --bow-leg, --bow-level)")
    t.add_argument("--bow-leg", metavar="N", type=int, help="the bowed leg (default 0)")
    t.add_argument("--bow-level", metavar="N", type=int, help="the bowed panel, from the bottom (default 1)")
    t.add_argument("--downtilt", metavar="DEG", type=arguments.number, nargs="+",
                   help="mechanical downtilt of the panel antennas, degrees (one, or one per antenna)")
    t.add_argument("--georef", metavar=("X", "Y", "Z"), type=arguments.number, nargs=3,
                   help="real-world position of the base centre, e.g. 500000 5400000 100")
    t.add_argument("--cut-height", metavar="M", type=arguments.number,
                   help="a partial tower: nothing above this height, metres (the truth stops there too)")
    t.add_argument("--missing-face", metavar="N", type=int,
                   help="a partial tower: no bracing on face N (0 = between legs 0 and 1, counter-clockwise; "
                        "the truth leaves it out, the legs stay)")
    t.add_argument("--random-tower", action="store_true",
                   help="draw the tower's shape from the family of real-world towers by --seed (height 20-60 m, "
                        "section, base, taper, levels, bracing, profile, ancillary items); the preset gives the "
                        "cloud's look; the tower options above still apply")
    t.add_argument("--x-tower", action="store_true",
                   help="draw a tower with X bracing in tapered faces by --seed, with the crossings of real towers "
                        "(diagonals bolted back to back, one cut at the crossing, a horizontal or a redundant member "
                        "through it; angles of 50-150 mm); the preset gives the cloud's look")
    ap = parser.add_argument_group("appliances (panel antennas, radio units, dishes, omni antennas; see docs/inspection.md)")
    ap.add_argument("--appliances", metavar="LAYOUT",
                    help="operators' appliances on their mounts: busy (27 panels, 13 radio units, 8 dishes, 5 omni "
                         "antennas, 4 operators), random (1-4 operators), light (one operator); their truth goes to "
                         "NAME_appliances.json (default: the preset's; busy-telecom: busy)")
    ap.add_argument("--appliance-seed", metavar="S", type=int,
                    help="seed of the appliance layout (default: --seed)")
    g.add_argument("--colors", action="store_true",
                   help="give the points RGB colours (steel grey, blue-grey blobs), like a photogrammetric cloud")
    a = parser.add_argument_group("transmission pylon (instead of a tower)")
    a.add_argument("--pylon", metavar="TYPE", type=_pylon_kind,
                   help=f"a laser scan of a transmission pylon: {', '.join(FAMILIES)}, or any but portal as "
                        f"TYPE{REAL_SUFFIX} (as scanned 500 kV towers look: a chevron leg extension, long X panels "
                        "without horizontals, K-frame diaphragms, Warren arm webs; with --scan uav a dense low "
                        f"flight) or TYPE{HEAVY_SUFFIX} (that with a body 1.5-2x as wide and legs of four angles in "
                        "a cross, seen as four flanges; gaps along members) (with --random-tower its sizes, body shape, knee, bracing, horizontals and plan "
                        "levels, and a UAV scan's flight, drawn by --seed)")
    a.add_argument("--density", metavar="D", type=arguments.number,
                   help="pulses per square metre of the airborne scan (default 20; 10-40 is typical)")
    a.add_argument("--mislabel", metavar="F", type=arguments.number,
                   help="share of the wire points near the pylon labelled as pylon (default 0.6; --scan uav: 0.3)")
    a.add_argument("--scan", choices=("airborne", "uav"), default=None,
                   help="how the pylon is scanned: airborne (default: an aircraft's sparse scan) or uav (a drone's "
                        "LiDAR flown along the line)")
    u = parser.add_argument_group("UAV scan of a pylon (--pylon TYPE --scan uav; defaults: two passes, "
                                  "22 m and 32 m either side, 15 and 22 m above the top)")
    u.add_argument("--passes", metavar="N", type=int,
                   help=f"flight lines along the line, 1-{len(_default_passes())}, alternating sides and "
                        "directions: " + ", ".join(f"({o:g} m, {h:g} m)" for o, h in _default_passes()))
    u.add_argument("--offsets", metavar="M", type=arguments.number, nargs="+",
                   help="each pass's lateral offset from the pylon's axis along the arms, metres (+ one side, "
                        "- the other, 0 right above)")
    u.add_argument("--heights", metavar="M", type=arguments.number, nargs="+",
                   help="each pass's height above the pylon's top, metres (one for all, or one per pass)")
    u.add_argument("--speed", metavar="V", type=arguments.number, help="flying speed, m/s (default 6)")
    u.add_argument("--line-rate", metavar="F", type=arguments.number, help="scan lines a second (default 50)")
    u.add_argument("--pulse-rate", metavar="F", type=arguments.number,
                   help="pulses a second over the mirror's full turn (default 80000: 3.9 mrad between pulses)")
    u.add_argument("--scan-pitch", metavar="DEG", type=arguments.number,
                   help="scan plane tilted forward from vertical, degrees (default 15; 0: perpendicular to the flight)")
    u.add_argument("--scan-yaw", metavar="DEG", type=arguments.number,
                   help="scan lines turned from perpendicular to the flight, degrees (default 0)")
    u.add_argument("--range-noise", metavar="M", type=arguments.number,
                   help="range noise sigma along the ray, metres (default 0.025)")
    u.add_argument("--divergence", metavar="RAD", type=arguments.number,
                   help="beam divergence along the scan line, radians (default 0.002)")
    u.add_argument("--dropout", metavar="F", type=arguments.number,
                   help="share of the returns lost at random (default 0.05)")
    u.add_argument("--max-returns", metavar="N", type=int, help="returns per pulse, 1-8 (default 4; 1: first only)")
    parser.add_argument("--no-dxf", action="store_true", help="do not write the truth as DXF")
    parser.add_argument("--force", action="store_true",
                        help="overwrite existing files even if edited by hand or not written by towerskel")
    arguments.add_quiet_argument(parser)


def run(args) -> int:
    from dataclasses import replace

    from ..errors import ParameterError
    from ..export.outputs import OutputSet
    from ..synthetic import build_tower, get_preset, write_tower
    from ..synthetic.presets import PRESET_POINTS

    if args.pylon and args.x_tower:
        raise ParameterError("--x-tower draws a tower, not a pylon: leave out --pylon (or use --random-tower)")
    if args.pylon:
        return _run_pylon(args)
    if args.density is not None or args.mislabel is not None:
        raise ParameterError("--density and --mislabel are options of an airborne pylon: add --pylon TYPE")
    uav = [f"--{k.replace('_', '-')}" for k in UAV_OPTIONS if getattr(args, k) is not None]
    if args.scan is not None or uav:
        opts = (["--scan"] if args.scan else []) + uav
        raise ParameterError(f"{', '.join(opts)} {'is an option' if len(opts) == 1 else 'are options'} of a pylon's "
                             "scan: add --pylon TYPE")
    n = args.points if args.points is not None else PRESET_POINTS.get(args.preset.strip().lower(), 6_200_000)
    if not (n >= 1 and n < float("inf") and n == int(n)):  # also NaN and inf
        raise ParameterError(f"--points must be a whole number >= 1, got {n:g}")
    spec = get_preset(args.preset)
    layout = spec.appliances
    if args.random_tower and args.x_tower:
        raise ParameterError("--random-tower and --x-tower draw different families: give one of them")
    if args.random_tower:
        from ..synthetic.family import random_spec

        spec = random_spec(args.seed, base=spec)
    elif args.x_tower:
        from ..synthetic.family import x_tower_spec

        spec = x_tower_spec(args.seed, base=spec)
    changes = {}
    carried = {}  # the preset's appliances, drawn by --seed: not a modification of the preset
    if args.appliances is not None:
        changes["appliances"] = args.appliances
    elif layout:
        carried["appliances"] = layout
    if args.appliance_seed is not None:
        changes["appliance_seed"] = args.appliance_seed
    elif changes.get("appliances") or layout:
        carried["appliance_seed"] = args.seed
    if args.height is not None:
        changes["height"] = args.height
    if args.bracing:
        changes["bracing"] = tuple(args.bracing) if len(args.bracing) > 1 else args.bracing[0]
    if args.section:
        changes["section"] = args.section
        if args.section == "triangular" and spec.section != "triangular":
            changes.setdefault("base", (spec.base[0], spec.base[0]))
            changes.setdefault("top", (spec.top[0], spec.top[0]))
    if args.tilt is not None:
        changes["tilt_deg"] = args.tilt
    if args.georef is not None:
        changes["origin"] = tuple(args.georef)
    for opt, field in (("tilt_azimuth", "tilt_azimuth_deg"), ("twist", "twist_deg"), ("bow", "bow_m"),
                       ("bow_leg", "bow_leg"), ("bow_level", "bow_level")):
        if getattr(args, opt) is not None:
            changes[field] = getattr(args, opt)
    if args.downtilt:
        changes["antenna_downtilt_deg"] = args.downtilt[0] if len(args.downtilt) == 1 else tuple(args.downtilt)
    for opt, field in (("noise", "noise"), ("blobs", "blob_fraction"), ("outliers", "outlier_fraction"),
                       ("ground", "ground_fraction"), ("gaps", "gap_fraction"), ("falloff", "density_falloff"),
                       ("vegetation", "vegetation_fraction"), ("fuzz", "fuzz_fraction"), ("spacing", "spacing"),
                       ("quantize", "quantize"), ("cut_height", "cut_height"), ("missing_face", "missing_face")):
        v = getattr(args, opt)
        if v is not None:
            changes[field] = v
    if changes or carried:
        spec = replace(spec, **carried, **changes)
    preset = f"random {args.seed} ({args.preset} cloud)" if args.random_tower else \
        f"x-tower {args.seed} ({args.preset} cloud)" if args.x_tower else args.preset
    if changes:
        preset += " (modified)"
    build_tower(spec)  # fails fast on a bad combination

    out = Path(args.outdir)
    names = [out / f"{args.name}.ply", out / f"{args.name}_truth.txt", out / f"{args.name}.json"]
    if not args.no_dxf:
        names.append(out / f"{args.name}_truth.dxf")
    from ..synthetic.files import has_appliances

    if has_appliances(spec):
        names.append(out / f"{args.name}_appliances.json")
    outputs = OutputSet(names, force=args.force)
    outputs.prepare()
    t0 = time.perf_counter()
    with arguments.make_progress(args) as progress:
        progress("generate", 0.0)
        extra = {"colors": True} if args.colors else {}
        res = write_tower(out, spec, n_points=int(n), seed=args.seed, dxf=not args.no_dxf, name=args.name,
                          preset_name=preset, **extra)
        progress("generate", 1.0)
    outputs.record()
    truth = res["truth_lattice"]
    items = truth.meta["member_item"]
    counts = {c: truth.edge_class.count(c) for c in ("leg", "diagonal", "horizontal", "plan", "other")}
    from ..synthetic import truth_joints

    partial = "".join([f", nothing above {spec.cut_height:g} m" if spec.cut_height is not None else "",
                       f", face {spec.missing_face} missing" if spec.missing_face is not None else ""])
    summary.out(f"tower '{preset}': {spec.height:g} m, {spec.section}, {spec.n_legs} legs, {spec.n_levels} levels, "
                f"bracing {'/'.join(sorted(set(spec.bracing)))}, {spec.profile} members{partial}, seed {args.seed}")
    summary.out(f"truth: {truth.n_nodes} nodes ({len(truth_joints(truth))} true joints), {truth.n_edges} members: "
               + ", ".join(f"{k} {v}" for k, v in counts.items()) + f" ({len(set(items))} item kinds)")
    if spec.appliances:
        from collections import Counter

        from ..inventory.report import counts_text
        from ..synthetic.appliances import appliance_records

        recs = appliance_records(truth)
        kinds = Counter(r.type for r in recs)
        n_ops = len({r.operator for r in recs})
        # the words run --appliances, inspect and batch use ('3 panel, 3 rru ... of 1 operators' before)
        summary.out(f"appliances '{spec.appliances}' (seed {spec.appliance_seed}): "
                    + counts_text({k: kinds[k] for k in ("panel", "rru", "dish", "omni", "other")})
                    + f" of {n_ops} operator{'s' if n_ops != 1 else ''}")
    summary.out(f"cloud: {res['n_points']:,} points, noise {spec.noise:g} m")
    sec = res["seconds"]
    summary.out("seconds: " + ", ".join(f"{k} {v:.2f}" for k, v in sec.items())
               + f"; total {time.perf_counter() - t0:.2f}")
    for key in ("cloud", "truth", "truth_dxf", "appliances", "info"):
        if res.get(key):
            summary.out(f"wrote {res[key]}")
    return 0


#: options of a tower that an airborne pylon does not take
TOWER_ONLY = ("points", "noise", "blobs", "outliers", "ground", "gaps", "falloff", "vegetation", "fuzz", "spacing",
              "quantize", "height", "section", "tilt", "tilt_azimuth", "twist", "bow", "bow_leg",
              "bow_level", "downtilt", "georef", "cut_height", "missing_face", "appliances", "appliance_seed")


#: options of a pylon's UAV scan (argparse names) and the :class:`UavScan` fields they set
UAV_OPTIONS = {"passes": None, "offsets": None, "heights": None, "speed": "speed", "line_rate": "line_rate",
               "pulse_rate": "pulse_rate", "scan_pitch": "pitch", "scan_yaw": "yaw", "range_noise": "noise",
               "divergence": "divergence", "dropout": "dropout", "max_returns": "max_returns"}


def _uav_passes(args, default):
    """The passes --passes / --offsets / --heights ask for (``default``: the spec's, when none is given)."""
    from ..errors import ParameterError
    from ..synthetic.uav import DEFAULT_PASSES

    if args.passes is None and args.offsets is None and args.heights is None:
        return default
    n = args.passes
    if n is not None and not 1 <= n <= len(DEFAULT_PASSES):
        raise ParameterError(f"--passes must be 1-{len(DEFAULT_PASSES)}, got {n}")
    if args.offsets is not None and n is not None and len(args.offsets) != n:
        raise ParameterError(f"--offsets gives {len(args.offsets)} offsets for --passes {n}")
    n = n or (len(args.offsets) if args.offsets is not None else
              len(args.heights) if args.heights is not None and len(args.heights) > 1 else len(default))
    if n > len(DEFAULT_PASSES):
        raise ParameterError(f"at most {len(DEFAULT_PASSES)} passes, got {n}")
    if args.heights is not None and len(args.heights) not in (1, n):
        raise ParameterError(f"--heights gives {len(args.heights)} heights for {n} passes (give one, or one a pass)")
    base = (list(default) + list(DEFAULT_PASSES[len(default):]))[:n] if n > len(default) else list(default[:n])
    offsets = list(args.offsets) if args.offsets is not None else [o for o, _ in base]
    heights = [h for _, h in base] if args.heights is None else list(args.heights) * (n if len(args.heights) == 1 else 1)
    return tuple(zip(offsets, heights))


def _run_pylon(args) -> int:
    """``generate --pylon TYPE``: the airborne (or, with ``--scan uav``, drone) scan of a pylon and its truth."""
    from ..errors import ParameterError
    from ..export.outputs import OutputSet
    from ..synthetic.pylon_families import family_spec
    from ..synthetic.pylons import PYLON_TYPES, pylon_spec, write_pylon

    given = [f"--{k.replace('_', '-')}" for k in TOWER_ONLY if getattr(args, k) not in (None, False)]
    if args.preset.strip().lower() != "default":
        given.insert(0, "--preset")
    if args.colors:
        given.append("--colors")
    if given:
        raise ParameterError(f"{', '.join(given)} shape a tower's cloud, not a pylon's (--pylon): leave them out "
                             "(the pylon takes --bracing, --density, --mislabel, --seed, --random-tower, --scan)")
    uav = args.scan == "uav"
    if uav:
        if args.density is not None:
            raise ParameterError("--density is the airborne scan's (pulses per square metre); a UAV scan's density "
                                 "follows from --speed, --line-rate, --pulse-rate and the passes")
        return _run_uav_pylon(args)
    asked = [f"--{k.replace('_', '-')}" for k in UAV_OPTIONS if getattr(args, k) is not None]
    if asked:
        raise ParameterError(f"{', '.join(asked)} shape a UAV scan: add --scan uav")
    changes = {k: getattr(args, k) for k in ("density", "mislabel") if getattr(args, k) is not None}
    seed = args.seed if args.random_tower else None
    if args.pylon in PYLON_TYPES and not args.bracing:  # the airborne generator's own types, as always
        spec = pylon_spec(args.pylon, seed, **changes)
    else:
        spec = family_spec(args.pylon, seed, **changes, **_pylon_bracing(args))
    name = args.name if args.name != "tower" else "pylon"
    out = Path(args.outdir)
    names = [out / f"{name}.laz", out / f"{name}_truth.txt", out / f"{name}.json"]
    if not args.no_dxf:
        names.append(out / f"{name}_truth.dxf")
    outputs = OutputSet(names, force=args.force)
    outputs.prepare()
    t0 = time.perf_counter()
    with arguments.make_progress(args) as progress:
        progress("generate", 0.0)
        res = write_pylon(out, spec, seed=args.seed, dxf=not args.no_dxf, name=name,
                          type_name=f"{args.pylon}{' random' if args.random_tower else ''}")
        progress("generate", 1.0)
    outputs.record()
    info, truth = res["info_dict"], res["truth_lattice"]
    arms = ", ".join(f"{a['height']:.1f} m (+-{a['span'][0]:.1f} m)" for a in truth.meta["pylon"]["arms"])
    summary.out(f"pylon '{args.pylon}': {spec.height:.1f} m, arms at {arms}{_bracing_note(spec)}, seed {args.seed}")
    summary.out(f"truth: {truth.n_nodes} nodes, {truth.n_edges} members: "
                + ", ".join(f"{k} {v}" for k, v in truth.class_counts().items())
                + f"; {len(truth.meta['pylon']['attachments'])} attachment points")
    by = info["points_by_class"]
    summary.out(f"scan: {info['points']:,} points at {spec.density:g} pulses/m2: pylon {by.get(15, 0):,} "
                f"({info['pylon_points']:,} on its members), wires {by.get(14, 0):,}, ground {by.get(2, 0):,}, "
                f"vegetation {by.get(3, 0) + by.get(5, 0):,}")
    summary.out("seconds: " + ", ".join(f"{k} {v:.2f}" for k, v in res["seconds"].items())
                + f"; total {time.perf_counter() - t0:.2f}")
    for key in ("cloud", "truth", "truth_dxf", "info"):
        if res.get(key):
            summary.out(f"wrote {res[key]}")
    return 0


def _bracing_note(spec) -> str:
    """", bracing X below / diamond above the waist, ..." for a family's pylon ("" for the airborne types')."""
    if not hasattr(spec, "bracing"):
        return ""
    h = {0: "horizontals only where needed", 1: "horizontals at every level", 2: "horizontals at every second level"}
    return (f"; bracing {spec.bracing[0]} below / {spec.bracing[1]} above the waist, {h[spec.horizontal_every]}, "
            f"{'a knee' if spec.knee else 'no knee'}")


def _pylon_bracing(args) -> dict:
    """``--bracing LOWER [UPPER]`` for a pylon's body (below / above the waist)."""
    from ..errors import ParameterError
    from ..synthetic.pylon_families import BRACINGS

    if not args.bracing:
        return {}
    names = {b.lower(): b for b in BRACINGS}
    names.update({"staggered": "diamond", "staggered-x": "diamond", "x+r": "X+redundant", "redundant": "X+redundant"})
    if len(args.bracing) > 2 or any(b.lower() not in names for b in args.bracing):
        raise ParameterError(f"a pylon's --bracing is one or two of {', '.join(BRACINGS)} (below and above the waist), "
                             f"not {' '.join(args.bracing)}")
    picked = [names[b.lower()] for b in args.bracing]
    return {"bracing": (picked[0], picked[-1])}


def _run_uav_pylon(args) -> int:
    """``generate --pylon TYPE --scan uav``: a drone's LiDAR scan of a pylon and its truth."""
    from ..export.outputs import OutputSet
    from ..synthetic.uav import uav_pylon_spec, write_uav_pylon

    spec = uav_pylon_spec(args.pylon, args.seed if args.random_tower else None, **_pylon_bracing(args))
    changes = {field: getattr(args, opt) for opt, field in UAV_OPTIONS.items()
               if field and getattr(args, opt) is not None}
    if args.mislabel is not None:
        changes["mislabel"] = args.mislabel
    passes = _uav_passes(args, spec.scan.passes)
    if passes != spec.scan.passes:
        changes["passes"] = passes
    if changes:
        spec = uav_pylon_spec(args.pylon, pylon=spec.pylon, scan=spec.scan, **changes)
    name = args.name if args.name != "tower" else "pylon"
    out = Path(args.outdir)
    names = [out / f"{name}.laz", out / f"{name}_truth.txt", out / f"{name}.json"]
    if not args.no_dxf:
        names.append(out / f"{name}_truth.dxf")
    outputs = OutputSet(names, force=args.force)
    outputs.prepare()
    t0 = time.perf_counter()
    with arguments.make_progress(args) as progress:
        progress("generate", 0.0)
        res = write_uav_pylon(out, spec, seed=args.seed, dxf=not args.no_dxf, name=name,
                              type_name=f"{args.pylon}{' random' if args.random_tower else ''}")
        progress("generate", 1.0)
    outputs.record()
    info, truth, scan = res["info_dict"], res["truth_lattice"], spec.scan
    arms = ", ".join(f"{a['height']:.1f} m (+-{a['span'][0]:.1f} m)" for a in truth.meta["pylon"]["arms"])
    summary.out(f"pylon '{args.pylon}': {spec.pylon.height:.1f} m, arms at {arms}{_bracing_note(spec.pylon)}, "
                f"seed {args.seed}")
    summary.out(f"truth: {truth.n_nodes} nodes, {truth.n_edges} members: "
                + ", ".join(f"{k} {v}" for k, v in truth.class_counts().items())
                + f"; {len(truth.meta['pylon']['attachments'])} attachment points")
    summary.out(f"UAV scan: {len(scan.passes)} pass{'es' if len(scan.passes) > 1 else ''} "
                + ", ".join(f"{o:+.0f} m / {h:.0f} m above" for o, h in scan.passes)
                + f"; {scan.speed:.3g} m/s, {scan.line_rate:.3g} lines/s ({scan.line_spacing:.2f} m apart), "
                f"{scan.angular_step * 1000:.1f} mrad between pulses, noise {scan.noise:.3g} m")
    by = info["points_by_class"]
    summary.out(f"scan: {info['points']:,} points: pylon {by.get(15, 0):,} ({info['pylon_points']:,} on its members), "
                f"wires {by.get(14, 0):,}, ground {by.get(2, 0):,}, vegetation {by.get(3, 0) + by.get(5, 0):,}")
    summary.out("seconds: " + ", ".join(f"{k} {v:.2f}" for k, v in res["seconds"].items())
                + f"; total {time.perf_counter() - t0:.2f}")
    for key in ("cloud", "truth", "truth_dxf", "info"):
        if res.get(key):
            summary.out(f"wrote {res[key]}")
    return 0
