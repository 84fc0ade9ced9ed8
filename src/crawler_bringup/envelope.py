"""The envelope of a design study (pure): a grid of straight-pipe cells (diameter × true μ ×
incline × roll × robot), the scenario and the ``omnicrawler run`` arguments of a cell, the
outcome of its run (holds / slips / falls / refused) and what the free-body model predicts.

No rclpy, no matplotlib: `crawler_bringup.envelope_command` runs the cells,
`crawler_bringup.envelope_plot.plot_envelope` draws them.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass
from typing import Any

from crawler_model import statics
from crawler_model.config import RobotParams
from crawler_model.design import (
    Pipe,
    RunConfig,
    clamping_case,
    load_run,
    spring_joints,
    spring_torques_nm,
)
from crawler_model.scenario import Scenario, parse_scenario
from crawler_msgs_py.names import PASSIVE_JOINTS

OUTCOMES = ("holds", "slips", "falls", "refused", "error")
DIAMETERS_MM = (65.0, 75.0, 85.0, 100.0)
MUS = (0.45, 0.55, 0.7, 0.9)
INCLINES_DEG = (0.0, 45.0, 90.0)
ROLLS_DEG = (0.0, 90.0)
ROBOTS = ("sea@0.55", "sea@0.7", "springs")
PIPE_LENGTH_M = 2.0  # a straight pipe, as the shipped scenarios
START_M = 0.8  # base_link from the pipe's lower end, m
#: Slips: a module's tracks slipped more than this fraction of the commanded climb (its slip
#: ratio; 30 mm of the default 0.3 m climb), or the robot climbed slower than this fraction of
#: the commanded speed.
SLIP_RATIO_LIMIT = 0.1
MIN_SPEED_FRACTION = 0.8
_REPORT_FIELDS = (
    "climbed_m",
    "mean_speed_mps",
    "max_slip_m",
    "fell",
    "faults",
    "sea_setpoints_nm",
    "verdict",
    "wall_time_s",
    "lockstep_stalls",
)
#: The sim's pipe status when the robot is outside the pipe (an ERROR in the run's faults).
LEFT_THE_PIPE = "robot left the pipe"


@dataclass(frozen=True)
class Robot:
    """A robot configuration: SEAs at J2/J3 clamping online for ``design_mu``
    (``omnicrawler run --sea on --design-mu``), or the spring-only robot (``design_mu`` None)."""

    design_mu: float | None = None

    @classmethod
    def parse(cls, text: str) -> Robot:
        """``springs`` or ``sea@MU``. Raises ValueError otherwise (or for MU ≤ 0)."""
        if text == "springs":
            return cls()
        kind, _, mu = text.partition("@")
        try:
            value = float(mu)
        except ValueError:
            value = math.nan
        if kind != "sea" or not (math.isfinite(value) and value > 0.0):
            raise ValueError(f"robot {text!r}: must be 'springs' or 'sea@MU' with MU > 0")
        return cls(value)

    @property
    def name(self) -> str:
        return "springs" if self.design_mu is None else f"sea@{self.design_mu:g}"

    @property
    def label(self) -> str:
        return "spring-only" if self.design_mu is None else f"SEAs, design μ {self.design_mu:g}"

    @property
    def run_args(self) -> tuple[str, ...]:
        if self.design_mu is None:
            return ("--sea", "off")
        return ("--sea", "on", "--design-mu", f"{self.design_mu:g}")


@dataclass(frozen=True)
class Cell:
    """One straight pipe (diameter mm, true μ, incline deg: 90 vertical, robot roll deg) and
    one robot."""

    diameter_mm: float
    mu: float
    incline_deg: float
    roll_deg: float
    robot: Robot

    @property
    def stem(self) -> str:
        """A file stem naming the cell."""
        return (
            f"envelope_d{self.diameter_mm:g}_mu{self.mu:g}_inc{self.incline_deg:g}"
            f"_roll{self.roll_deg:g}"
        )

    def scenario_data(self) -> dict[str, Any]:
        """The cell's scenario (the format of config/scenarios/*.yaml): a straight pipe from the
        origin whose axis rises at the incline in the x–z plane, friction the true μ."""
        alpha = math.radians(self.incline_deg)
        direction = [round(math.cos(alpha), 12) + 0.0, 0.0, round(math.sin(alpha), 12) + 0.0]
        return {
            "scenario": {
                "description": (
                    f"Envelope cell: straight Ø{self.diameter_mm:g} mm pipe at "
                    f"{self.incline_deg:g}° incline, robot roll {self.roll_deg:g}°, μ {self.mu:g}."
                ),
                "friction_mu": self.mu,
                "pipe": {
                    "diameter_m": self.diameter_mm / 1000.0,
                    "start_m": [0.0, 0.0, 0.0],
                    "direction": direction,
                    "segments": [{"straight": {"length_m": PIPE_LENGTH_M}}],
                },
                "robot": {"axial_position_m": START_M, "roll_deg": self.roll_deg},
            }
        }

    def scenario(self) -> Scenario:
        return parse_scenario(self.scenario_data(), self.stem)

    def to_dict(self) -> dict[str, Any]:
        return {
            "diameter_mm": self.diameter_mm,
            "mu": self.mu,
            "incline_deg": self.incline_deg,
            "roll_deg": self.roll_deg,
            "robot": self.robot.name,
        }


@dataclass(frozen=True)
class RunSettings:
    """How each cell is run: hold ``settle_s``, then crawl up at ``speed_mps`` until
    ``duration_s`` (sim time, s), physics and control at ``physics_hz``."""

    settle_s: float = 1.0
    duration_s: float = 4.0
    speed_mps: float = 0.1
    physics_hz: float = 240.0

    def run_args(self, cell: Cell, scenario_path: str) -> list[str]:
        """``omnicrawler run`` arguments of ``cell`` with its scenario file at
        ``scenario_path``."""
        hz = f"{self.physics_hz:g}"
        return [
            "run",
            "--scenario",
            scenario_path,
            "--mu",
            f"{cell.mu:g}",
            "--settle",
            f"{self.settle_s:g}",
            "--duration",
            f"{self.duration_s:g}",
            "--speed",
            f"{self.speed_mps:g}",
            "--physics-hz",
            hz,
            "--rate",
            hz,
            "--json",
            *cell.robot.run_args,
        ]

    @property
    def climb_m(self) -> float:
        """The commanded climb after the settle, m."""
        return self.speed_mps * (self.duration_s - self.settle_s)

    @property
    def timeout_s(self) -> float:
        """Wall time after which a cell's run counts as hung, s."""
        return 60.0 + 10.0 * self.duration_s


