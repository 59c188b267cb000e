"""The ``pvfc`` command: run a scenario, save its arrays and figures, print a summary.

pvfc run                      # Section V's two-task example, the default
pvfc run two-task --mode sampled --rate 500 --out run.npz --plot figs/
pvfc run contour-speed --plant exact   # Section VI, PVFC vs DCCL at 1, 2, 3 rad/s
pvfc run outage --speed 2 --html outage.html   # the meshcat animation as a standalone page
pvfc run custom --urdf my_robot.urdf
pvfc run custom --config scenario.toml
pvfc hardware franka --address 127.0.0.1 --duration 30 --config scenario.toml --out run.npz
pvfc list
"""

from __future__ import annotations

import argparse
import atexit
import difflib
import os
import shutil
import signal
import sys
import tempfile
import threading
import time
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

from . import __version__
from .arguments import check_environment
from .errors import InvalidParameterError, OutputError, PVFCError
from .experiments.registry import OPTIONS, REGISTRY, Scenario
from .files import check_writable

DEFAULT_FOLDER = Path("pvfc-out")


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``pvfc`` console script: warnings on one line each, errors as `_guarded` says."""
    with warnings.catch_warnings():
        warnings.showwarning = _show_warning
        _private_matplotlib_folder()
        previous = _note_interrupts()
        try:
            code = _main(argv)
            if _INTERRUPTED and code != 130:  # the interrupt was eaten after the outputs were written
                print("pvfc: interrupted", file=sys.stderr)
                return 130
            return code
        except KeyboardInterrupt:  # while the libraries are still being imported, before a command runs
            print("pvfc: interrupted", file=sys.stderr)
            return 130
        finally:
            _INTERRUPTED.clear()
            if previous is not None:
                signal.signal(signal.SIGINT, previous)


_INTERRUPTED: list[bool] = []  # Ctrl-C was pressed in this process (a library may have eaten its exception)


def _note_interrupts() -> Any:
    """Ctrl-C raises KeyboardInterrupt as usual and is also remembered.

    A third-party import run in the middle of a scenario (scipy's array-API shim re-imports numpy
    lazily) was seen to swallow the KeyboardInterrupt, so the run went on and exited 0; remembering
    it lets the command stop before it writes anything, with exit code 130. Returns the handler
    it replaced (None where none was set: off the main thread).
    """
    if threading.current_thread() is not threading.main_thread():
        return None  # signal handlers belong to the main thread (main() called from a test's thread)

    def interrupted(signum: int, frame: Any) -> None:
        _INTERRUPTED.append(True)
        signal.default_int_handler(signum, frame)

    return signal.signal(signal.SIGINT, interrupted)


def _stop_if_interrupted() -> None:
    if _INTERRUPTED:
        raise KeyboardInterrupt


def _main(argv: list[str] | None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser(_named_scenario(argv))
    _refuse_unknown_options(parser, argv)
    args = parser.parse_args(argv)
    if args.command == "sweep":
        return _guarded(lambda: _sweep(args))
    if args.command == "list":
        return _guarded(_list, environment=False)
    if args.command == "hardware":
        return _guarded(lambda: _hardware(args))
    scenario = REGISTRY[args.scenario]
    values = _scenario_values(parser, args, scenario)
    return _guarded(lambda: _run(args, scenario, values))


def _refuse_unknown_options(parser: argparse.ArgumentParser, argv: list[str]) -> None:
    """Refuse a mistyped ``--flag`` by name, with the nearest known one, before argparse reads the line.

    argparse would take the flag's value for the scenario (``pvfc run --durration 3``: "unknown
    scenario '3'"), or list it among "unrecognized arguments" with no suggestion.
    """
    known = _option_strings(parser)
    command = next((token for token in argv if not token.startswith("-")), None)
    listed = f"pvfc {command} --help" if command else "pvfc --help"
    for token in argv:
        if token == "--":
            return
        name = token.split("=", 1)[0]
        # a prefix of a flag is argparse's abbreviation (--dur for --duration): argparse resolves it
        if name.startswith("--") and not any(option.startswith(name) for option in known):
            close = difflib.get_close_matches(name, sorted(known), n=1, cutoff=0.6)
            hint = f" (did you mean {close[0]}?)" if close else f" ({listed} lists them)"
            print(f"pvfc: error: unknown option {name}{hint}", file=sys.stderr)  # one line, as every refusal
            raise SystemExit(2)


def _option_strings(parser: argparse.ArgumentParser) -> set[str]:
    """Every ``--flag`` of ``parser`` and of its commands, however deep (argparse keeps them in its actions)."""
    names: set[str] = set()
    for action in parser._actions:  # noqa: SLF001 - argparse has no public list of a parser's actions
        names.update(option for option in action.option_strings if option.startswith("--"))
        if isinstance(action, argparse._SubParsersAction):  # noqa: SLF001
            for command in action.choices.values():
                names |= _option_strings(command)
    return names


def build_parser(scenario: str | None = None) -> argparse.ArgumentParser:
    """The ``pvfc`` parser; ``run``'s scenario flags are `pvfc.experiments.registry.OPTIONS`.

    With ``scenario`` (``pvfc run SCENARIO --help``), ``run``'s help shows that scenario's
    summary and only the flags it takes; every flag is parsed either way, so one that the
    scenario does not take is refused by name (`_scenario_values`), not as unknown.
    """
    parser = argparse.ArgumentParser(
        prog="pvfc", description="Passive Velocity Field Control (Li & Horowitz 1999)"
    )
    parser.add_argument("--version", action="version", version=f"pvfc {__version__}")
    commands = parser.add_subparsers(dest="command", required=True)
    _add_run(commands, scenario)
    commands.add_parser("list", help="list the scenarios")
    _add_sweep(commands)
    _add_hardware(commands)
    return parser


def _add_run(commands: Any, chosen: str | None) -> None:
    run = commands.add_parser(
        "run", help="run a scenario", description=None if chosen is None else REGISTRY[chosen].summary
    )
    run.add_argument(
        "scenario",
        nargs="?",
        default="two-task",
        type=_scenario_name,
        choices=sorted(REGISTRY),
        help="default: two-task",
    )
    run.add_argument(
        "--out",
        help=f"arrays as .npz, or a folder (ending in /) for SCENARIO.npz (default {DEFAULT_FOLDER}/SCENARIO.npz)",
    )
    run.add_argument(
        "--plot", type=Path, help=f"folder for the PNG figures (default {DEFAULT_FOLDER}/SCENARIO/)"
    )
    run.add_argument("--no-plot", action="store_true", help="skip the figures")
    run.add_argument(
        "--html", help="write the meshcat animation as a standalone HTML page (a folder gets SCENARIO.html)"
    )
    for option in OPTIONS:
        takers = [name for name, entry in REGISTRY.items() if option in entry.options]
        if chosen is not None and chosen not in takers:
            help_text = argparse.SUPPRESS
        elif chosen is not None or len(takers) == len(REGISTRY):
            help_text = option.help
        else:
            help_text = f"{option.help} [{', '.join(takers)}]"
        run.add_argument(
            option.flag,
            dest=option.keyword,
            type=option.type,
            choices=option.choices,
            metavar=option.metavar,
            help=help_text,
        )
    run.add_argument(
        "--no-progress", action="store_true", help="hide the progress bar (shown only on a terminal anyway)"
    )


def _add_sweep(commands: Any) -> None:
    sweep = commands.add_parser("sweep", help="run a scenario over a grid of settings, on Dask")
    sweep.add_argument(
        "config", type=Path, help="the sweep file (TOML): scenario, [settings], [grid], [random]"
    )
    sweep.add_argument(
        "--out", type=Path, help="results table, .parquet or .csv (default pvfc-out/CONFIG.parquet)"
    )
    sweep.add_argument(
        "--workers",
        type=int,
        help="worker processes of the local Dask cluster (0: run here, serially; at most this machine's CPUs)",
    )
    sweep.add_argument(
        "--max-cases",
        type=int,
        help="the most cases the sweep may expand to (default: [sweep] max_cases, else 10000)",
    )
    sweep.add_argument(
        "--retry-failed",
        action="store_true",
        default=None,
        help="rerun the cases the table holds as failed",
    )
    sweep.add_argument(
        "--case-time-limit",
        type=float,
        metavar="SECONDS",
        help="stop a case's simulations after this much wall time and record it as failed "
        "(default: [sweep] case_time_limit, else none)",
    )
    sweep.add_argument("--scheduler", help="address of a running Dask scheduler, e.g. tcp://10.0.0.5:8786")
    sweep.add_argument("--plot", type=Path, help="folder for the figure of the chosen metric")
    sweep.add_argument("--metric", help="the metric to plot (default: the file's [plot] metric)")
    sweep.add_argument(
        "--no-progress", action="store_true", help="hide the progress bar (shown only on a terminal anyway)"
    )


def _scenario_name(value: str) -> str:
    """A scenario's name; an unknown one refused with the nearest (``tow-task``: did you mean 'two-task'?)."""
    if value in REGISTRY:
        return value
    close = difflib.get_close_matches(value, sorted(REGISTRY), n=1, cutoff=0.6)
    hint = f"; did you mean {close[0]!r}?" if close else ""
    raise argparse.ArgumentTypeError(
        f"unknown scenario {value!r}{hint} (choose from {', '.join(sorted(REGISTRY))})"
    )


