"""``pomona follow …``: closed-loop following in the simulator, replay on recordings, fault campaigns."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Optional

import typer

from pomona.cli.common import _stderr, clean_errors
from pomona.errors import ConfigError

app = typer.Typer(help="Follow a worker (seeds 000/001): closed-loop simulation, offline replay, fault injection.",
                  no_args_is_help=True)

Overrides = Annotated[Optional[list[str]], typer.Option("--set", help="Override a FollowConfig value, e.g. --set pursuit.max_speed=1.2.")]


def _follow_config(config: Optional[Path], overrides: Optional[list[str]]):
    from pomona.config import load_config
    from pomona.follow.config import FollowConfig

    return load_config(FollowConfig, config, overrides or [])


def _write_json(path: Path, data: dict) -> None:
    path.write_text(json.dumps(data, indent=2, allow_nan=False) + "\n")


@app.command()
@clean_errors
def sim(
    scenario: Annotated[str, typer.Argument(help="A scenario with robot.mode external, e.g. orchard-follow or follow-yard.")],
    json_path: Annotated[Path, typer.Option("--json", help="Write the run's report here (JSON).")],
    seed: Annotated[int, typer.Option("--seed")] = 0,
    duration: Annotated[Optional[float], typer.Option("--duration", help="Seconds (default: the scenario's).")] = None,
    out: Annotated[Optional[Path], typer.Option("--out", help="Also write run.mcap: scans (rgbd: colour, depth, camera info), odometry, TF, truth, /cmd_vel, /follow/state, /follow/target.")] = None,
    model: Annotated[str, typer.Option("--model", "-m", help="Person model: torso (seed 000, lidar at 1.1 m) or a file.")] = "torso",
    target: Annotated[int, typer.Option("--target", help="The walker id the robot must follow.")] = 0,
    speed: Annotated[Optional[float], typer.Option("--speed", help="The worker's walking speed (m/s; seed 001: 0.6, 1.0, 1.5).")] = None,
    scenario_set: Annotated[Optional[list[str]], typer.Option("--scenario-set", help="Override a scenario value, e.g. walkers.1.speed=0.8.")] = None,
    config: Annotated[Optional[Path], typer.Option("--config", help="YAML of FollowConfig.")] = None,
    overrides: Overrides = None,
    overwrite: Annotated[bool, typer.Option("--overwrite", help="Replace --out if it exists.")] = False,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="No progress bar.")] = False,
    sensor: Annotated[str, typer.Option("--sensor", help="lidar (seed 000), rgbd (seed 001: the scenario's camera) or "
                                        "fused (lidar tracking + camera re-identification and obstacles).")] = "lidar",
    rgbd_config: Annotated[Optional[Path], typer.Option("--rgbd-config", help="YAML of RgbdFollowConfig (rgbd; fused takes "
                                                        "its embedder, keypoints, pseudo_laser and reid sections).")] = None,
    rgbd_overrides: Annotated[Optional[list[str]], typer.Option("--rgbd-set", help="Override an RgbdFollowConfig value, "
                                                                "e.g. --rgbd-set reid.enabled=false.")] = None,
    gallery: Annotated[Optional[Path], typer.Option("--gallery", help="A ReID gallery (pomona follow gallery build|sim): "
                                                    "verify against the worker's photos instead of what was learned online.")] = None,
    person: Annotated[Optional[str], typer.Option("--person", help="The gallery id of the worker to follow (default: "
                                                  "the --target walker's id).")] = None,
    init: Annotated[str, typer.Option("--init", help="rgbd: truth (the first frame's box given, as seed 001 annotates "
                                      "it) or detect (the nearest person 1–3 m ahead).")] = "truth",
) -> None:
    """Drive the simulated robot on the supervisor's commands; report CT/CL/WT/WL, errors, collisions and stops."""
    from pomona.cli.main import _run_with_progress
    from pomona.followsim.runner import run_follow
    from pomona.followsim.score import score_run
    from pomona.sim.scenario import load_scenario

    scn = load_scenario(scenario, list(scenario_set or []))
    if speed is not None:
        idx = next((i for i, w in enumerate(scn.walkers) if w.id == target), None)
        if idx is not None:
            scn = load_scenario(scenario, list(scenario_set or []) + [f"walkers.{idx}.speed={speed}"])
    cfg = _follow_config(config, overrides)
    if person is not None and gallery is None:
        raise ConfigError("--person names a worker of a --gallery: give the gallery too")
    if init != "truth" and sensor != "rgbd":
        raise ConfigError("--init is for --sensor rgbd (the lidar path locks on the nearest person ahead)")
    if sensor == "lidar":
        if rgbd_config or rgbd_overrides or gallery or person is not None:
            raise ConfigError("--rgbd-config, --rgbd-set, --gallery and --person are for --sensor rgbd or fused")
        runner = lambda progress: run_follow(scn, seed, duration=duration, model=model, config=cfg,  # noqa: E731
                                             target_walker=target, out=out, overwrite=overwrite, progress=progress)
    elif sensor in ("rgbd", "fused"):
        if out is not None and sensor == "fused":
            raise ConfigError("--out (the run's MCAP) is written for --sensor lidar and rgbd, not fused")
        runner, cfg = _camera_runner(sensor, scn, seed, duration, model, cfg, config, overrides, target, rgbd_config,
                                     rgbd_overrides, gallery, person, init, out, overwrite)
    else:
        raise ConfigError(f"--sensor must be lidar, rgbd or fused, not {sensor!r}")
    run = _run_with_progress(runner, f"following in {scn.name} ({sensor})", quiet)
    report = score_run(run, cfg)
    report["sensor"] = sensor
    report["speed_mps"] = speed
    report["transitions_log"] = [str(t) for t in run.transitions]
    _write_json(json_path, report)
    ctr = report["correct_tracking_rate"]
    typer.echo(f"{scn.name} seed {seed}: {report['frames']} {'frames' if sensor == 'rgbd' else 'scans'}; CT {report['ct']:.3f} CL {report['cl']:.3f} "
               f"WT {report['wt']:.3f} WL {report['wl']:.3f}; correct tracking "
               f"{'n/a' if ctr is None else f'{ctr:.3f}'}; collisions {report['collisions']}; "
               f"emergency stops {report['emergency_stops']} ({report['emergency_stops_justified']} justified); "
               f"wrote {json_path}" + (f" and {out}" if out else ""))


