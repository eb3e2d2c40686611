"""The ``pomona`` command line: one typer app, a thin shell over library calls.

Heavy libraries (numpy, mujoco, rosbags, matplotlib) are imported inside the
commands, so ``pomona --help`` stays fast. A :class:`pomona.errors.PomonaError`
is printed as one line on stderr and exits with code 2.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated, Optional

import typer

from pomona.cli.common import _stderr, clean_errors  # noqa: F401 (re-exported)

app = typer.Typer(
    name="pomona",
    help="Perception for orchard robots that work beside people: read recordings, simulate orchards, detect and follow people.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


@app.command()
@clean_errors
def info(
    path: Annotated[Path, typer.Argument(help="A ROS 1 .bag, a ROS 2 bag folder, a .mcap or .db3 file, or a URG CSV.")],
    json_out: Annotated[bool, typer.Option("--json", help="Print the summary as JSON.")] = False,
) -> None:
    """Format, duration, topics with types, counts and rates of a recording (like `ros2 bag info`)."""
    from pomona.io.info import format_info, recording_info

    summary = recording_info(path)
    if json_out:
        import json

        typer.echo(json.dumps(summary.as_dict(), indent=2))
    else:
        typer.echo(format_info(summary))


@app.command()
@clean_errors
def sim(
    scenario: Annotated[str, typer.Argument(help="A built-in scenario name (see `pomona scenarios`) or a scenario YAML file.")],
    out: Annotated[Path, typer.Option("--out", "-o", help="Output ROS 2 bag: a .mcap file (or a folder name).")],
    seed: Annotated[int, typer.Option("--seed", help="Random seed: the same seed gives the same bytes.")] = 0,
    duration: Annotated[Optional[float], typer.Option("--duration", help="Seconds to simulate (default: the scenario's).")] = None,
    overrides: Annotated[Optional[list[str]], typer.Option("--set", help="Override a scenario value, e.g. --set lidar.profile=hokuyo_ust30lx.")] = None,
    overwrite: Annotated[bool, typer.Option("--overwrite", help="Replace OUT if it exists.")] = False,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="No progress bar.")] = False,
    threads: Annotated[Optional[int], typer.Option("--threads", min=1, help="Ray-casting threads (default: up to 2 cores); output is the same.")] = None,
    truth_csv: Annotated[Optional[Path], typer.Option("--truth-csv", help="Also write the true trunks as CSV: row,tree,x,y (m, map frame).")] = None,
    navline_csv: Annotated[Optional[Path], typer.Option("--navline-csv", help="Rolling lidar only: also write the true navigation line at the end of each roll sweep as stamp_ns,k,b (y = k·x + b in laser_mount, as `pomona rows navline`).")] = None,
) -> None:
    """Simulate a scenario in MuJoCo and write a ROS 2 MCAP bag with /scan, /odom, /imu, /tf and ground truth."""
    from pomona.sim.recorder import simulate
    from pomona.sim.scenario import load_scenario

    scn = load_scenario(scenario, overrides or [])
    for extra in (truth_csv, navline_csv):
        if extra is not None and extra.exists() and not overwrite:
            from pomona.errors import InputError

            raise InputError("output exists already (pass --overwrite to replace it)", path=extra)
    if navline_csv is not None and scn.rolling is None:
        from pomona.errors import ConfigError

        raise ConfigError(f"--navline-csv needs a rolling lidar; scenario {scn.name!r} has no 'rolling:' section "
                          "(try rows-centre)")
    summary = _run_with_progress(lambda progress: simulate(scn, seed, out, duration=duration, overwrite=overwrite,
                                                           progress=progress, threads=threads), f"simulating {scn.name}", quiet)
    _print_sim_summary(summary)
    if truth_csv is not None:
        from pomona.sim.truth import read_truth_trunks, write_truth_csv

        n = write_truth_csv(read_truth_trunks(summary.path), truth_csv)
        typer.echo(f"wrote {truth_csv}: {n} trunks (row,tree,x,y)")
    if navline_csv is not None:
        from pomona.sim.rowtruth import write_true_navlines

        n = write_true_navlines(summary.path, scn, summary.duration, navline_csv)
        typer.echo(f"wrote {navline_csv}: {n} true navigation lines (stamp_ns,k,b at the roll sweeps' ends)")


def _run_with_progress(job, label: str, quiet: bool):
    if quiet:
        return job(None)
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

    with Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TextColumn("scans"),
                  TimeRemainingColumn(), console=_stderr(), transient=True) as bar:
        task = bar.add_task(label, total=None)
        return job(lambda done, total: bar.update(task, completed=done, total=total))


def _print_sim_summary(summary) -> None:
    total = sum(summary.class_counts.values()) or 1
    classes = ", ".join(f"{k} {100 * v / total:.1f}%" for k, v in summary.class_counts.items())
    typer.echo(f"wrote {summary.path}: {summary.scans} scans of {summary.beams_per_scan} beams over {summary.duration:g} s "
               f"({summary.walkers} walkers, {summary.trees} trees, {summary.objects} objects)")
    typer.echo("messages: " + ", ".join(f"{t} {n}" for t, n in summary.counts.items()))
    typer.echo("beams by class: " + classes)


@app.command()
@clean_errors
def scenarios() -> None:
    """List the built-in simulator scenarios."""
    from pomona.config import builtin_names
    from pomona.sim.scenario import load_scenario

    names = builtin_names("scenarios")
    width = max(map(len, names), default=0) + 2
    for name in names:
        scn = load_scenario(name)
        typer.echo(f"{name:{width}s} {' '.join(scn.description.split())}")


@app.command()
@clean_errors
def sensors() -> None:
    """List the built-in lidar profiles."""
    from pomona.config import builtin_names
    from pomona.sensors import load_lidar_profile

    for name in builtin_names("sensors"):
        p = load_lidar_profile(name)
        typer.echo(f"{name:16s} {p.model:22s} {p.fov_deg:5g}° × {p.resolution_deg:g}° ({p.n_beams} beams), "
                   f"{p.range_min:g}–{p.range_max:g} m, {p.rate_hz:g} Hz, σ {100 * p.range_noise_std:g} cm")


@app.command()
@clean_errors
def demo(
    out: Annotated[Path, typer.Option("--out", "-o", help="Folder for the demo's bag, picture and summary.")] = Path("demo_out"),
    seed: Annotated[int, typer.Option("--seed")] = 0,
    duration: Annotated[float, typer.Option("--duration", help="Seconds of citrus-following to simulate.")] = 8.0,
    quiet: Annotated[bool, typer.Option("--quiet", "-q")] = False,
) -> None:
    """The main job: simulate `citrus-following`, write the MCAP, draw a top-down PNG and print a summary."""
    from pomona.demo import run_demo

    result = _run_with_progress(lambda progress: run_demo(out, seed=seed, duration=duration, progress=progress),
                                "demo: simulating citrus-following", quiet)
    typer.echo(result.text)


def main() -> None:
    """Console entry point."""
    app()


# sub-apps (imported last: they use clean_errors above; their heavy imports are inside the commands)
from pomona.cli.people import app as _people_app  # noqa: E402

app.add_typer(_people_app, name="people")
from pomona.cli.trunks import app as _trunks_app  # noqa: E402
app.add_typer(_trunks_app, name="trunks")
from pomona.cli.follow import app as _follow_app  # noqa: E402

app.add_typer(_follow_app, name="follow")
from pomona.cli.rows import app as _rows_app  # noqa: E402

app.add_typer(_rows_app, name="rows")
from pomona.cli.view import view as _view  # noqa: E402
app.command("view")(_view)
from pomona.cli.ros import app as _ros_app  # noqa: E402

app.add_typer(_ros_app, name="ros")


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