def _add_hardware(commands: Any) -> None:
    hardware = commands.add_parser(
        "hardware",
        help="run PVFC on a robot, at the robot's rate, with the safety layer on",
        description="Run PVFC on a robot through its real-time interface (pvfc.realtime; docs/realtime.md): "
        "the safety layer on (torque rate and limits, position and velocity guards, a watchdog, a "
        "ramp-down to rest on Ctrl-C or any stop), the record saved as a simulation's .npz.",
    )
    robots = hardware.add_subparsers(dest="robot", required=True, metavar="ROBOT")
    franka = robots.add_parser(
        "franka",
        help="a Franka FR3 or Panda through the FCI's 1 kHz torque loop (pylibfranka), or franka-sim",
        description="PVFC on a Franka robot (FR3/Panda) through pylibfranka (pip install 'pvfc[franka]'). "
        "--config takes `pvfc run custom`'s scenario file ([robot], [field], [controller]; the start is "
        "where the robot stands, so [initial] q/v, [[force]], [[outage]] and [simulation] mode are "
        "refused, and a circle's centre defaults to radius away from the start). Without it: the shipped "
        "FR3 on a 0.3 rad circle on joints 2 and 4 through its start, Ē = 2 J. The robot compensates "
        "gravity itself. Prints why it stopped, the cycles, lost cycles, success rate, latency and the "
        "energy beyond the ledger.",
    )
    franka.add_argument("--address", required=True, help="the robot's address (franka-sim: 127.0.0.1)")
    franka.add_argument(
        "--duration",
        type=float,
        help="the run's length [s] (default: the file's [simulation] duration, else 10)",
    )
    franka.add_argument("--config", type=Path, help="a scenario file (TOML), as `pvfc run custom --config`")
    franka.add_argument(
        "--out",
        help=f"the record as .npz, or a folder ending in / (default {DEFAULT_FOLDER}/hardware-franka.npz)",
    )
    franka.add_argument(
        "--watchdog-cycles",
        type=int,
        help="consecutive late or lost cycles that stop the run (default 10; Franka's reflex is at 20)",
    )


