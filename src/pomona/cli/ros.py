"""``pomona ros <node>``: the ROS 2 front ends (optional extra ``pomona[ros]``), and ``pomona ros check``."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from pomona.cli.common import clean_errors

app = typer.Typer(help=r"ROS 2 nodes for the pipelines (needs: pip install 'pomona\[ros]').", no_args_is_help=True)

EXTRA = {"allow_extra_args": True, "ignore_unknown_options": True}
Config = Annotated[Optional[Path], typer.Option("--config", help="A Pomona YAML of the node's config (as for the offline command).")]
Sets = Annotated[Optional[list[str]], typer.Option("--set", help="Override a config value, e.g. --set tracker.max_coast_s=1.")]
Params = Annotated[Optional[Path], typer.Option("--params-file", help="A ROS 2 parameters YAML (same as --ros-args --params-file).")]
Executor = Annotated[str, typer.Option("--executor", help="rclpy executor: single (SingleThreadedExecutor) or events (the experimental EventsExecutor).")]


def _ros_args(ctx: typer.Context, params_file: Optional[Path]) -> list[str]:
    """The ROS arguments: everything from ``--ros-args`` on, plus ``--params-file``; anything else is an error."""
    args = list(ctx.args)
    if args and args[0] != "--ros-args":
        from pomona.errors import ConfigError

        raise ConfigError(f"unknown option or argument {args[0]!r} (see --help; ROS arguments go after --ros-args, "
                          "e.g. --ros-args -p odom_topic:=odom)")
    if params_file is not None:
        if not params_file.is_file():
            from pomona.errors import InputError

            raise InputError("parameters file not found", path=params_file)
        args += ["--ros-args", "--params-file", str(params_file)]
    return args


def _run(kind: str, ctx: typer.Context, params_file, executor: str, **kwargs) -> None:
    from pomona.ros.main import run_node

    if kwargs.get("config_file") is not None:
        kwargs["config_file"] = str(kwargs["config_file"])
    counts = run_node(kind, _ros_args(ctx, params_file), executor_kind=executor, **kwargs)
    dropped = sum(counts["dropped"].values())
    typer.echo(f"pomona ros {kind} stopped: {sum(counts['received'].values())} messages received, {dropped} dropped", err=True)


@app.command(context_settings=EXTRA)
@clean_errors
def people(ctx: typer.Context,
           model: Annotated[Optional[str], typer.Option("--model", "-m", help="Model file, or shipped: torso, legs (default: legs).")] = None,
           config: Config = None, overrides: Sets = None, params_file: Params = None,
           executor: Executor = "single") -> None:
    """Detect and track people on `scan`: people/detections, people/tracks, people/markers, people/counts (people/tracks_odom with odometry)."""
    _run("people", ctx, params_file, executor, model=model, config_file=config, overrides=overrides)


@app.command(context_settings=EXTRA)
@clean_errors
def follow(ctx: typer.Context,
           model: Annotated[Optional[str], typer.Option("--model", "-m", help="Model file, or shipped: torso, legs (default: torso).")] = None,
           config: Config = None, overrides: Sets = None, params_file: Params = None,
           executor: Executor = "single") -> None:
    """Follow the worker: cmd_vel (Twist, zero on stale input), follow/target, follow/state."""
    _run("follow", ctx, params_file, executor, model=model, config_file=config, overrides=overrides)


@app.command("follow-rgbd", context_settings=EXTRA)
@clean_errors
def follow_rgbd(ctx: typer.Context, config: Config = None, overrides: Sets = None, params_file: Params = None,
                executor: Executor = "single") -> None:
    """Follow the worker with an RGB-D camera (seed 001): colour + aligned depth + camera_info in; cmd_vel, follow/target, follow/state out."""
    _run("follow-rgbd", ctx, params_file, executor, config_file=config, overrides=overrides)


@app.command(context_settings=EXTRA)
@clean_errors
def trunks(ctx: typer.Context, config: Config = None, overrides: Sets = None, params_file: Params = None,
           executor: Executor = "single") -> None:
    """Detect trunks along rows from a side-scanning lidar: trunks/markers and trunks/poses."""
    _run("trunks", ctx, params_file, executor, config_file=config, overrides=overrides)


@app.command(context_settings=EXTRA)
@clean_errors
def navline(ctx: typer.Context, config: Config = None, overrides: Sets = None, params_file: Params = None,
           executor: Executor = "single") -> None:
    """Fit the navigation line from a rolling 2D lidar: rows/navline (Path) and rows/lines (markers)."""
    _run("navline", ctx, params_file, executor, config_file=config, overrides=overrides)


@app.command()
@clean_errors
def check() -> None:
    """Say whether the ROS 2 front ends can run here (rclpy, the message packages, the middleware)."""
    import os

    from pomona.ros.runtime import ros_available

    ok, why = ros_available()
    if not ok:
        typer.echo(why, err=True)
        raise typer.Exit(1)
    from importlib.metadata import PackageNotFoundError, version

    try:
        where = f"rclpy {version('ros-jazzy-rclpy')} (PyPI wheels)"
    except PackageNotFoundError:
        import rclpy

        where = f"rclpy from {rclpy.__file__.rsplit('/rclpy/', 1)[0]} (a ROS installation)"
    typer.echo(f"ROS 2 front ends available: {where}, "
               f"RMW {os.environ.get('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp (default)')}, "
               f"ROS_DOMAIN_ID {os.environ.get('ROS_DOMAIN_ID', '0')}")
    from pomona.ros.wire import tf2_available

    tf_ok, tf_why = tf2_available()
    if tf_ok:
        typer.echo("/tf and /tf_static: available (tf2_msgs)")
    else:
        typer.echo(f"/tf and /tf_static: unavailable ({tf_why}; `pomona ros build-tf2` builds tf2_msgs): "
                   "poses from odometry, the laser mount from parameters")
    profile = os.environ.get("FASTRTPS_DEFAULT_PROFILES_FILE") or os.environ.get("FASTDDS_DEFAULT_PROFILES_FILE")
    typer.echo(f"Fast DDS profile: {profile or 'none (camera images between processes need one: export FASTRTPS_DEFAULT_PROFILES_FILE=$(pomona ros fastdds-profile))'}")


@app.command("fastdds-profile")
@clean_errors
def fastdds_profile_cmd() -> None:
    """Print the path of the packaged Fast DDS profile for camera images (a 32 MB shared-memory segment).

    export FASTRTPS_DEFAULT_PROFILES_FILE=$(pomona ros fastdds-profile) for every process on the robot: with
    Fast DDS's default 512 KB segment, 640 × 480 RGB-D frames between processes are lost or arrive seconds late."""
    from pomona.ros.runtime import fastdds_profile

    typer.echo(str(fastdds_profile()))


