"""``uneven validate`` and ``uneven export-mjcf``: the MuJoCo subcommands.

:func:`register` adds them to ``uneven``'s parser (:func:`uneven.cli.main.build_parser`).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from uneven.cli.common import add_engine_option
from uneven.core.errors import InputError

#: first-line comment of every file ``export-mjcf`` writes; ``--overwrite`` replaces only such files
MARKER = "written by uneven export-mjcf;"


def cmd_validate(args: argparse.Namespace) -> int:
    """Run the ideal and the real-contact version of a scenario; write validation.json and validation.png."""
    from uneven.cli.common import progress_bar
    from uneven.reports import outdir, outputs
    from uneven.reports.viewer import write_animation
    from uneven.studies.validate import plot, report, validate

    out = Path(args.out)
    outdir.check_target(out, args.overwrite)  # refuse before simulating, not after
    from uneven.scenarios.load import load_scenario

    scenario = load_scenario(args.scenario, list(args.set or []))
    if scenario.resolved.get("model") == "spatial":
        return _validate_spatial(scenario, out, args)

    bars = []

    def progress(label: str):
        update, close = progress_bar(label, args.quiet)
        bars.append(close)
        return update

    try:
        versions = validate(args.scenario, list(args.set or []), progress, engine=args.engine)
    finally:
        for close in bars:
            close()
    data = report(versions)
    with outdir.atomic_directory(out, overwrite=args.overwrite, command="validate") as tmp:
        outputs.write_json(tmp / "validation.json", {**data, "versions_software": outputs.versions(("mujoco",))})
        plot(versions, tmp / "validation.png")
        results = [v.result for v in versions.values()]
        labels = ["ideal support" if v.label == "ideal" else "MuJoCo real contact" for v in versions.values()]
        ideal = versions["ideal"].scenario
        title = (
            f"{ideal.name}: controller {ideal.resolved['controller']['type']}, ideal support (solid) vs MuJoCo "
            "real contact (faded)" + "".join(f", --set {o}" for o in args.set or [])
        )
        write_animation(results, tmp / "animation.html", labels, title)
    for line in data["verdict"]:
        print(line)
    c = data["comparison"]
    print(
        f"real - ideal: max |x_g| {c['max_abs_x_g_difference']:.3e} m, "
        f"max |phi| {c['max_abs_phi_difference']:.3e} rad, "
        f"max |tau| {c['max_abs_torque_difference']:.3e} N m"
    )
    print(f"wrote {out}/: validation.json, validation.png, animation.html")
    return 1 if data["stopped"] else 0


def _validate_spatial(scenario: Any, out: Path, args: argparse.Namespace) -> int:
    """``uneven validate`` on a spatial scenario: the ideal run and MuJoCo's real contact from the same start."""
    from uneven.reports import outdir, outputs, spatial_outputs
    from uneven.studies.run import run
    from uneven.studies.spatial_validate import contact_scene, spatial_plot, spatial_report, validate_spatial

    result = run(scenario, raise_on_failure=False)
    contact_scene(result)  # a support without a real-contact scene: refused before MuJoCo runs
    v = validate_spatial(result)
    data = spatial_report(v)
    with outdir.atomic_directory(out, overwrite=args.overwrite, command="validate") as tmp:
        outputs.write_json(tmp / "validation.json", {**data, "versions_software": outputs.versions(("mujoco",))})
        spatial_plot(v, tmp / "validation.png")
        spatial_outputs.write_run(result, tmp / "ideal")
    d = data["departure"]
    if data["real_contact"]["diverged_at_s"] is not None:
        print(
            f"real contact: MuJoCo's step was unstable at t = {data['real_contact']['diverged_at_s']:.4f} s "
            "(mjWARN_BADQACC) and the run stopped there; compared up to that time"
        )
    print(
        f"real contact - ideal: max |board tilt| {d['board_tilt_rad']:.3e} rad, max |CoM| {d['com_m']:.3e} m, "
        f"max |base position| {d['base_position_m']:.3e} m, max base orientation {d['base_orientation_rad']:.3e} rad"
    )
    print(f"wrote {out}/: validation.json, validation.png, ideal/")
    stopped = data["ideal"]["failure"] is not None or data["real_contact"]["diverged_at_s"] is not None
    return 1 if stopped else 0


def _written(path: Path) -> bool:
    """Whether ``path`` is an MJCF file export-mjcf wrote and nobody edited since (its first line's hash)."""
    from uneven.core.files import is_signed

    return is_signed(path, MARKER)