def _hardware(args: argparse.Namespace) -> int:
    """``pvfc hardware franka``: the run, its summary; a failed run's partial record is saved and named."""
    from .errors import RealtimeError
    from .experiments.hardware import run_on_franka, summary_lines

    if args.duration is not None and not (0.0 < args.duration <= 24 * 3600.0):
        raise InvalidParameterError(
            f"--duration {args.duration:g}; expected a number of seconds > 0 and ≤ 86400"
        )
    name = "hardware-franka" if args.config is None else f"hardware-franka-{args.config.stem}"
    out = _npz_path(args.out, name)
    print(f"pvfc hardware franka: connecting to {args.address} ...", flush=True)
    started = time.perf_counter()
    try:
        done = run_on_franka(
            args.address,
            config=args.config,
            duration=args.duration,
            out=out,
            watchdog_cycles=args.watchdog_cycles,
        )
    except RealtimeError as error:
        partial = getattr(error, "run", None)
        if partial is None:
            raise
        print("\n".join(summary_lines(partial)))
        print(f"  record (partial): {partial.path}")
        raise
    print("\n".join(summary_lines(done)))
    print(f"  wall time {time.perf_counter() - started:.1f} s")
    print(f"  record: {done.path}")
    return 0


def _named_scenario(argv: list[str]) -> str | None:
    """The scenario ``pvfc run SCENARIO --help`` asks about (only its help reads it), if any."""
    if "run" not in argv or not {"-h", "--help"} & set(argv):
        return None
    return next((word for word in argv[argv.index("run") + 1 :] if word in REGISTRY), None)