def _camera_runner(sensor, scn, seed, duration, model, cfg, config, overrides, target, rgbd_config, rgbd_overrides,
                   gallery, person, init, out=None, overwrite=False):
    """The run function for ``--sensor rgbd|fused`` and the FollowConfig its report is scored with."""
    rcfg, kwargs = _rgbd_setup(rgbd_config, rgbd_overrides, gallery,
                               person if person is not None or gallery is None else str(target))
    if sensor == "rgbd":
        from pomona.followsim.rgbd_runner import run_follow_rgbd

        if config is not None or overrides:  # they would replace the camera path's own follow defaults
            raise ConfigError("with --sensor rgbd, set the following parameters with --rgbd-set follow.<key>=… "
                              "(or a follow: section in --rgbd-config); --config/--set are the lidar path's")
        if model != "torso":
            raise ConfigError("--model is the lidar person model: not used with --sensor rgbd")
        return (lambda progress: run_follow_rgbd(scn, seed, duration=duration, config=rcfg, target_walker=target,
                                                 init=init, follower_kwargs=kwargs, progress=progress, out=out,
                                                 overwrite=overwrite)), rcfg.follow
    from pomona.followsim.fused_runner import run_follow_fused

    return (lambda progress: run_follow_fused(scn, seed, duration=duration, model=model, config=cfg, rgbd_config=rcfg,
                                              target_walker=target, follower_kwargs=kwargs, progress=progress)), cfg