def cmd_export_mjcf(args: argparse.Namespace) -> int:
    """Write a scenario's MJCF (idealised support, or the real-contact scene)."""
    from uneven.core.files import signed_text
    from uneven.model.planar_mjcf import contact_mjcf, ideal_mjcf, viewing_extras
    from uneven.reports import outdir
    from uneven.scenarios.build import build
    from uneven.scenarios.load import load_scenario
    from uneven.supports import JointedToe
    from uneven.supports.registry import make_support

    overrides = list(args.set or [])
    if args.real_contact:
        overrides += ["plant=mujoco", "contact.model=real"]
    path = Path(args.file)
    outdir.check_file_target(path, args.overwrite, _written)
    sc = load_scenario(args.scenario, overrides)
    r = sc.resolved
    if args.real_contact:
        if r["support"]["type"] not in ("rotating-surface", "jointed-toe"):
            raise InputError(sc.source, "support.type", r["support"]["type"], "rotating-surface or jointed-toe")
        qpos, qvel, by_name = contact_initial_state(sc)
        xml = contact_mjcf(sc.robot, r["support"], r["contact"], r["contact"]["timestep"], initial=by_name)
    else:
        support = make_support(r["support"])
        heel = support.heel_in_foot() if isinstance(support, JointedToe) else None
        setup = build(sc)
        xml = ideal_mjcf(sc.robot, sc.control_period / r["substeps"], heel, initial=setup.q0)
        qpos, qvel = setup.q0, setup.v0
    xml = viewing_extras(xml, sc.robot, qpos, qvel)
    outdir.check_file_target(path, args.overwrite, _written)  # again: it may have appeared meanwhile
    header = f"<!-- {MARKER} {{sha256}} of the lines below; replaced only when asked (its overwrite option) -->"
    outdir.write_file_atomic(path, signed_text(header, f"{xml}\n"))
    print(f"wrote {path} ({'real-contact scene' if args.real_contact else 'idealised support'}, robot {sc.robot.name})")
    return 0


def contact_initial_state(sc: Any) -> tuple[Any, Any, dict[str, float]]:
    """``qpos``, ``qvel`` of the real-contact scene at the initial state, resting on its support; ``qpos`` by joint."""
    import numpy as np

    from uneven.scenarios.build import build
    from uneven.simulation.plants.base import PlantState
    from uneven.simulation.plants.mujoco_plant import MujocoContactPlant

    setup = build(sc)
    plant = MujocoContactPlant(setup.model, sc.resolved["support"], sc.resolved["contact"])
    plant.reset(PlantState(setup.q0, setup.v0, setup.mode0), np.zeros(sc.robot.n_joints))
    m, qpos = plant.mj, plant.data.qpos.copy()
    by_name = {m.joint(i).name: float(qpos[m.joint(i).qposadr[0]]) for i in range(m.njnt)}
    return qpos, plant.data.qvel.copy(), by_name


def register(sub: Any) -> None:
    """Add ``validate`` and ``export-mjcf`` to the subcommand parser ``sub``."""
    from uneven.cli.common import EXIT_CODES, OUTPUT_RULE, add_output_options

    p = sub.add_parser(
        "validate",
        help="ideal support vs MuJoCo real contact, side by side: validation.json, validation.png",
        description="Run a scenario with its ideal support and with MuJoCo real contact (rotating surface -> "
        "rocking board, jointed toe -> step edge), the controller unchanged, and write DIR/validation.json, "
        "DIR/validation.png and DIR/animation.html (both runs overlaid). DIR is replaced only when everything "
        "was written. " + OUTPUT_RULE + ".",
        epilog=EXIT_CODES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("scenario", help="rotating-surface, jointed-toe, or a scenario file with one of those supports")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    p.add_argument(
        "--set",
        action="append",
        metavar="KEY=VALUE",
        help="override a scenario key for both versions, e.g. --set contact.friction=0.3",
    )
    add_engine_option(p, " of the ideal run")
    add_output_options(p)
    p.set_defaults(func=cmd_validate)

    p = sub.add_parser(
        "export-mjcf",
        help="write a scenario's robot and support as MJCF (open it in MuJoCo's viewer)",
        description="Write the MJCF of a scenario's robot and support to FILE (a temporary file renamed into "
        "place, so a failure leaves no partial file), with a keyframe `initial` at the scenario's initial state "
        "and one motor per joint (ctrl = torque [N m], ctrlrange = the torque limit). In both scenes the "
        "default configuration qpos0 is the initial state (with real contact: resting on its support), so "
        "MuJoCo's viewer opens on the standing robot. An existing FILE is replaced only with --overwrite, and "
        "only if uneven wrote it (its first line says so).",
        epilog=EXIT_CODES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("scenario", help="built-in scenario name or scenario file")
    p.add_argument("file", help="MJCF file to write")
    p.add_argument(
        "--real-contact", action="store_true", help="the real-contact scene instead of the idealised support"
    )
    p.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a scenario key")
    p.add_argument("--overwrite", action="store_true", help="replace FILE if an earlier export-mjcf wrote it")
    p.set_defaults(func=cmd_export_mjcf)
