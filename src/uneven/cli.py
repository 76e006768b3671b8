"""The ``uneven`` command: one function per subcommand.

Exit codes: see :data:`EXIT_CODES` (also in ``uneven --help`` and the README).
"""

from __future__ import annotations

import argparse
import math
import signal
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any, NoReturn

from uneven.cli_options import add_engine_option, engine_overrides
from uneven.errors import FileSystemError, SimulationError, UnevenError
from uneven.interrupts import signal_number, sigterm_as_interrupt

UNITS_HELP = """\
units: SI throughout (m, s, kg, N m, rad) in files written and in the Python API;
scenario keys ending in _deg are degrees, _deg_s degrees per second.
"""

#: exit codes of every subcommand
EXIT_CODES = """\
exit codes: 0 done; 1 a simulation stopped before the end (fell, diverged, ...;
run: its rows up to the stop are written and run.json says when, where and why;
validate: both versions written, the verdict says which stopped, when and why;
reproduce: a claim of the paper does not hold); 2 bad input or a refused output
path (file, key, value, name; --out holding other files); 3 the file system
refused (parent is a file, read-only, disk full: the path and the reason are
printed; nothing partial is left); 130 Ctrl-C, 143 SIGTERM (nothing partial is
left; a sweep keeps its finished rows and --resume completes it).
"""

OUTPUT_RULE = (
    "uneven never deletes or overwrites a file it did not write: DIR must be new or empty, or hold an "
    "earlier uneven output and --overwrite be given (files not listed in DIR/uneven-manifest.json are never replaced)"
)


def progress_bar(total_label: str, quiet: bool) -> tuple[Callable[[int, int], None] | None, Callable[[], None]]:
    """Progress over the control periods of a run on stderr (see :mod:`uneven.progress`), and its closer."""
    if quiet:
        return None, lambda: None
    from uneven.progress import progress

    bar: dict[str, Any] = {}

    def update(k: int, n: int) -> None:
        if "bar" not in bar:
            bar["bar"] = progress(total_label, n + 1, "period")
        bar["bar"].update(1)

    def close() -> None:
        if "bar" in bar:
            bar["bar"].close()

    return update, close


