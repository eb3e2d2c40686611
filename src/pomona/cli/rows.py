"""``pomona rows …``: the rolling 2D lidar and the navigation line between tree rows (seed 004)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from pomona.cli.common import clean_errors

app = typer.Typer(help="Rolling 2D lidar: 3D assembly, motion compensation and the navigation line between tree "
                       "rows (seed 004).", no_args_is_help=True)


def _load_cfg(config: Optional[Path], overrides: Optional[list[str]]):
    from pomona.config import load_config
    from pomona.rows.config import RowsConfig

    return load_config(RowsConfig, config, overrides or [])


def _refuse_existing(paths: list[Optional[Path]], overwrite: bool) -> None:
    from pomona.errors import InputError

    for p in paths:
        if p is not None and p.exists() and not overwrite:
            raise InputError("output exists already (pass --overwrite to replace it)", path=p)


@app.command("plan")
@clean_errors
def plan_cmd(
    phi: Annotated[float, typer.Option("--phi", help="Roll angular range φ (deg).")] = 60.0,
    omega: Annotated[float, typer.Option("--omega", help="Roll speed ω (deg/s).")] = 7.5,
    rate: Annotated[float, typer.Option("--rate", help="2D lidar scan rate f (Hz).")] = 30.0,
    range_m: Annotated[float, typer.Option("--range", help="Lidar range ρ (m).")] = 25.0,
    hfov: Annotated[float, typer.Option("--hfov", help="Lidar in-plane field of view (deg).")] = 270.0,
    height: Annotated[float, typer.Option("--height", help="Lidar optical centre above the ground d (m).")] = 0.489,
    row_distance: Annotated[float, typer.Option("--row-distance", help="Closest distance to a tree row D (m).")] = 0.95,
    row_spacing: Annotated[float, typer.Option("--row-spacing", help="Row spacing (m); the cuboid is twice as wide.")] = 4.0,
    cuboid_height: Annotated[float, typer.Option("--cuboid-height", help="Height of the trunk cuboid (m).")] = 1.2,
    speed: Annotated[float, typer.Option("--speed", help="Driving speed v for the moving case (m/s).")] = 0.5,
    v_max: Annotated[float, typer.Option("--v-max", help="Speed the roll speed must allow (m/s).")] = 1.0,
    json_out: Annotated[bool, typer.Option("--json", help="Print the figures as JSON.")] = False,
) -> None:
    """The design calculator of seed 004 §2.2 (eqs. 1–11): FoV height, resolution, roll period, coverage, ω_min."""
    from pomona.rows.plan import plan

    p = plan(phi_deg=phi, omega_deg_s=omega, scan_rate_hz=rate, range_m=range_m, hfov_deg=hfov, mount_height_m=height,
             row_distance_m=row_distance, row_spacing_m=row_spacing, cuboid_height_m=cuboid_height, speed_m_s=speed,
             v_max_m_s=v_max)
    if json_out:
        import json

        typer.echo(json.dumps(p.to_dict(), indent=2))
        return
    rows = p.lines()
    w0 = max(len(r[0]) for r in rows)
    w1 = max(len(r[1]) for r in rows)
    for label, value, unit, eq in rows:
        typer.echo(f"{label:<{w0}}  {value:>{w1}} {unit:<5} {eq}")


@app.command("navline")
@clean_errors
def navline_cmd(
    input: Annotated[Path, typer.Argument(help="A recording with /scan, /servo, /wheels, /imu (e.g. from `pomona sim rows-centre`).")],
    out: Annotated[Path, typer.Option("--out", "-o", help="CSV of the navigation line per frame: stamp_ns,k,b (y = k·x + b in O3d).")] = Path("navlines.csv"),
    mcap: Annotated[Optional[Path], typer.Option("--mcap", help="Also write an MCAP for Foxglove: cloud, trunk points, row and navigation lines.")] = None,
    json_path: Annotated[Optional[Path], typer.Option("--json", help="Write a run summary (frames, status, stage times; errors when the recording has truth).")] = None,
    figure: Annotated[Optional[Path], typer.Option("--figure", help="Write a PNG of the last frame (or --frame) with its lines.")] = None,
    frame: Annotated[Optional[int], typer.Option("--frame", help="Frame index for --figure.")] = None,
    config: Annotated[Optional[Path], typer.Option("--config", help="YAML of RowsConfig.")] = None,
    overrides: Annotated[Optional[list[str]], typer.Option("--set", help="RowsConfig override, e.g. --set split.row_width=12 --set motion.enabled=false.")] = None,
    overwrite: Annotated[bool, typer.Option("--overwrite", help="Replace outputs that exist.")] = False,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="No progress bar.")] = False,
) -> None:
    """Assemble the rolled scans into 3D frames and fit the navigation line of each (seed 004 §2.3–§2.5)."""
    from pomona.cli.main import _run_with_progress
    from pomona.rows.report import run_navline

    cfg = _load_cfg(config, overrides)
    _refuse_existing([out, mcap, json_path, figure], overwrite)
    summary = _run_with_progress(lambda progress: run_navline(input, cfg, out=out, mcap=mcap, json_path=json_path,
                                                              figure=figure, frame=frame, progress=progress),
                                 f"rows navline {input.name}", quiet)
    for line in summary.lines():
        typer.echo(line)


@app.command("evaluate")
@clean_errors
def evaluate_cmd(
    navlines: Annotated[Path, typer.Argument(help="A stamp_ns,k,b CSV (pomona rows navline).")],
    truth: Annotated[Path, typer.Option("--truth", help="The simulated recording the lines came from (its /truth topics).")],
    outer: Annotated[bool, typer.Option("--outer", help="Compare with the rows beyond the adjacent ones (seed §3.2.4).")] = False,
    json_out: Annotated[bool, typer.Option("--json", help="Print the errors as JSON.")] = False,
) -> None:
    """Angle and distance errors of navigation lines against the simulator's truth (seed 004 §3.2.2)."""
    from pomona.rows.report import evaluate_csv

    ev = evaluate_csv(navlines, truth, outer=outer)
    if json_out:
        import json

        typer.echo(json.dumps(ev.to_dict(), indent=2))
    else:
        for line in ev.lines():
            typer.echo(line)


