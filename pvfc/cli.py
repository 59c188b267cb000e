"""The ``pvfc`` command: run a scenario, save its arrays and figures, print a summary.

pvfc run                      # Section V's two-task example, the default
pvfc run two-task --mode sampled --rate 500 --out run.npz --plot figs/
pvfc run contour-speed --plant exact   # Section VI, PVFC vs DCCL at 1, 2, 3 rad/s
pvfc run outage --speed 2 --html outage.html   # the meshcat animation as a standalone page
pvfc run custom --urdf my_robot.urdf
pvfc run custom --config scenario.toml
pvfc list
"""

from __future__ import annotations

import argparse
import inspect
import sys
import time
from pathlib import Path

from .errors import PVFCError

DEFAULT_FOLDER = Path("pvfc-out")


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``pvfc`` console script."""
    from .experiments import SCENARIOS

    parser = argparse.ArgumentParser(
        prog="pvfc", description="Passive Velocity Field Control (Li & Horowitz 1999)"
    )
    commands = parser.add_subparsers(dest="command", required=True)
    run = commands.add_parser("run", help="run a scenario")
    run.add_argument(
        "scenario", nargs="?", default="two-task", choices=sorted(SCENARIOS), help="default: two-task"
    )
    run.add_argument("--out", type=Path, help=f"arrays as .npz (default {DEFAULT_FOLDER}/SCENARIO.npz)")
    run.add_argument(
        "--plot", type=Path, help=f"folder for the PNG figures (default {DEFAULT_FOLDER}/SCENARIO/)"
    )
    run.add_argument("--no-plot", action="store_true", help="skip the figures")
    run.add_argument("--html", type=Path, help="write the meshcat animation as a standalone HTML page")
    run.add_argument("--duration", type=float, help="simulated time [s]")
    run.add_argument("--mode", choices=("adaptive", "sampled"), help="integration mode (default adaptive)")
    run.add_argument("--rate", type=float, dest="control_rate", help="sampled mode's controller rate [Hz]")
    run.add_argument("--energy", type=float, help="Ē [J]")
    run.add_argument(
        "--flywheel-update",
        choices=("energy-consistent", "explicit"),
        help="sampled mode: how the flywheel is advanced between samples (default energy-consistent)",
    )
    run.add_argument(
        "--plant",
        choices=("pinocchio", "mujoco", "arm", "exact"),
        help="two-task: pinocchio (default) or mujoco (sampled mode); Section VI: arm (default: friction, "
        "mismatch, limits) or exact",
    )
    run.add_argument("--speed", type=float, help="outage: the commanded contouring speed ω_d [rad/s]")
    run.add_argument(
        "--desired-speed",
        type=float,
        help="panda-circle, ur5-circle: the commanded contouring speed ω_d [rad/s]",
    )
    run.add_argument("--config", type=Path, help="custom: a TOML scenario file")
    run.add_argument("--urdf", help="custom: a URDF file to drive")
    run.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    commands.add_parser("list", help="list the scenarios")
    args = parser.parse_args(argv)

    if args.command == "list":
        for name, fn in sorted(SCENARIOS.items()):
            print(f"{name:14s} {(inspect.getdoc(fn) or '').splitlines()[0]}")
        return 0

    scenario = SCENARIOS[args.scenario]
    accepted = inspect.signature(scenario).parameters
    options = {
        key: value
        for key, value in {
            "duration": args.duration,
            "mode": args.mode,
            "control_rate": args.control_rate,
            "energy": args.energy,
            "flywheel_update": args.flywheel_update,
            "plant": args.plant,
            "speed": args.speed,
            "desired_speed": args.desired_speed,
            "config": args.config,
            "urdf": args.urdf,
        }.items()
        if value is not None
    }
    unknown = sorted(
        set(options)
        - set(accepted)
        - ({"duration", "mode", "control_rate"} if "overrides" in accepted else set())
    )
    if unknown:
        parser.error(f"scenario {args.scenario!r} does not take {', '.join('--' + u for u in unknown)}")
    if args.scenario == "custom" and "config" not in options and "urdf" not in options:
        parser.error("custom needs --urdf PATH or --config FILE.toml")
    started = time.perf_counter()
    try:
        output = scenario(progress=not args.no_progress, **options)
    except PVFCError as err:
        print(f"pvfc: error: {err}", file=sys.stderr)
        return 2
    elapsed = time.perf_counter() - started
    out = args.out or DEFAULT_FOLDER / f"{args.scenario}.npz"
    output.save(out)
    print("\n".join(output.summary))
    print(f"  wall time {elapsed:.2f} s ({output.result.t[-1] / elapsed:.1f}× real time)")
    print(f"  arrays: {out}")
    for path in output.save_text(out.parent):
        print(f"  table: {path}")
    if args.html:
        print(f"  animation: {output.save_html(args.html)}")
    if not args.no_plot:
        for path in output.plot(args.plot or DEFAULT_FOLDER / args.scenario):
            print(f"  figure: {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