@app.command()
@clean_errors
def replay(
    input: Annotated[Path, typer.Argument(help="A recording of a robot following someone: LaserScans, or colour + "
                                          "aligned depth images with --sensor rgbd.")],
    out: Annotated[Path, typer.Option("--out", "-o", help="CSV: stamp_ns,x,y,state (target in the scan frame; "
                                      "rgbd: in base_link).")],
    model: Annotated[Optional[str], typer.Option("--model", "-m", help="Model file, or a shipped model: torso, legs "
                                                 "(lidar; required there).")] = None,
    scan_topic: Annotated[Optional[str], typer.Option("--scan-topic")] = None,
    odom_topic: Annotated[Optional[str], typer.Option("--odom-topic", help="nav_msgs/Odometry of the robot.")] = None,
    fixed_frame: Annotated[Optional[str], typer.Option("--fixed-frame", help="Track in this TF frame (e.g. odom).")] = None,
    target_id: Annotated[Optional[int], typer.Option("--target-id", help="Lock on this track id instead of the nearest person ahead.")] = None,
    config: Annotated[Optional[Path], typer.Option("--config", help="YAML of FollowConfig.")] = None,
    overrides: Overrides = None,
    threshold: Annotated[Optional[float], typer.Option("--threshold", help="Override the model's detection threshold.")] = None,
    sensor: Annotated[str, typer.Option("--sensor", help="lidar (seed 000) or rgbd (seed 001: colour + aligned depth).")] = "lidar",
    color_topic: Annotated[Optional[str], typer.Option("--color-topic", help="rgbd: colour Image (default: the one "
                                                       "ending color/image_raw).")] = None,
    depth_topic: Annotated[Optional[str], typer.Option("--depth-topic", help="rgbd: depth aligned to colour (default: "
                                                       "aligned_depth_to_color/image_raw, else depth/image_raw).")] = None,
    info_topic: Annotated[Optional[str], typer.Option("--info-topic", help="rgbd: the colour CameraInfo.")] = None,
    camera_mount: Annotated[Optional[str], typer.Option("--camera-mount", help="rgbd: camera_link in base_link as "
                                                        "x,y,z,roll,pitch,yaw (m, deg) when TF lacks it.")] = None,
    init_box: Annotated[Optional[str], typer.Option("--init-box", help="rgbd: the worker's box x,y,w,h (px) in the "
                                                    "first frame (default: the nearest person 1–3 m ahead).")] = None,
    rgbd_config: Annotated[Optional[Path], typer.Option("--rgbd-config", help="rgbd: YAML of RgbdFollowConfig.")] = None,
    rgbd_overrides: Annotated[Optional[list[str]], typer.Option("--rgbd-set", help="rgbd: override an RgbdFollowConfig value.")] = None,
    gallery: Annotated[Optional[Path], typer.Option("--gallery", help="rgbd: a ReID gallery to verify against.")] = None,
    person: Annotated[Optional[str], typer.Option("--person", help="rgbd: the gallery id of the worker to follow.")] = None,
) -> None:
    """Target selection, tracking and the supervisor offline on a recording (no control is sent)."""
    from pomona.follow.replay import TargetCsv

    if sensor == "rgbd":
        if model is not None or scan_topic or target_id is not None or config or overrides or threshold is not None:
            raise ConfigError("--model, --scan-topic, --target-id, --config, --set and --threshold are the lidar "
                              "path's; with --sensor rgbd use --rgbd-config / --rgbd-set")
        _replay_rgbd(input, out, odom_topic, fixed_frame, color_topic, depth_topic, info_topic, camera_mount, init_box,
                     rgbd_config, rgbd_overrides, gallery, person)
        return
    if sensor != "lidar":
        raise ConfigError(f"--sensor must be lidar or rgbd, not {sensor!r}")
    if any(v is not None for v in (color_topic, depth_topic, info_topic, camera_mount, init_box, rgbd_config,
                                   rgbd_overrides, gallery, person)):
        raise ConfigError("--color-topic, --depth-topic, --info-topic, --camera-mount, --init-box, --rgbd-config, "
                          "--rgbd-set, --gallery and --person are for --sensor rgbd")
    if model is None:
        raise ConfigError("--model is required with --sensor lidar (a model file, or a shipped model: torso, legs)")
    from pomona.follow.follower import Follower
    from pomona.follow.replay import replay_recording

    cfg = _follow_config(config, overrides)
    if target_id is not None:
        cfg.target.target_id = target_id
    follower = Follower(model, cfg, threshold=threshold)
    with TargetCsv(out) as sink:
        summary = replay_recording(input, follower, sink.write, scan_topic=scan_topic, odom_topic=odom_topic,
                                   fixed_frame=fixed_frame)
    states = ", ".join(f"{k} {v}" for k, v in sorted(summary["states"].items(), key=lambda kv: -kv[1]))
    typer.echo(f"wrote {out}: {sink.rows} rows from {summary['scans']} scans of {summary['topic']} "
               f"({summary['frame']}); states: {states}; {summary['transitions']} transitions")