@app.command("calibrate")
@clean_errors
def calibrate_cmd(
    input: Annotated[Path, typer.Argument(help="A recording of one full servo revolution in a room (e.g. `pomona sim rows-room`).")],
    out: Annotated[Path, typer.Option("--out", "-o", help="YAML with the calibrated assembly.extrinsic_* (use with `rows navline --config`).")] = Path("extrinsics.yaml"),
    json_path: Annotated[Optional[Path], typer.Option("--json", help="Also write the result and the per-iteration history as JSON.")] = None,
    config: Annotated[Optional[Path], typer.Option("--config", help="YAML of RowsConfig (topics; the prior extrinsics).")] = None,
    overrides: Annotated[Optional[list[str]], typer.Option("--set", help="RowsConfig override, e.g. --set servo_topic=/encoder.")] = None,
    overwrite: Annotated[bool, typer.Option("--overwrite", help="Replace outputs that exist.")] = False,
) -> None:
    """Calibrate the lidar-to-servo extrinsics from one revolution (seed 004 §3.1.1, Alismail & Browning)."""
    import json

    from pomona.rows.calibrate_run import calibrate_recording

    cfg = _load_cfg(config, overrides)
    _refuse_existing([out, json_path], overwrite)
    cal = calibrate_recording(input, cfg)
    res = cal.result
    typer.echo(f"{cal.beams:,} beams; estimated {', '.join(res.estimated)} (roll and t_x are unobservable: kept at the prior)")
    typer.echo("iteration  misalignment °   mm     step °      mm     rms mm  pairs")
    for h in res.history:
        typer.echo(f"{h.iteration:>9}  {h.rotation_deg:>12.4f} {h.translation_mm:>6.2f}  {h.step_deg:>9.2e} {h.step_mm:>8.2e}"
                   f"  {h.rms_mm:>7.2f} {h.pairs:>6}")
    e = res.extrinsics
    typer.echo(f"{'converged' if res.converged else 'NOT converged'} after {res.iterations} iterations: "
               f"rpy {', '.join(f'{v:.4f}' for v in __import__('numpy').degrees(e.rpy))} deg, "
               f"xyz {', '.join(f'{1000 * v:.2f}' for v in e.xyz)} mm")
    err = cal.errors()
    if err is not None:
        typer.echo("error against the simulator's truth: " + ", ".join(f"{k} {v:+.4f}" for k, v in err.items()))
    out.write_text(cal.yaml_text())
    typer.echo(f"wrote {out}")
    if json_path is not None:
        json_path.write_text(json.dumps({**res.to_dict(), "beams": cal.beams, "truth_error": err}, indent=2))
        typer.echo(f"wrote {json_path}")
