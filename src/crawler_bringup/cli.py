"""The ``omnicrawler`` command line: one entry point, subcommands from a registry.

A subcommand is a `Subcommand` (name, help, add_arguments, handler) in `SUBCOMMANDS`; adding
one (e.g. ``run``) is one more entry there. Handlers return the exit code: 0 ok, 1 infeasible
design, 2 bad input (raised as `UsageError`, printed as one line on stderr); Ctrl-C exits 130
with one line.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from crawler_bringup import bag, envelope_command
from crawler_bringup import run as run_command
from crawler_bringup.arguments import PLOT_SUFFIXES, number, number_list, output_file
from crawler_bringup.errors import UsageError
from crawler_bringup.statics_plots import plot_sweep
from crawler_model import geometry, statics
from crawler_model.config import RobotParams
from crawler_model.sweep import Sweep, sweep

EXIT_OK, EXIT_INFEASIBLE, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130
SWEEP_MUS = (0.4, 0.55, 0.7, 0.9)
MIN_STEP_MM = 0.1  # --sweep: diameter step
MAX_MUS = 20  # --sweep: values of --mus
MAX_SWEEP_CASES = 2000  # --sweep: diameters × μ (each an LP solve, 2–7 ms here)
_mu = number(0.0, 2.0, lo_open=True)


def _usage(message: str) -> UsageError:
    return UsageError(f"omnicrawler stiffness: error: {message}")


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # type: ignore[override]  # raise instead of exit
        raise UsageError(f"{self.prog}: error: {message}")


@dataclass(frozen=True)
class Subcommand:
    """One ``omnicrawler <name>`` subcommand."""

    name: str
    help: str
    add_arguments: Callable[[argparse.ArgumentParser], None]
    handler: Callable[[argparse.Namespace], int]


# ---------------------------------------------------------------------------------- stiffness


def _four_floats(text: str) -> tuple[float, ...]:
    values = number_list(number(-10.0, 10.0, "Nm"), 4)(text)
    if len(values) != 4:
        raise argparse.ArgumentTypeError(f"need 4 comma-separated numbers, got {text!r}")
    return values


def _add_stiffness_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--diameter",
        type=number(0.0, 1.0, "m", lo_open=True),
        help="pipe diameter D, m, within the robot's range (default: robot.yaml)",
    )
    parser.add_argument("--mu", type=_mu, help="friction coefficient (needed for one design)")
    parser.add_argument(
        "--incline-deg", type=number(-90.0, 90.0, "deg"), default=90.0, help="90 vertical, 0 level"
    )
    parser.add_argument(
        "--roll-deg",
        type=number(-180.0, 180.0, "deg"),
        default=0.0,
        help="robot roll about the axis",
    )
    parser.add_argument(
        "--model", choices=statics.MODELS, default="freebody", help="equilibrium equations"
    )
    parser.add_argument(
        "--margin", type=number(1.0, 10.0), default=1.0, help="torque safety factor >= 1"
    )
    parser.add_argument(
        "--any-sign", action="store_true", help="let the LP choose either torque sign"
    )
    parser.add_argument(
        "--torques",
        type=_four_floats,
        metavar="T1,T2,T3,T4",
        help="skip the LP: stiffness of these joint torques (Nm) and the least μ they hold at",
    )
    parser.add_argument("--sweep", action="store_true", help="torques/stiffness vs D for --mus")
    parser.add_argument(
        "--mus", type=number_list(_mu, MAX_MUS), default=SWEEP_MUS, help="μ list of --sweep"
    )
    parser.add_argument(
        "--step-mm",
        type=number(MIN_STEP_MM, 100.0, "mm"),
        help="--sweep step (default 1 with --plot, else 5)",
    )
    parser.add_argument(
        "--plot", type=output_file(PLOT_SUFFIXES), metavar="PNG", help="--sweep chart file"
    )
    parser.add_argument("--json", action="store_true", help="one JSON object on stdout")
    parser.add_argument("--config", type=Path, help="robot.yaml (default: installed/source one)")


def _run_stiffness(args: argparse.Namespace) -> int:
    if args.torques is not None and args.sweep:
        raise _usage("--torques and --sweep exclude each other")
    if args.plot is not None and not args.sweep:
        raise _usage("--plot needs --sweep")
    try:
        params = RobotParams.from_yaml(args.config)
        diameter = params.design_pipe_diameter_m if args.diameter is None else args.diameter
        if args.sweep:
            return _sweep(args, params)
        if args.torques is not None:
            return _given_torques(args, params, diameter)
        if args.mu is None:
            raise _usage("--mu is required (or --torques/--sweep)")
        case = statics.PipeCase(diameter, args.mu, args.incline_deg, args.roll_deg)
        result = statics.solve(params, case, args.model, args.margin, not args.any_sign)
    except (ValueError, OSError) as exc:  # GeometryError is a ValueError
        raise _usage(str(exc)) from exc
    if args.json:
        print(json.dumps(result.to_dict()))
    elif result.feasible:
        print(_solution_text(params, result, args))
    if not result.feasible:
        print(result.message, file=sys.stderr)
        return EXIT_INFEASIBLE
    return EXIT_OK


def _header(
    params: RobotParams, label: str, args: argparse.Namespace, diameter: float, mu: float | None
) -> str:
    mu_text = "" if mu is None else f", μ = {mu:g}"
    return (
        f"OmniCrawler statics [{label}]: Ø{diameter * 1e3:.1f} mm pipe{mu_text}, incline "
        f"{args.incline_deg:g}°, roll {args.roll_deg:g}°, margin {args.margin:g}, "
        f"robot weight {params.total_weight_n:.3f} N"
    )


def _joint_lines(
    windup: Sequence[float], torques: Sequence[float], k: Sequence[float]
) -> list[str]:
    lines = ["joint    τ [Nm]   Δθ [deg]   k [Nm/deg]"]
    lines += [f"  J{j + 1}  {torques[j]:8.4f}   {windup[j]:8.2f}   {k[j]:10.5f}" for j in range(4)]
    return lines


def _solution_text(params: RobotParams, r: statics.StaticsResult, args: argparse.Namespace) -> str:
    assert r.friction_n and r.normal_n and r.torque_nm and r.stiffness_nm_per_deg
    lines = [
        _header(params, r.model, args, r.case.diameter_m, r.case.mu),
        f"link angles   θ1 = {r.theta_deg[0]:.2f}°   θ2 = {r.theta_deg[1]:.2f}°",
        "module   F [N]    N [N]   N top [N]   N bottom [N]   |F|/(μN)",
    ]
    for i in range(3):
        if r.normal_ends_n is None:
            ends = f"{'-':>11}   {'-':>12}"
        else:
            ends = f"{r.normal_ends_n[i][0]:11.3f}   {r.normal_ends_n[i][1]:12.3f}"
        grip = abs(r.friction_n[i]) / (r.case.mu * r.normal_n[i]) if r.normal_n[i] > 0 else 0.0
        lines.append(
            f"  {i + 1}   {r.friction_n[i]:7.3f}  {r.normal_n[i]:7.3f}{ends}   {grip:8.2f}"
        )
    lines += _joint_lines(r.windup_deg, r.torque_nm, r.stiffness_nm_per_deg)
    lines.append(
        f"Σ|τ| = {sum(abs(t) for t in r.torque_nm):.4f} Nm   "
        f"equilibrium residual max|Ax − b| = {r.residual:.1e}"
    )
    unsprung = [f"J{j + 1}" for j, t in enumerate(r.torque_nm) if abs(t) < 1e-6]
    if unsprung:
        lines.append(
            f"note: {', '.join(unsprung)} need no torque at this optimum, a neutral balance that "
            "nothing holds; this is a lower bound, not a spring design (docs/statics.md: "
            "size for every orientation, or compare --model paper)"
        )
    return "\n".join(lines)


def _given_torques(args: argparse.Namespace, params: RobotParams, diameter: float) -> int:
    statics.check_margin(args.margin)
    torques = tuple(args.margin * t for t in args.torques)
    limit = params.joint_torque_limit_nm
    over = [f"J{j + 1} {t:g}" for j, t in enumerate(torques) if abs(t) > limit]
    if over:
        raise _usage(
            f"--torques × --margin: {', '.join(over)} Nm beyond the joint torque limit "
            f"±{limit:g} Nm (robot.yaml springs.joint_torque_limit_nm)"
        )
    k = geometry.stiffness_from_torques(params, diameter, torques)
    holds_at = statics.holding_mu(
        params, diameter, torques, args.model, args.incline_deg, args.roll_deg
    )
    out = {
        "model": args.model,
        "feasible": holds_at is not None,
        "diameter_m": diameter,
        "margin": args.margin,
        "theta_deg": geometry.theta_deg(params, diameter),
        "windup_deg": geometry.windup_deg(params, diameter),
        "friction_n": None,
        "normal_n": None,
        "torque_nm": torques,
        "stiffness_nm_per_deg": k,
        "holding_mu": holds_at,
    }
    if args.json:
        print(json.dumps(out))
        return EXIT_OK
    t1, t2 = out["theta_deg"]
    holds = (
        f"these torques hold the chain ({args.model} model) for μ ≥ {holds_at:.3f}"
        if holds_at is not None
        else f"these torques satisfy no equilibrium of the {args.model} model "
        f"(μ ≤ {statics.MU_SEARCH_MAX:g})"
    )
    lines = [
        _header(params, "given torques", args, diameter, None),
        f"link angles   θ1 = {t1:.2f}°   θ2 = {t2:.2f}°",
        *_joint_lines(out["windup_deg"], torques, k),
        holds,
    ]
    print("\n".join(lines))
    return EXIT_OK


def _sweep(args: argparse.Namespace, params: RobotParams) -> int:
    step = args.step_mm if args.step_mm is not None else (1.0 if args.plot else 5.0)
    lo, hi = params.pipe_diameter_range_m
    cases = (math.floor((hi - lo) / (step * 1e-3) + 1e-6) + 1) * len(args.mus)
    if cases > MAX_SWEEP_CASES:
        raise _usage(
            f"--sweep: {cases} cases (diameters every {step:g} mm × {len(args.mus)} μ), at "
            f"most {MAX_SWEEP_CASES}: raise --step-mm or give fewer --mus"
        )
    diameters = np.arange(lo, hi + 1e-9, step * 1e-3)
    sw = sweep(
        params,
        diameters,
        args.mus,
        args.model,
        args.incline_deg,
        args.roll_deg,
        args.margin,
        not args.any_sign,
    )
    if args.plot is not None:
        plot_sweep(sw, args.plot)
    if args.json:
        print(json.dumps(sw.to_dict()))
    elif args.plot is not None:
        print(
            f"wrote {args.plot} ({diameters.size} diameters × {len(args.mus)} μ, "
            f"{int(sw.feasible.sum())} feasible)"
        )
    else:
        print(_sweep_text(sw, args))
    return EXIT_OK


def _sweep_text(sw: Sweep, args: argparse.Namespace) -> str:
    def cell(v: float, fmt: str) -> str:
        return f"{'—':>8}" if np.isnan(v) else format(v, fmt)

    lines = [
        f"OmniCrawler statics sweep [{sw.model}]: incline {args.incline_deg:g}°, roll "
        f"{args.roll_deg:g}°, margin {args.margin:g}; τ in Nm, k in Nm/deg, — = infeasible"
    ]
    for k, mu in enumerate(sw.mus):
        lines.append(f"μ = {mu:g}")
        lines.append(
            " D [mm]"
            + "".join(f"{'τ' + str(j + 1):>8}" for j in range(4))
            + "  "
            + "".join(f"{'k' + str(j + 1):>9}" for j in range(4))
        )
        for i, diameter in enumerate(sw.diameters_m):
            tau = "".join(cell(v, "8.4f") for v in sw.torque_nm[i, k])
            stiff = "".join(" " + cell(v, "8.5f") for v in sw.stiffness_nm_per_deg[i, k])
            lines.append(f"{diameter * 1e3:7.1f}{tau}  {stiff}")
    return "\n".join(lines)


# ---------------------------------------------------------------------------------- registry

SUBCOMMANDS: list[Subcommand] = [
    Subcommand(
        "stiffness",
        "joint torques and spring stiffness from the statics optimiser",
        _add_stiffness_arguments,
        _run_stiffness,
    ),
    Subcommand(
        "run",
        "run a scenario: the bridge and the controllers in one process",
        run_command.add_arguments,
        run_command.handler,
    ),
    Subcommand(
        "bag",
        "telemetry bags: recover one whose writer died (omnicrawler run --log, then a crash)",
        bag.add_arguments,
        bag.handler,
    ),
    Subcommand(
        "envelope",
        "design study: holds / slips / falls over pipe diameter, μ, incline and roll",
        envelope_command.add_arguments,
        envelope_command.handler,
    ),
]


def build_parser(subcommands: Sequence[Subcommand] | None = None) -> argparse.ArgumentParser:
    """The ``omnicrawler`` parser: one subparser per subcommand (default: `SUBCOMMANDS`)."""
    parser = _Parser(prog="omnicrawler", description="OmniCrawler in-pipe robot tools")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for command in SUBCOMMANDS if subcommands is None else subcommands:
        sub_parser = sub.add_parser(command.name, help=command.help, description=command.help)
        command.add_arguments(sub_parser)
        sub_parser.set_defaults(handler=command.handler)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``omnicrawler``; returns the exit code (0 ok, 1 infeasible, 2 bad input, 130
    Ctrl-C)."""
    try:
        args = build_parser().parse_args(argv)
        return args.handler(args)
    except UsageError as exc:
        print(" ".join(str(exc).split()), file=sys.stderr)  # exactly one line
        return EXIT_USAGE
    except SystemExit as exc:  # --help
        return int(exc.code or 0)
    except KeyboardInterrupt:
        print("omnicrawler: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


if __name__ == "__main__":
    sys.exit(main())