def _numbers(text: str, n: int, option: str) -> tuple[float, ...]:
    """``n`` comma-separated numbers of an option (ConfigError naming it otherwise)."""
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    if len(values) != n:
        raise ConfigError(f"{option} takes {n} comma-separated numbers, got {text!r}")
    return values


def _replay_rgbd(input, out, odom_topic, fixed_frame, color_topic, depth_topic, info_topic, camera_mount, init_box,
                 rgbd_config, rgbd_overrides, gallery, person) -> None:
    """``pomona follow replay --sensor rgbd``: :func:`pomona.follow.rgbd.replay.replay_rgbd_recording` into the CSV."""
    from pomona.follow.replay import TargetCsv
    from pomona.follow.rgbd.box import Box
    from pomona.follow.rgbd.replay import replay_rgbd_recording

    rcfg, kwargs = _rgbd_setup(rgbd_config, rgbd_overrides, gallery, person)
    box = None if init_box is None else Box(*_numbers(init_box, 4, "--init-box"))
    if box is None:
        rcfg.lock.acquire = True  # no annotated first frame: lock on the nearest person ahead
    mount = None if camera_mount is None else _numbers(camera_mount, 6, "--camera-mount")

    def make_follower(camera):
        from pomona.follow.rgbd.follower import RgbdFollower

        return RgbdFollower(camera, rcfg, **kwargs)

    with TargetCsv(out) as sink:
        summary = replay_rgbd_recording(input, make_follower, sink.write, color_topic=color_topic,
                                        depth_topic=depth_topic, info_topic=info_topic, odom_topic=odom_topic,
                                        fixed_frame=fixed_frame, init_box=box, mount=mount)
    states = ", ".join(f"{k} {v}" for k, v in sorted(summary["states"].items(), key=lambda kv: -kv[1]))
    t = summary["topics"]
    typer.echo(f"wrote {out}: {sink.rows} rows from {summary['frames']} frames of {t.colour} + {t.depth} "
               f"({summary['frame']}; {summary['unpaired']} unpaired images, {summary['no_pose']} without a pose); "
               f"states: {states}; {summary['transitions']} transitions")


def _rgbd_setup(rgbd_config, rgbd_overrides, gallery, person):
    """The RgbdFollowConfig and the follower's gallery arguments of the camera path's options."""
    from pomona.config import load_config
    from pomona.follow.rgbd.config import RgbdFollowConfig
    from pomona.follow.rgbd.factory import gallery_arguments

    rcfg = load_config(RgbdFollowConfig, rgbd_config, rgbd_overrides or [])
    return rcfg, gallery_arguments(rcfg, gallery, person)


@app.command()
@clean_errors
def faults(
    json_path: Annotated[Path, typer.Option("--json", help="Write the campaign's summary here (JSON).")],
    runs: Annotated[int, typer.Option("--runs", min=1, help="Number of randomised runs.")] = 100,
    seed: Annotated[int, typer.Option("--seed", help="Run k uses seed + k.")] = 0,
    scenario: Annotated[str, typer.Option("--scenario")] = "follow-yard",
    duration: Annotated[float, typer.Option("--duration", min=4.0, help="Seconds per run.")] = 10.0,
    jobs: Annotated[int, typer.Option("--jobs", min=1, help="Parallel processes.")] = 1,
    model: Annotated[str, typer.Option("--model", "-m")] = "torso",
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="No progress bar.")] = False,
) -> None:
    """Many short closed-loop runs with injected faults; count invariant violations by fault and invariant."""
    from pomona.cli.main import _run_with_progress
    from pomona.followsim.faults import run_campaign

    summary = _run_with_progress(lambda progress: run_campaign(runs, seed, scenario=scenario, duration=duration,
                                                               jobs=jobs, model=model, progress=progress),
                                 f"{runs} fault runs", quiet)
    _write_json(json_path, summary)
    by = ", ".join(f"{k} {v}" for k, v in summary["violations_by_invariant"].items())
    typer.echo(f"{runs} runs: {summary['violations']} invariant violations ({by}); wrote {json_path}")
    if summary["violations"]:
        _stderr().print(f"{len(summary['failed_runs'])} runs violated an invariant (seeds in {json_path})")


from pomona.cli.follow_gallery import gallery_app as _gallery_app  # noqa: E402

app.add_typer(_gallery_app, name="gallery")
