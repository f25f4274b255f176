"""The ``ocp`` command line: every subcommand, option, default and help text (see :mod:`ocp.cli`).

Every numeric option is checked as it is parsed, by its ``type=`` function (finite, in range,
an integer where one is meant, within a C ``int``), and :func:`check_arguments` checks the
output paths that need no spec: a bad argument is refused with exit 2 and one line naming the
flag and what was expected, before any spec is read or any folder touched.
"""
from __future__ import annotations

import argparse
import math
import os
import sys

from ocp import methods
from ocp.spec.solvers import solver_names

#: The largest integer option: a C ``int`` (what the solvers and NumPy sizes take without wrapping).
INT_MAX = 2**31 - 1
#: The most drawn frames per second of task time (more than the grid has are the grid).
MAX_FPS = 1e6


class _Formatter(argparse.ArgumentDefaultsHelpFormatter):
    """Shows every option's default, unless its help already says it in words."""

    def _get_help_string(self, action):
        if action.default in (None, [], argparse.SUPPRESS) or "default" in (action.help or ""):
            return action.help
        return super()._get_help_string(action)


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line naming the option (exit 2), not the usage,
    and that answers a mistyped flag with the closest flag of its subcommand."""

    argv: list[str] = []  # the arguments being parsed (the subcommands' parsers see them too)

    def parse_args(self, args=None, namespace=None):
        _Parser.argv = list(sys.argv[1:] if args is None else args)
        return super().parse_args(args, namespace)

    def error(self, message):
        from ocp.core.names import printable

        prog, unknown = _unknown_flags(self, _Parser.argv)
        if message.startswith("unrecognized arguments:"):
            words = message.split(" ")
            message = " ".join(f"{w} ({unknown[w]})" if unknown.get(w) else w for w in words)
        elif unknown:
            message = "; ".join(f"unrecognized argument {flag}{f' ({hint})' if hint else ''}"
                                for flag, hint in unknown.items()) + f"; {message}"
        self.exit(2, f"{self.prog}: error: {printable(message)} (see {prog} --help)\n")


def _unknown_flags(parser: argparse.ArgumentParser, argv: list[str]) -> tuple[str, dict[str, str]]:
    """The prog of the subcommand ``argv`` names (else ``parser``'s), and the flags of ``argv``
    that none of its options takes, each with a hint naming the closest flag (``difflib``; ""
    when none is close), for an error raised by ``parser`` (the top one or a subcommand's)."""
    import difflib

    sub = next((a for a in parser._actions if isinstance(a, argparse._SubParsersAction)), None)
    if sub is not None:  # the top parser: the subcommand named in argv holds the options
        name = next((w for w in argv if w in sub.choices), None)
        if name is None:
            return parser.prog, {}
        parser = sub.choices[name]


    flags = [o for a in parser._actions for o in a.option_strings]
    out = {}
    for word in argv[:argv.index("--")] if "--" in argv else argv:
        flag = word.split("=", 1)[0]
        if not flag.startswith("-") or flag == "-" or _is_number(flag) or any(f.startswith(flag) for f in flags):
            continue
        close = difflib.get_close_matches(flag, flags, n=1, cutoff=0.6)
        out[word] = f"did you mean {close[0]}?" if close else ""
    return parser.prog, out


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def number(lo: float = -math.inf, hi: float = math.inf, lo_open: bool = False, what: str = "a finite number"):
    """An argparse ``type=``: a finite float in [lo, hi] (``lo_open``: lo excluded)."""
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        if not math.isfinite(value) or not (value > lo if lo_open else value >= lo) or value > hi:
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}")
        return value
    parse.__name__ = "number"
    return parse


def integer(lo: int, hi: int = INT_MAX, what: str = "an integer"):
    """An argparse ``type=``: a decimal integer in [lo, hi] (never more than a C int)."""
    def parse(text: str) -> int:
        digits = text.strip().lstrip("+-")
        try:
            value = int(text) if digits.isdigit() and len(digits) <= 20 else None
        except ValueError:
            value = None
        if value is None or not lo <= value <= hi:
            raise argparse.ArgumentTypeError(f"expected {what} in [{lo}, {hi}], got {text!r}")
        return value
    parse.__name__ = "integer"
    return parse


def check_arguments(args) -> None:
    """The checks of the output paths that need no spec, right after parsing (SpecError naming
    the flag): an animation or video file that names an existing folder, a video's suffix."""
    from ocp.errors import SpecError
    from ocp.core.names import printable

    for flag, dest in (("--out", "out"), ("--video", "video")):
        path = getattr(args, dest, None)
        if args.command != "animate" or not path:
            continue
        if os.path.isdir(path):
            raise SpecError(flag, f"expected a file to write, got the existing folder {printable(path)!r}")
    if args.command == "animate" and args.video:
        suffix = os.path.splitext(args.video)[1].lower()
        if suffix not in (".gif", ".mp4"):
            raise SpecError("--video", f"expected a .gif or .mp4 file, got {printable(args.video)!r}")


def _solver_option(text: str) -> tuple[str, object]:
    key, sep, value = text.partition("=")
    if not sep or not key.strip():
        raise argparse.ArgumentTypeError(f"expected KEY=VALUE (e.g. ipopt.max_iter=200), got {text!r}")
    if len(value.strip().lstrip("+-")) > 400 and value.strip().lstrip("+-").isdigit():
        raise argparse.ArgumentTypeError(f"expected a value of at most 400 digits, got {len(value):,} characters")
    for kind in (int, float):
        try:
            return key.strip(), kind(value)
        except ValueError:
            pass
    return key.strip(), value


def _budget(text: str) -> str:
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not value > 0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"expected a positive number of GB, got {text!r}")
    return text