def package_version() -> str:
    """The installed distribution's version (``importlib.metadata``), e.g. ``0.1.0``."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("uneven")
    except PackageNotFoundError:  # running from a source tree that was never installed
        from uneven import __version__

        return f"{__version__} (not installed)"


# --- list ---------------------------------------------------------------------
def cmd_list(args: argparse.Namespace) -> int:
    """Print the built-in robots and scenarios."""
    from uneven.robot import builtin_robots, load_robot
    from uneven.scenario import builtin_scenarios, load_scenario

    print("robots:")
    for name in builtin_robots():
        robot = load_robot(name)
        print(f"  {name:22s} {robot.description}")
    print("scenarios:")
    for name in builtin_scenarios():
        try:
            description = load_scenario(name).resolved["description"]
        except UnevenError as exc:  # e.g. a URDF robot without example-robot-data installed
            description = f"(unavailable here: {exc})"
        print(f"  {name:22s} {description}")
    return 0


# --- keys ---------------------------------------------------------------------
def cmd_keys(args: argparse.Namespace) -> int:
    """Print every scenario key with its unit and default."""
    from uneven.scenario import REQUIRED, SCHEMA

    for section, fields in SCHEMA.items():
        print(f"[{section or 'top level'}]")
        for key, f in fields.items():
            if f.default is REQUIRED:
                default = " (required)"
            elif f.default is None:
                default = ""  # the doc says where the default comes from
            else:
                default = f" (default {f.default!r})"
            print(f"  {key:18s} {f.doc}{default}")
    print("[initial.solve] (optional)")
    print("  free               joint names whose initial angles are solved")
    print("  com_x              CoM x position to meet [m]")
    print("  link_angles_deg    table: link name -> absolute angle from +x to meet [deg]")
    return 0


# --- run ----------------------------------------------------------------------
def format_summary(result: Any, out: Path | None) -> str:
    """One screen on a finished run."""
    from uneven.scenario import Scenario

    sc: Scenario = result.scenario
    r, s = sc.resolved, result.summary
    traj = result.trajectory
    lines = [
        f"scenario {sc.name}: robot {sc.robot.name} ({sc.robot.n_joints} joints), support {r['support']['type']}, "
        f"controller {r['controller']['type']}, plant {r['plant']}",
        f"simulated {s['duration_simulated']:.3f} s: {len(traj.t)} samples every {sc.control_period:g} s, "
        f"{r['substeps']} RK4 substeps, {r['engine']} engine, {result.wall_time:.3f} s wall",
    ]
    fin = s["final"]
    parts = [f"x_g - x_gd = {fin['x_g_error']:+.3e} m"] if "x_g_error" in fin else []
    if "phi_error" in fin:
        parts.append(f"phi - phi_d = {math.degrees(fin['phi_error']):+.3e} deg")
    if "phi_change" in fin:
        parts.append(f"phi change = {math.degrees(fin['phi_change']):+.6f} deg")
    if "knee_error" in fin:
        parts.append(f"knee = {math.degrees(fin['knee_error']):+.3e} deg")
    if "max_abs_joint_velocity" in fin:
        parts.append(f"max |dtheta| = {fin['max_abs_joint_velocity']:.2e} rad/s")
    lines.append("final: " + (", ".join(parts) or "no sample"))
    settle = ", ".join(f"{k} {'never' if v is None else f'{v:.3f} s'}" for k, v in s["settling_time"].items())
    lines.append(f"settling time: {settle}")
    for event in traj.events:
        extra = ""
        if "impulse" in event.info:
            extra = " impulse " + ", ".join(f"{k} {v:.4g}" for k, v in event.info["impulse"].items()) + " N s"
        lines.append(
            f"event: {event.name} at t = {event.time:.9f} s ({event.mode_before} -> {event.mode_after}){extra}"
        )
    header = ("peak |tau| [N m]", "steady tau [N m]", f"change last {r['recovery']['window']:g} s", "saturated [s]")
    lines.append(f"{'joint':10s} {header[0]:>17s} {header[1]:>17s} {header[2]:>18s} {header[3]:>14s}")
    for name, j in s.get("joints", {}).items():
        lines.append(
            f"{name:10s} {_num(j['peak_abs_tau'])} {_num(j['steady_torque'])} {j['torque_change_last']:18.2e} "
            f"{j['saturation_time']:14.3f}"
        )
    if s.get("failure"):
        f = s["failure"]
        lines.append(f"stopped: {f['reason']} at t = {f['time']:.6f} s: {f['quantity']} at {f['where']}: {f['detail']}")
    lines.append(f"recovered: {'yes' if s['recovered'] else 'no'}")
    if out is not None:
        lines.append(f"wrote {out}/: timeseries.csv, run.json, figure.png, snapshots.png, animation.html")
    return "\n".join(lines)


def _num(x: float) -> str:
    """A torque in a 17-character column: fixed point, or exponent form when too large for it."""
    return f"{x:17.4f}" if abs(x) < 1e9 else f"{x:17.4e}"


def cmd_run(args: argparse.Namespace) -> int:
    """Run a scenario and write its outputs."""
    from uneven import outdir, outputs
    from uneven.run import run
    from uneven.scenario import load_scenario

    overrides = list(args.set or [])
    if args.plant:
        overrides.append(f"plant={args.plant}")
    overrides += engine_overrides(args)
    scenario = load_scenario(args.scenario, overrides)
    out = Path(args.out)
    outdir.check_target(out, args.overwrite)  # refuse before simulating, not after
    progress, close = progress_bar(scenario.name, args.quiet)
    try:
        result = run(scenario, progress=progress, raise_on_failure=False)
    finally:
        close()
    if result.error is not None and len(result.trajectory.t) == 0:
        raise result.error  # stopped at the first sample: nothing to write
    # a run that stopped is written too: its rows up to the stop, and why
    outputs.write_run(result, out, overwrite=args.overwrite)
    print(format_summary(result, out))
    if result.error is not None:
        print(f"uneven: simulation stopped ({result.error.reason}): {result.error}", file=sys.stderr)
        return 1
    return 0


# --- reproduce --------------------------------------------------------------------
def cmd_reproduce(args: argparse.Namespace) -> int:
    """Run both paper scenarios into DIR/<scenario>/ and check the paper's claims."""
    from uneven import outdir, outputs
    from uneven.paper import PAPER_SCENARIOS, check_claims, format_claims
    from uneven.run import run

    out = Path(args.out)
    results = {}
    with outdir.atomic_directory(out, overwrite=args.overwrite, command="reproduce") as tmp:
        for name in PAPER_SCENARIOS:
            progress, close = progress_bar(name, args.quiet)
            try:
                results[name] = run(name, engine_overrides(args), progress=progress)
            finally:
                close()
            outputs.write_run(results[name], tmp / name)
            print(format_summary(results[name], out / name))
            print()
        claims = check_claims(results)
        outputs.write_json(tmp / "claims.json", {"claims": claims})
    print(format_claims(claims))
    held = sum(c["holds"] for c in claims)
    print(f"\n{held} of {len(claims)} claims of the paper hold; details in {out}/claims.json")
    return 0 if held == len(claims) else 1


# --- entry point ----------------------------------------------------------------
class Parser(argparse.ArgumentParser):
    """An argument parser whose usage errors are one ``uneven: error:`` line (exit code 2), like every input error."""

    def error(self, message: str) -> NoReturn:
        """Print the problem and where to read the usage on one line, and exit with code 2."""
        sub = self.prog.removeprefix("uneven").strip()
        where = f"{sub}: " if sub else ""
        self.exit(2, f"uneven: error: {one_line(where + message)} (see `{self.prog} --help`)\n")