def _scenario_values(
    parser: argparse.ArgumentParser, args: argparse.Namespace, scenario: Scenario
) -> dict[str, Any]:
    """The values of the scenario's flags that were given; a flag it does not take is a usage error."""
    given = {option: getattr(args, option.keyword) for option in OPTIONS}
    given = {option: value for option, value in given.items() if value is not None}
    unknown = [option.flag for option in given if option not in scenario.options]
    if unknown:
        parser.error(f"scenario {scenario.name!r} does not take {', '.join(unknown)}")
    values = {option.keyword: value for option, value in given.items()}
    if values.get("control_rate") is not None and values.get("mode", scenario.mode) == "adaptive":
        parser.error(
            f"--rate sets the sampled mode's controller rate; {scenario.name!r} runs in adaptive mode "
            "(add --mode sampled)"
        )
    if scenario.needs_one_of and not any(option.keyword in values for option in scenario.needs_one_of):
        needs = " or ".join(f"{option.flag} {option.metavar}" for option in scenario.needs_one_of)
        parser.error(f"{scenario.name} needs {needs}")
    return values


def _list() -> int:
    for name, entry in sorted(REGISTRY.items()):
        print(f"{name:20s} {entry.summary}")
    return 0


def _guarded(command: Callable[[], int], environment: bool = True) -> int:
    """Run a command: a PVFCError or OSError is one line and exit 2, Ctrl-C is one line and exit 130.

    With ``environment``, the settings the runs read (``PVFC_JIT``, ``PVFC_THREADS``) are
    checked first, so a bad one is refused before a run starts rather than at its first kernel.
    """
    try:
        if environment:
            check_environment()
        return command()
    except BrokenPipeError:  # `pvfc list | head -1`: the reader left; nothing more to say, to anyone
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 1
    except (PVFCError, OSError) as err:
        print(f"pvfc: error: {_one_line(err)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("pvfc: interrupted", file=sys.stderr)
        return 130


def _one_line(error: BaseException) -> str:
    """An error's message on one line (its kind, when it has none)."""
    return " ".join(str(error).split()) or type(error).__name__


def _show_warning(
    message: Warning | str,
    category: type[Warning],
    filename: str,
    lineno: int,
    file: Any = None,
    line: str | None = None,
) -> None:
    """A warning as one line on stderr: ``pvfc: warning: …`` for pvfc's, ``file:line: Category: …`` for others."""
    text = " ".join(str(message).split())
    if issubclass(category, PVFCError):
        print(f"pvfc: warning: {text}", file=sys.stderr)
    else:
        print(f"{filename}:{lineno}: {category.__name__}: {text}", file=sys.stderr)


def _private_matplotlib_folder() -> None:
    """Give matplotlib a private temporary folder when HOME's cannot be written (a read-only HOME).

    matplotlib would make one too, with two lines of log each run; this is that folder, made
    before it is imported, without the lines (``MPLCONFIGDIR``, when set, is left alone). It is
    removed at exit.
    """
    if "MPLCONFIGDIR" in os.environ:
        return
    home = Path(os.path.expanduser("~"))
    for variable, default in (("XDG_CONFIG_HOME", ".config"), ("XDG_CACHE_HOME", ".cache")):
        folder = Path(os.environ.get(variable) or home / default) / "matplotlib"  # matplotlib's own rule
        try:
            folder.mkdir(parents=True, exist_ok=True)
            tempfile.TemporaryFile(dir=folder).close()
        except OSError:
            break
    else:
        return
    try:
        private = tempfile.mkdtemp(prefix="pvfc-matplotlib-")
    except OSError:  # no writable temporary folder either: matplotlib says what it does then
        return
    atexit.register(shutil.rmtree, private, ignore_errors=True)
    os.environ["MPLCONFIGDIR"] = private


def _sweep(args: argparse.Namespace) -> int:
    from .sweep import read_sweep_config, run
    from .sweep.plots import sweep_figure

    config = read_sweep_config(args.config)
    out = args.out or DEFAULT_FOLDER / f"{args.config.stem}.parquet"
    started = time.perf_counter()
    table = run(
        config,
        out=out,
        workers=args.workers,
        scheduler=args.scheduler,
        progress=False if args.no_progress else None,  # None: shown only on a terminal
        max_cases=args.max_cases,
        retry_failed=args.retry_failed,
        case_time_limit=args.case_time_limit,
    )
    # the file's own cases: a table shared with other sweeps keeps their rows, which are not this one's
    keys = {case.key for case in config.cases(args.max_cases)}
    others = int((~table["key"].isin(keys)).sum()) if len(table) else 0
    table = table[table["key"].isin(keys)] if len(table) else table
    failed = table[table["status"] != "ok"] if len(table) else table
    print(
        f"sweep {config.scenario}: {len(table)} cases ({len(failed)} failed) in {time.perf_counter() - started:.1f} s"
        + (f"; the table also keeps {others} rows of other sweeps" if others else "")
    )
    for _, row in failed.iterrows():
        print(f"  failed {row['key']}: {row['error']}")
    print(f"  results: {out}")
    if len(table) and len(failed) == len(table):  # nothing to look at: a failure, not a result
        print(
            f"pvfc: error: all {len(table)} cases failed; the first: {failed['error'].iloc[0]}",
            file=sys.stderr,
        )
        return 2
    if args.plot is not None:
        print(f"  figure: {sweep_figure(table, config, args.plot, args.metric)}")
    return 0


def _run(args: argparse.Namespace, scenario: Scenario, values: dict[str, Any]) -> int:
    """Run one scenario and write what it made; every failure is a PVFCError with what went wrong."""
    if args.plot is not None and args.no_plot:
        raise InvalidParameterError(f"--plot {str(args.plot)!r} and --no-plot together; expected one of them")
    name = scenario.output_name(values)
    out = _npz_path(args.out, name)
    figures = _folder_path(args.plot, DEFAULT_FOLDER / name, "--plot")
    html = None if args.html is None else _output_path(args.html, name, ".html", "--html")
    started = time.perf_counter()
    output = scenario.run(values, progress=False if args.no_progress else None, visuals=html is not None)
    elapsed = time.perf_counter() - started
    _stop_if_interrupted()  # before anything is written
    output.name = name
    out = output.save(out)
    print("\n".join(output.summary))
    print(f"  wall time {elapsed:.2f} s ({output.result.t[-1] / elapsed:.1f}× real time)")
    print(f"  arrays: {out}")
    for path in output.save_text(out.parent, out.stem):
        print(f"  table: {path}")
    if html is not None:
        print(f"  animation: {output.save_html(html)}")
    if not args.no_plot:
        for path in output.plot(figures):
            print(f"  figure: {path}")
    return 0


def _npz_path(given: str | None, name: str) -> Path:
    """Where the arrays go, checked writable now: the run's files come at its end (`_output_path`)."""
    return check_writable(
        DEFAULT_FOLDER / f"{name}.npz" if given is None else _output_path(given, name, ".npz", "--out")
    )


def _output_path(given: str, name: str, suffix: str, option: str) -> Path:
    """``given`` as a file with ``suffix``, for ``option``.

    A folder (one that exists, or a name ending in /) gets ``NAME`` + suffix inside it; a name
    without a suffix gets it.
    """
    if given.endswith(("/", os.sep)) or Path(given).is_dir():
        return Path(given) / f"{name}{suffix}"
    return _file_path(Path(given), suffix, option)


def _file_path(given: Path, suffix: str, option: str) -> Path:
    """``given`` as a file to (re)write with ``suffix``: refused when it cannot be one."""
    if given.exists() and not given.is_file():  # a device such as /dev/full: not a file to replace
        raise OutputError(f"{option} {str(given)!r} exists and is not a regular file")
    path = given if given.suffix == suffix else given.with_name(given.name + suffix)
    if given.suffix not in ("", suffix):
        raise OutputError(f"{option} {str(given)!r}: expected a {suffix} file name (or a folder)")
    if path.exists() and not path.is_file():
        raise OutputError(f"{option} {str(path)!r} exists and is not a regular file")
    for parent in path.parents:
        if parent.exists():
            if not parent.is_dir():
                raise OutputError(f"{option} {str(path)!r}: {str(parent)!r} is a file, not a folder")
            break
    return path


def _folder_path(given: Path | None, default: Path, option: str) -> Path:
    path = default if given is None else given
    if path.exists() and not path.is_dir():
        raise OutputError(f"{option} {str(path)!r} exists and is not a folder")
    return path


if __name__ == "__main__":
    sys.exit(main())