def _parser() -> argparse.ArgumentParser:
    p = _Parser(prog="ocp", formatter_class=_Formatter,
                                description="Nominals of multi-arm robots gripping an elastic object",
                                epilog="exit codes: 0 ok; 1 failed or not 'solved'; 2 bad spec, arguments "
                                "or output folder; 3 output folder in use; 130/143 interrupted")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    def add(name, help_):
        return sub.add_parser(name, help=help_, description=help_, formatter_class=_Formatter)

    def spec_arg(parser):
        parser.add_argument("spec", help="the spec file (YAML), see docs/spec.md")

    def budget_arg(parser):
        parser.add_argument("--memory-budget", type=_budget, metavar="GB",
                            help="memory budget of the size check at load, in GB (sets "
                            "OCP_MEMORY_BUDGET_GB; default: the spec layer's)")

    def solver_args(parser):
        parser.add_argument("--solver", choices=solver_names(),
                            help="collocation solver (default: the spec's collocation.solver)")
        parser.add_argument("--solver-option", type=_solver_option, action="append", default=[],
                            metavar="KEY=VALUE", help="a solver option merged into the spec's "
                            "collocation.solver_options and checked like it (repeatable; e.g. "
                            "ipopt.max_iter=200) (default: none)")
        parser.add_argument("--no-joints", action="store_true",
                            help="skip inverse kinematics and torques")
        parser.add_argument("--verbose", action="store_true", help="show the solver's iteration log, "
                            "and a log line per stage on stderr instead of the updating line")
        quiet_arg(parser)

    def quiet_arg(parser):
        parser.add_argument("--quiet", action="store_true",
                            help="no progress on stderr (shown only when stderr is a terminal)")

    def progress_args(parser):
        parser.add_argument("--verbose", dest="log_stages", action="store_true",
                            help="a log line per stage on stderr instead of the updating line")
        quiet_arg(parser)

    s = add("solve", "compute the nominal of a spec and write CSV/NPZ/JSON and plots")
    spec_arg(s)
    s.add_argument("--method", choices=methods.names(), default="book", help="the method")
    s.add_argument("--out", required=True, metavar="DIR",
                   help="output folder, replaced whole by this run (required)")
    solver_args(s)
    s.add_argument("--no-plots", action="store_true", help="write no figures")
    s.add_argument("--animate", action="store_true",
                   help="also write DIR/animation.html (see `ocp animate`)")
    budget_arg(s)
    c = add("compare", "solve with both methods and write a difference table and overlay plots")
    spec_arg(c)
    c.add_argument("--out", required=True, metavar="DIR",
                   help="output folder (book/, collocation/, comparison.*), replaced whole (required)")
    solver_args(c)
    c.add_argument("--no-simulation", action="store_true",
                   help="leave out the row 'realizable' (each run's forward simulation, as `ocp simulate`)")
    c.add_argument("--kp", type=number(0.0, what="a finite number >= 0"), default=0.0,
                   help="the row 'realizable': joint PD stiffness of the simulation, as `ocp simulate --kp`")
    c.add_argument("--kd", type=number(0.0, what="a finite number >= 0"), default=0.0,
                   help="the row 'realizable': joint PD damping, as `ocp simulate --kd`")
    budget_arg(c)
    si = add("simulate", "forward-simulate arms and object under the nominal torques of a result folder")
    si.add_argument("paths", nargs="+", metavar="[SPEC] DIR",
                    help="a result folder written by `ocp solve` (with joints), optionally after "
                    "the spec it was computed from (default: the run's own copy of its spec); the "
                    "simulation files are added to it")
    si.add_argument("--kp", type=number(0.0, what="a finite number >= 0"), default=0.0,
                    help="joint PD stiffness, N·m/rad (revolute) or N/m (prismatic); 0: open loop")
    si.add_argument("--kd", type=number(0.0, what="a finite number >= 0"), default=0.0,
                    help="joint PD damping, N·m·s/rad (revolute) or N·s/m (prismatic)")
    si.add_argument("--torque-points", type=integer(2, what="an integer number of points per phase"),
                    default=None, metavar="K",
                    help="the book's locally stabilized variant (Steps 4a-7a, 10a-12a): torques from the "
                    "statics at rest (gripping) and the rigid transfer (motion) at K points per phase, a "
                    "cubic spline through them (2: the book's straight line of Step 6a) (default: the "
                    "nominal torques at every sample)")
    si.add_argument("--out", metavar="DIR2", default=None,
                    help="with --torque-points: also write the stabilized motion as a result folder of "
                    "its own (method book-stabilized), replaced whole (default: none)")
    si.add_argument("--tolerance", type=number(0.0, lo_open=True, what="a finite positive number"), default=1e-3,
                    help="largest deviation from the nominal (m or rad) the verdict accepts")
    si.add_argument("--engine", choices=("pinocchio", "mujoco"), default="pinocchio",
                    help="rigid-body engine: Pinocchio's ABA with CVODES (simulation.*), or MuJoCo's "
                    "RK4, an independent check compared with both the nominal and the Pinocchio "
                    "simulation (simulation_mujoco.*; needs the 'sim' extra)")
    si.add_argument("--substeps", type=integer(1, what="an integer number of steps"), default=2,
                    help="--engine mujoco: RK4 steps per sample interval of the nominal")
    budget_arg(si)
    progress_args(si)
    an = add("animate", "3-D animation of a result folder: offline HTML, optionally a GIF/MP4")
    an.add_argument("paths", nargs="+", metavar="[SPEC] DIR",
                    help="a result folder written by `ocp solve` (with joints), optionally after "
                    "the spec it was computed from (default: the run's own copy of its spec); "
                    "its simulation.csv is drawn too, the nominal as a ghost")
    an.add_argument("--out", metavar="FILE.html",
                    help="HTML file (default: DIR/animation.html, added to the result folder)")
    an.add_argument("--video", metavar="FILE.gif|FILE.mp4",
                    help="also write a GIF (Pillow) or MP4 (ffmpeg), fixed camera (default: none)")
    rate = an.add_mutually_exclusive_group()
    rate.add_argument("--fps", type=number(0.0, MAX_FPS, lo_open=True, what=f"a finite positive number of at most {MAX_FPS:g}"),
                      help="drawn samples per second of task time (default: 30)")
    rate.add_argument("--samples", type=integer(2, what="an integer number of samples"),
                      help="number of drawn samples, evenly spread (default: by --fps)")
    an.add_argument("--no-simulation", action="store_true", help="ignore DIR/simulation.csv")
    budget_arg(an)
    progress_args(an)
    sw = add("sweep", "nominals of many variants of a spec (grids or a sample of numeric leaves), "
             "a table of figures of merit, on a process pool or Dask; see docs/sweep.md")
    spec_arg(sw)
    sw.add_argument("--set", dest="sets", action="append", required=True, metavar="PATH=VALUES",
                    help="a swept numeric leaf: PATH=a:b:n (n values from a to b) or PATH=a,b,c; "
                    "with --sample, PATH=LOW:HIGH (repeatable; required)")
    sw.add_argument("--sample", metavar="latin:N|random:N",
                    help="N points of the --set box instead of the grid product (default: the product)")
    sw.add_argument("--seed", type=int, default=0, help="the sample's seed")
    sw.add_argument("--method", choices=methods.names(), default="book", help="the method")
    sw.add_argument("--out", required=True, metavar="DIR",
                    help="the sweep folder; a rerun into it skips the variants already done (required)")
    engine = sw.add_mutually_exclusive_group()
    engine.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="run on a Dask scheduler's workers (default: a local process pool)")
    engine.add_argument("--dask", choices=("local",), help="run on a Dask LocalCluster on the loopback (default: a local process pool)")
    sw.add_argument("--workers", type=int, metavar="N",
                    help="local worker processes (default: the number of cores)")
    sw.add_argument("--keep", choices=("nominals",), help="also write each variant's full nominal "
                    "into DIR/nominals/<key>/ (default: the table only)")
    sw.add_argument("--solver", choices=solver_names(), help="collocation solver (default: the spec's)")
    sw.add_argument("--solver-option", type=_solver_option, action="append", default=[],
                    metavar="KEY=VALUE", help="a solver option merged into every variant's "
                    "collocation.solver_options (repeatable) (default: none)")
    budget_arg(sw)
    progress_args(sw)
    se = add("sensitivity", "the nominal and its derivatives in spec parameters (masses, stiffnesses, "
             "offsets, profile numbers): sensitivity.csv, band figures, the torque ranking")
    spec_arg(se)
    se.add_argument("--wrt", action="append", default=[], metavar="PATH",
                    help="a spec leaf to differentiate in, e.g. object.mass or "
                    "'elastic.connections[0].stiffness' (repeatable) (default: the spec's sensitivity.wrt)")
    se.add_argument("--delta", type=number(0.0, lo_open=True, what="a finite positive fraction"), default=None,
                    help="δp of the bands and the ranking, a fraction of each value (default: the spec's "
                    "sensitivity.delta, 0.1)")
    se.add_argument("--method", choices=methods.names(), default="collocation", help="the method")
    se.add_argument("--out", required=True, metavar="DIR",
                    help="output folder, replaced whole by this run (required)")
    solver_args(se)
    se.add_argument("--no-plots", action="store_true", help="write no figures")
    budget_arg(se)
    v = add("validate", "check a spec file")
    spec_arg(v)
    budget_arg(v)
    re_ = add("reach", "inverse kinematics of every arm along the task before solving: reachability, "
              "nearest joint limit, manipulability, a suggested q_guess (docs/arms.md)")
    spec_arg(re_)
    re_.add_argument("--stride", type=integer(1, what="an integer number of samples"), default=None,
                     metavar="K", help="check every K-th sample of the spec's grid and the last "
                     "(default: the smallest K that keeps at most 200 per arm)")
    re_.add_argument("--verbose", action="store_true", help="also a row per joint")
    budget_arg(re_)
    add("schema", "print the JSON Schema of a spec")
    pl = add("plot", "(re)draw the figures of a result folder")
    pl.add_argument("dir", help="a result folder written by `ocp solve`")
    pl.add_argument("--book", action="store_true",
                    help="write the book's Figs. 27-31 (fig27.png ... fig31.png) instead, for a run of the "
                    "book example's shape (a line, two contacts with arms, gripping then motion); Fig. 29 "
                    "simulates the gripping open loop (default: the run's usual figures)")
    progress_args(pl)
    from ocp.cli.export import export_arguments

    export_arguments(add("export", "a result folder's nominal for ROS 2: a rosbag2 of joint states, "
                         "wrenches and TF, or one JointTrajectory YAML per arm; see docs/ros2.md"))
    return p