def add_output_options(p: argparse.ArgumentParser, what: str = "an earlier uneven output in DIR") -> None:
    """``--overwrite`` and ``--quiet``, shared by the subcommands that write outputs."""
    p.add_argument(
        "--overwrite",
        action="store_true",
        help=f"replace {what} (refused if it holds any file no uneven command wrote)",
    )
    p.add_argument(
        "--quiet", action="store_true", help="no progress (a bar on a terminal, else a line every 10 s or 10%%)"
    )


def one_line(text: str) -> str:
    """``text`` with every control character (a newline in a ``--set`` value, say) escaped, so it is one line."""
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every subcommand."""
    parser = Parser(
        prog="uneven",
        description="Humanoid balance on uneven ground: simulate, control (inertial coupling), compare, map.",
        epilog=UNITS_HELP + EXIT_CODES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"uneven {package_version()}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("list", help="show the built-in robots and scenarios")
    p.set_defaults(func=cmd_list)

    p = sub.add_parser("keys", help="show every scenario key, its unit and default")
    p.set_defaults(func=cmd_keys)

    p = sub.add_parser(
        "run",
        help="run a scenario and write timeseries.csv, run.json, figure.png, snapshots.png, animation.html",
        description="Run a scenario (built-in name or path to a TOML file) and write its outputs into DIR. "
        "DIR is replaced only when everything was written; on any failure it is left as it was. " + OUTPUT_RULE + ".",
        epilog=UNITS_HELP
        + EXIT_CODES
        + "timeseries.csv: t [s], x_g [m], dx_g [m/s], phi [rad], dphi [rad/s], theta1..N [rad], "
        "dtheta1..N [rad/s], tau1..N [N m], mode, tau_cmd1..N [N m]; with sensor noise, delay or model error "
        "also meas_err_* (what the controller used minus the truth, units in run.json)",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("scenario", help="built-in scenario name (see `uneven list`) or path to a scenario TOML file")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    p.add_argument(
        "--set",
        action="append",
        metavar="KEY=VALUE",
        help="override a scenario key, e.g. --set controller.kpx=1000 --set initial.phi_deg=91 (see `uneven keys`)",
    )
    p.add_argument(
        "--plant", choices=["pinocchio", "mujoco"], help="engine that integrates the robot (same as --set plant=...)"
    )
    add_engine_option(p)
    add_output_options(p)
    p.set_defaults(func=cmd_run)

    p = sub.add_parser(
        "reproduce",
        help="run both paper scenarios and check the paper's claims (the main job)",
        description="Run rotating-surface and jointed-toe into DIR/<scenario>/ and print, for every claim "
        "of the paper, the measured value and whether it holds (also in DIR/claims.json). " + OUTPUT_RULE + ".",
        epilog=UNITS_HELP + EXIT_CODES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    add_engine_option(p)
    add_output_options(p)
    p.set_defaults(func=cmd_reproduce)

    # subcommands defined next to their code: MuJoCo export/validation, sweeps
    from uneven import animate, mujoco_cli, urdf_cli
    from uneven.ocp import cli as ocp_cli
    from uneven.sweep import cli as sweep_cli

    mujoco_cli.register(sub)
    sweep_cli.register(sub)
    sweep_cli.register_compare(sub)
    animate.register(sub)
    urdf_cli.register(sub)
    ocp_cli.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``uneven`` command; returns the exit code (:data:`EXIT_CODES`)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        with sigterm_as_interrupt():
            return int(args.func(args) or 0)
    except SimulationError as exc:
        print(f"uneven: simulation stopped: {exc}", file=sys.stderr)
        print(
            f"  reason: {exc.reason}\n  time: {exc.time:.6f} s\n  quantity: {exc.quantity}\n"
            f"  where: {exc.where}\n  detail: {exc.detail}",
            file=sys.stderr,
        )
        print("  no output was written", file=sys.stderr)
        return 1
    except FileSystemError as exc:
        print(f"uneven: error: {one_line(str(exc))}", file=sys.stderr)
        return 3
    except UnevenError as exc:  # bad input: file, key, value, name, posture; refused output path
        print(f"uneven: error: {one_line(str(exc))}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # output piped into e.g. `head`
        sys.stderr.close()
        return 0
    except OSError as exc:  # any other file-system refusal: one line with the path and the reason
        print(f"uneven: error: {FileSystemError.from_os(exc, 'write or read')}", file=sys.stderr)
        return 3
    except KeyboardInterrupt as exc:
        signum = signal_number(exc)
        name = "Ctrl-C" if signum == signal.SIGINT else signal.Signals(signum).name
        print(f"uneven: interrupted ({name}); no output was written", file=sys.stderr)
        return 128 + signum


if __name__ == "__main__":
    sys.exit(main())
