"""The ``towerskel`` command line.

Each sub-command lives in its own module ``cmd_<name>.py`` in this package and
defines::

    NAME = "run"                     # the sub-command
    HELP = "one line for --help"
    ORDER = 10                       # position in --help (smaller first)
    def add_arguments(parser): ...   # argparse.ArgumentParser for the sub-command
    def run(args) -> int: ...        # exit status

Modules are discovered automatically; a command that does not add ``-q/--quiet``
itself gets it (no progress display on stderr).  A :class:`TowerSkelError` raised by a
command is printed as one ``error: ...`` line with exit status 2; no traceback.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys

from .. import __version__
from ..errors import Cancelled, TowerSkelError
from .arguments import add_quiet_argument

EPILOG = """\
examples:
  towerskel demo                         generate the default tower and run the whole pipeline on it
  towerskel run cloud.ply -r 0.05 -t 5   voxel side 5 cm, keep voxels with >= 5 points
  towerskel sweep cloud.ply -r 0.05 0.1 -t 1 5 10
  towerskel <command> --help             everything a command takes
"""


def _commands():
    mods = []
    for info in pkgutil.iter_modules(__path__):
        if info.name.startswith("cmd_"):
            mods.append(importlib.import_module(f"{__name__}.{info.name}"))
    return sorted(mods, key=lambda m: (getattr(m, "ORDER", 100), m.NAME))


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The whole command line; ``only``: the sub-command about to run, the only one whose arguments are
    built (the others' can import heavy modules to word their help: the generator's presets)."""
    parser = argparse.ArgumentParser(
        prog="towerskel",
        description="Turn a point cloud of a steel lattice tower into a lattice of nodes and beams.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"towerskel {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for mod in _commands():
        p = sub.add_parser(mod.NAME, help=mod.HELP, description=getattr(mod, "DESCRIPTION", mod.HELP),
                           formatter_class=argparse.RawDescriptionHelpFormatter)
        if only is None or only == mod.NAME:
            mod.add_arguments(p)
            if "-q" not in p._option_string_actions:  # every command takes -q (docs/cli.md), even one with no progress
                add_quiet_argument(p)
        p.set_defaults(_run=mod.run, _parser=p)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the command line ``argv`` (None: ``sys.argv[1:]``); returns the exit status.

    Called without ``argv`` -- the ``towerskel`` command, ``python -m towerskel`` -- a command whose module
    says ``FAST_EXIT = True`` (``run``) ends the process as soon as it has finished and its output is
    flushed (:func:`_end_now`): tearing down the interpreter with numpy, scipy and Pillow loaded costs about
    0.1 s of CPU, a twentieth of a default run.  Called with a list (tests, scripts), it returns."""
    code, args = _main(argv)
    if argv is None and getattr(sys.modules.get(getattr(getattr(args, "_run", None), "__module__", "")),
                                "FAST_EXIT", False):
        _end_now(code)
    return code


def _end_now(code: int) -> None:
    """Flush stdout and stderr and end the process with ``code`` without the interpreter's teardown -- unless
    something needs its exit handlers (a tracer or profiler, coverage, ``TOWERSKEL_NO_FAST_EXIT`` set).
    Every output file is closed by then (written whole through ``atomic_output``), every thread the job
    started joined but the preload's (it only imports), and the folder locks go with the process."""
    import os

    if os.environ.get("TOWERSKEL_NO_FAST_EXIT") or sys.gettrace() is not None or sys.getprofile() is not None \
            or "coverage" in sys.modules:
        return
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass  # a closed pipe (| head): nothing more to say
    os._exit(code)


def _main(argv: list[str] | None) -> tuple[int, argparse.Namespace | None]:
    words = sys.argv[1:] if argv is None else list(argv)
    first = next((w for w in words if not w.startswith("-")), None)
    parser = build_parser(only=first if first and "-h" not in words[: words.index(first)] else None)
    args, extra = parser.parse_known_args(argv)
    if extra:  # said by the sub-command, with its own usage line (not the top-level one)
        getattr(args, "_parser", parser).error(f"unrecognized arguments: {' '.join(extra)}")
    if not getattr(args, "_run", None):
        parser.print_help()
        return 2, args
    return _run_command(args), args


def _run_command(args) -> int:
    previous = _catch_sigterm()
    try:
        return int(args._run(args) or 0)
    except Terminated:
        import os

        print("terminated: outputs not yet moved into place were left out (the folder keeps its earlier set)",
              file=sys.stderr)
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except (OSError, ValueError):
                pass
        # every finally has run; a helper thread the signal caught in an import (its module lock now orphaned)
        # would make the interpreter's exit wait for ever: end here
        os._exit(143)
    except TowerSkelError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except (Cancelled, KeyboardInterrupt):
        print("cancelled", file=sys.stderr)
        return 130
    except BrokenPipeError:  # the reader of our output went away (`| head`): nothing more to say
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1
    finally:
        _restore_sigterm(previous)
        from ..export.outputs import OutputSet

        OutputSet.release_all()  # a set an error left open never acts on a later command in this process


#: seconds a command has, after SIGTERM, to run its clean-up before it ends regardless
TERM_GRACE_S = 15.0


class Terminated(BaseException):
    """SIGTERM arrived: raised in the main thread so that every ``finally`` runs (no ``.part`` file left, an
    output set half written thrown away) before the command ends with status 143."""


def _catch_sigterm():
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        return None

    def handler(signum, frame):
        import os

        # the clean-up gets TERM_GRACE_S; should it block (a lock a helper thread holds), the process ends anyway
        guard = threading.Timer(TERM_GRACE_S, os._exit, args=(143,))
        guard.daemon = True
        guard.start()
        raise Terminated()

    try:
        return signal.signal(signal.SIGTERM, handler)
    except (ValueError, OSError):  # not the main interpreter, or no such signal here
        return None


def _restore_sigterm(previous) -> None:
    import signal

    if previous is not None:
        try:
            signal.signal(signal.SIGTERM, previous)
        except (ValueError, OSError):
            pass


if __name__ == "__main__":
    sys.exit(main())