def grid(
    diameters_mm: Iterable[float] = DIAMETERS_MM,
    mus: Iterable[float] = MUS,
    inclines_deg: Iterable[float] = INCLINES_DEG,
    rolls_deg: Iterable[float] = ROLLS_DEG,
    robots: Iterable[Robot] = tuple(Robot.parse(r) for r in ROBOTS),
) -> list[Cell]:
    """Every cell of the grid, robot-major (then incline, roll, diameter, μ)."""
    return [
        Cell(d, mu, inc, roll, robot)
        for robot in robots
        for inc in inclines_deg
        for roll in rolls_deg
        for d in diameters_mm
        for mu in mus
    ]


@dataclass(frozen=True)
class Outcome:
    """What a cell's run did: one of `OUTCOMES`, a one-line reason, and the run's report
    fields (`_REPORT_FIELDS`; None when it did not run)."""

    outcome: str
    message: str
    report: dict[str, Any] | None = None


def classify(returncode: int, stdout: str, stderr: str, settings: RunSettings) -> Outcome:
    """The outcome of one ``omnicrawler run --json`` of ``settings`` (its exit code and
    output).

    refused: exit 1 with an ``infeasible: ...`` line (no J2/J3 torque holds the design case);
    falls: it fell (> 0.05 m behind its best position), lost the wall or left the pipe (the
    sim's `LEFT_THE_PIPE` status: the chain buckled out of it); slips: it stayed but
    a module's tracks slipped more than `SLIP_RATIO_LIMIT` × the commanded climb, or it climbed
    slower than `MIN_SPEED_FRACTION` × the commanded speed; holds: otherwise; error: any other
    exit or output.
    """
    lines = stderr.strip().splitlines()
    if returncode == 1:
        refusal = next((line for line in lines if line.startswith("infeasible:")), None)
        if refusal is not None:
            return Outcome("refused", refusal)
    if returncode != 0:
        return Outcome("error", f"exit {returncode}: {lines[-1] if lines else 'no output'}")
    try:
        full = json.loads(stdout)
        report = {k: full[k] for k in _REPORT_FIELDS}
    except (ValueError, KeyError, TypeError) as exc:
        return Outcome("error", f"unreadable run report: {exc}")
    faults = report["faults"]
    lost = any(f.startswith("lost wall contact") or LEFT_THE_PIPE in f for f in faults)
    if report["fell"] or lost:
        return Outcome("falls", report["verdict"], report)
    speed = settings.speed_mps
    slow = report["mean_speed_mps"] < MIN_SPEED_FRACTION * speed
    if slow or report["max_slip_m"] > SLIP_RATIO_LIMIT * settings.climb_m:
        return Outcome(
            "slips",
            f"mean {report['mean_speed_mps']:+.4f} m/s (commanded {speed:g}), max slip "
            f"{1000 * report['max_slip_m']:.1f} mm",
            report,
        )
    return Outcome("holds", report["verdict"], report)


@dataclass(frozen=True)
class Prediction:
    """The free-body model's verdict on a cell: ``outcome`` holds / slips (no static
    equilibrium without slip at the true μ) / refused (the SEA design case is infeasible);
    ``holding_mu``: the least μ the robot's joint torques hold at (None: none ≤
    `crawler_model.infeasibility.MU_SEARCH_MAX`); ``grip_margin`` = true μ / holding μ
    (≥ 1 holds; None without a holding μ, inf — "inf" in the JSON — at holding μ 0);
    ``torque_nm``: τ1..τ4, Nm."""

    outcome: str
    holding_mu: float | None
    grip_margin: float | None
    torque_nm: tuple[float, ...] | None
    message: str = ""