@app.command("build-tf2")
@clean_errors
def build_tf2() -> None:
    """Generate and build the message package tf2_msgs (no wheel exists) into this environment, for /tf.

    Runs the packaged build_tf2_msgs.sh on this Python's environment (sys.prefix): pip installs the pinned
    ament_cmake / rosidl generator wheels, then CMake builds TFMessage's C type supports and Python class
    (about 8 s; needs cmake, a C/C++ compiler and the Python headers). Does nothing when tf2_msgs works. In a
    source checkout, pip keeps to its constraints/ros.txt (unless PIP_CONSTRAINT is set)."""
    import os
    import subprocess
    import sys

    from pomona.ros.runtime import ros_available

    ok, why = ros_available()
    if not ok:
        typer.echo(f"install the ROS 2 wheels first (pip install 'pomona[ros]'): {why}", err=True)
        raise typer.Exit(1)
    if sys.prefix == sys.base_prefix:
        typer.echo("not in a virtual environment: build-tf2 installs into a venv's prefix only", err=True)
        raise typer.Exit(1)
    script = Path(__file__).resolve().parents[1] / "ros" / "tf2_build" / "build_tf2_msgs.sh"
    env = dict(os.environ)
    pins = Path(__file__).resolve().parents[3] / "constraints" / "ros.txt"
    if pins.is_file():
        env.setdefault("PIP_CONSTRAINT", str(pins))
    raise typer.Exit(subprocess.call(["bash", str(script), sys.prefix], env=env))
