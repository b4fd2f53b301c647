"""The argument parser of ``mobile-ik`` (the CLI reference of the documentation is generated
from it)."""

from __future__ import annotations

import argparse

from .. import __version__
from . import commands

#: The help of ``--no-continuation``.
CONTINUATION_HELP = (
    "solve every target on its own; by default the targets are solved from their neighbours' "
    "solutions on the shared level, the full solve only where that fails (docs/guide/batch.md)"
)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``mobile-ik``."""
    parser = argparse.ArgumentParser(
        prog="mobile-ik",
        description="Extended-Jacobian inverse kinematics for nonholonomic mobile manipulators.",
    )
    parser.add_argument("--version", action="version", version=f"mobile-ik {__version__}")
    debug_help = "on an internal error, print the traceback"
    parser.add_argument("--debug", action="store_true", help=debug_help)
    # also accepted after the command (``mobile-ik solve p.toml --debug``)
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--debug", action="store_true", default=argparse.SUPPRESS, help=debug_help)
    sub = parser.add_subparsers(dest="command", required=True)
    p_solve = sub.add_parser("solve", parents=[common], help="solve a TOML problem file")
    p_solve.add_argument("file", help="problem file (TOML)")
    p_solve.add_argument("--json", action="store_true", help="print the result as JSON")
    p_solve.add_argument("--out", metavar="RESULT.json", help="write the result file")
    p_solve.add_argument("--quiet", action="store_true", help="no progress on stderr")
    p_solve.add_argument("--view", action="store_true", help="play the solution in a live meshcat viewer")
    p_solve.add_argument("--html", metavar="OUT.html", help="write a standalone HTML playback")
    p_solve.add_argument("--port", type=int, help="port of the live viewer (default: 7000 or the next free)")
    p_solve.set_defaults(run=commands._cmd_solve)
    p_follow = sub.add_parser(
        "follow", parents=[common], help="follow the [path] of a TOML problem file, warm-started"
    )
    p_follow.add_argument("file", help="problem file (TOML) with a [path] table")
    p_follow.add_argument("--json", action="store_true", help="print the path result as JSON")
    p_follow.add_argument("--out", metavar="PATH.json", help="write the path result file")
    p_follow.add_argument("--quiet", action="store_true", help="no progress on stderr")
    p_follow.add_argument("--html", metavar="OUT.html", help="write a standalone HTML playback")
    p_follow.set_defaults(run=commands._cmd_follow)
    p_view = sub.add_parser(
        "view", parents=[common], help="play a result or path result in meshcat (live, or --html for a file)"
    )
    p_view.add_argument("file", help="result or path result file (JSON)")
    p_view.add_argument("--html", metavar="OUT.html", help="write a standalone HTML playback instead")
    p_view.add_argument("--port", type=int, help="port of the live viewer (default: 7000 or the next free)")
    p_view.add_argument(
        "--duration",
        type=float,
        metavar="SECONDS",
        help="play the motion in this many seconds (an exported motion's duration: its timing; default 4)",
    )
    p_view.add_argument(
        "--time-law", choices=("linear", "rest"), help="the time law of the motion clip, as export's"
    )
    p_view.add_argument(
        "--package-dir",
        action="append",
        default=[],
        metavar="DIR",
        help="a folder the result's meshes may be read from (package://NAME/… as DIR/NAME/…); repeatable",
    )
    p_view.set_defaults(run=commands._cmd_view)
    p_verify = sub.add_parser(
        "verify", parents=[common], help="re-check a saved result by an independent integration"
    )
    p_verify.add_argument("file", help="result file (JSON)")
    p_verify.add_argument("--json", action="store_true", help="print the re-checked result as JSON")
    p_verify.set_defaults(run=commands._cmd_verify)
    p_plot = sub.add_parser(
        "plot", parents=[common], help="paper-style figure of a result or path result (PNG, SVG or PDF)"
    )
    p_plot.add_argument("file", help="result or path result file (JSON)")
    p_plot.add_argument("-o", "--output", required=True, metavar="FIG.png", help="figure file")
    p_plot.set_defaults(run=commands._cmd_plot)
    p_batch = sub.add_parser(
        "batch", parents=[common], help="solve a problem file for many targets or start states (JSON Lines)"
    )
    p_batch.add_argument("file", help="problem file (TOML)")
    p_batch.add_argument("--targets", required=True, metavar="T.csv|T.npy", help="targets x, y, z: one a row")
    p_batch.add_argument("--starts", metavar="S.csv|S.npy", help="platform start states q0: one a row")
    p_batch.add_argument(
        "--out", metavar="RESULTS.jsonl|.parquet", help="write the results here (default: stdout, JSON Lines)"
    )
    p_batch.add_argument(
        "--workers",
        type=int,
        help="local worker processes (default: the idle cores, serial below 256 inputs; 1: serial)",
    )
    p_batch.add_argument("--scheduler", metavar="ADDRESS", help="solve on a Dask cluster (tcp://host:port)")
    p_batch.add_argument("--quiet", action="store_true", help="no progress bar on stderr")
    p_batch.add_argument(
        "--no-verify",
        action="store_true",
        help="do not re-check each result by an independent integration (by default every one is; "
        "the records' verified errors are then null and the summary says so)",
    )
    p_batch.add_argument(
        "--full",
        action="store_true",
        help="write each input's whole result (its problem, histories and iterates), as `solve --json` "
        "does; by default a header holds the problem once and each record what a user needs of its input",
    )
    p_batch.add_argument("--no-continuation", action="store_true", help=CONTINUATION_HELP)
    p_batch.set_defaults(run=commands._cmd_batch)
    p_reach = sub.add_parser(
        "reach",
        parents=[common],
        help="solve a grid of targets from the start: where it converges, a heat map",
    )
    p_reach.add_argument("file", help="problem file (TOML)")
    p_reach.add_argument(
        "--grid", required=True, metavar='"x0:x1:nx, y0:y1:ny, z"', help="targets: nx × ny points at height z"
    )
    p_reach.add_argument("--out", metavar="MAP.png|.svg|.pdf|.json", help="write the heat map (or its data)")
    p_reach.add_argument("--json", action="store_true", help="print the map's data as JSON")
    p_reach.add_argument(
        "--workers",
        type=int,
        help="local worker processes (default: the idle cores, serial below 256 inputs; 1: serial)",
    )
    p_reach.add_argument("--scheduler", metavar="ADDRESS", help="solve on a Dask cluster (tcp://host:port)")
    p_reach.add_argument("--quiet", action="store_true", help="no progress bar on stderr")
    p_reach.add_argument("--no-continuation", action="store_true", help=CONTINUATION_HELP)
    p_reach.set_defaults(run=commands._cmd_reach)
    p_export = sub.add_parser(
        "export",
        parents=[common],
        help="write the motion of a result: t, q(t), u(t), x(t), their rates, wheels, tool pose",
    )
    p_export.add_argument("file", help="result or path result file (JSON)")
    p_export.add_argument(
        "--samples", type=int, default=101, metavar="N", help="times on [0, T] (2 to 100000)"
    )
    p_export.add_argument("--out", required=True, metavar="MOTION.csv|.json|.yaml", help="motion file")
    p_export.add_argument(
        "--format",
        choices=("csv", "json", "ros2-yaml"),
        help="the file's format (default: by the suffix; ros2-yaml: a JointTrajectory and the base's "
        "TwistStamped commands, extra 'ros')",
    )
    p_export.add_argument(
        "--duration", type=float, metavar="SECONDS", help="the motion's duration (default: the horizon T)"
    )
    p_export.add_argument(
        "--time-law",
        choices=("linear", "rest"),
        help="linear (the default for a result) or rest: at rest at both ends (the default over a path)",
    )
    p_export.add_argument(
        "--fit-limits",
        action="store_true",
        help="the least duration that keeps every limit: [platform] max_speed, max_turn_rate, "
        "max_steering_rate, the URDF's velocity limits, [arm] max_acceleration",
    )
    p_export.add_argument("--no-check", action="store_true", help="export a result that does not verify")
    p_export.set_defaults(run=commands._cmd_export)
    p_list = sub.add_parser("list", parents=[common], help="list the registered platforms and maps")
    p_list.set_defaults(run=commands._cmd_list)
    return parser