class FreeBodyModel:
    """What `crawler_model.statics` predicts for the cells, with the robot `omnicrawler run`
    builds (config/run.yaml): the spring-only robot's four springs as wound up in the cell's
    pipe, or the SEA robot's J1/J4 springs with J2/J3 at the design case's clamping (the
    plan's `clamping_case`: design μ / margin; the online setpoints start there). The holding μ
    of those torques in the cell's pipe (free-body model, incline and roll) is compared with
    the true μ. Cached per pipe and robot (μ only enters the comparison)."""

    def __init__(self, params: RobotParams | None = None, run: RunConfig | None = None) -> None:
        self.params = RobotParams.from_yaml() if params is None else params
        self.run = load_run() if run is None else run
        self._cache: dict[tuple[Any, ...], tuple[float | None, tuple[float, ...] | None, str]] = {}

    def predict(self, cell: Cell) -> Prediction:
        key = (cell.diameter_mm, cell.incline_deg, cell.roll_deg, cell.robot)
        if key not in self._cache:
            self._cache[key] = self._holding(cell)
        holding, torques, refusal = self._cache[key]
        if torques is None:
            return Prediction("refused", None, None, None, refusal)
        if holding is None:
            return Prediction("slips", None, None, torques, "no equilibrium at any μ")
        margin = cell.mu / holding if holding > 0.0 else math.inf
        return Prediction("holds" if margin >= 1.0 else "slips", holding, margin, torques)

    def _holding(self, cell: Cell) -> tuple[float | None, tuple[float, ...] | None, str]:
        params, scenario = self.params, cell.scenario()
        pipe = Pipe.of(scenario)
        if cell.robot.design_mu is None:
            joints = spring_joints(params, self.run.springs, pipe.diameter_m)
            torques = tuple(joints[j]["preload_nm"] for j in PASSIVE_JOINTS)
        else:
            try:
                clamp = clamping_case(
                    params,
                    pipe,
                    spring_torques_nm(params, self.run, scenario),
                    cell.robot.design_mu,
                    self.run.sea_online.margin,
                )
            except ValueError as exc:
                return None, None, str(exc)
            assert clamp.torque_nm is not None  # feasible
            torques = clamp.torque_nm
        holding = statics.holding_mu(
            params, pipe.diameter_m, torques, "freebody", pipe.incline_deg, pipe.roll_deg
        )
        return holding, tuple(round(t, 6) for t in torques), ""


def agrees(outcome: str, prediction: Prediction) -> bool | None:
    """Whether the run did what the model predicts (slips and falls both count as "does not
    hold"); None for a cell that did not run."""
    if outcome == "error":
        return None
    return {"falls": "slips"}.get(outcome, outcome) == prediction.outcome


def record(cell: Cell, outcome: Outcome, prediction: Prediction) -> dict[str, Any]:
    """The JSON record of one cell."""
    model = asdict(prediction)
    if model["grip_margin"] is not None:
        model["grip_margin"] = (
            round(model["grip_margin"], 4) if math.isfinite(model["grip_margin"]) else "inf"
        )
    if model["holding_mu"] is not None:
        model["holding_mu"] = round(model["holding_mu"], 4)
    return {
        **cell.to_dict(),
        "outcome": outcome.outcome,
        "message": outcome.message,
        "run": outcome.report,
        "model": model,
        "agrees": agrees(outcome.outcome, prediction),
    }


def summarise(records: Sequence[dict[str, Any]], robots: Sequence[str]) -> dict[str, Any]:
    """Per robot: how many cells had each outcome, and the cells where the run and the model
    disagree (as "D mm / μ / incline° / roll°: run outcome, model outcome")."""
    out: dict[str, Any] = {}
    for robot in robots:
        mine = [r for r in records if r["robot"] == robot]
        counts = {o: sum(1 for r in mine if r["outcome"] == o) for o in OUTCOMES}
        out[robot] = {
            **counts,
            "disagreements": [
                f"Ø{r['diameter_mm']:g} mm, μ {r['mu']:g}, {r['incline_deg']:g}°, roll "
                f"{r['roll_deg']:g}°: {r['outcome']}, model {r['model']['outcome']}"
                for r in mine
                if r["agrees"] is False
            ],
        }
    return out


def summary_table(summary: dict[str, Any]) -> str:
    """Markdown table of `summarise`'s counts per robot."""
    head = ["robot", *OUTCOMES, "model disagrees"]
    rows = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for robot, s in summary.items():
        cells = [robot, *(str(s[o]) for o in OUTCOMES), str(len(s["disagreements"]))]
        rows.append("| " + " | ".join(cells) + " |")
    return "\n".join(rows)
