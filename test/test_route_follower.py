"""The route follower's pure core (every transition, mismatches, services, clock reset) and the
route file schema."""

import math
from dataclasses import replace
from pathlib import Path

import pytest
import yaml
from scipy.spatial.transform import Rotation

from crawler_control.route_config import ROUTE_FOLLOWER_SPECS, RouteFollowerConfig
from crawler_control.route_follower import RouteFollower
from crawler_control.route_io import RouteMeasurement, State
from crawler_model.config import config_dir
from crawler_model.params import defaults
from crawler_model.route import RouteError, load_route, parse_route
from crawler_msgs_py.messages import roll_about_axis

C = RouteFollowerConfig.from_params()
BEND = parse_route(
    {
        "route": {
            "segments": [
                {"straight": {"length_m": 0.6}},
                {"bend": {"angle_deg": 90, "radius_m": 0.2, "roll_deg": 30}},
                {"straight": {"length_m": 0.3}},
            ]
        }
    }
)
STRAIGHT = parse_route({"route": {"segments": [{"straight": {"length_m": 0.5}}]}})


def orientation(turn_deg=0.0, roll_deg=0.0):
    """Body x turned from world z toward world x by ``turn_deg``, rolled about itself."""
    q = Rotation.from_euler("y", turn_deg - 90.0, degrees=True)
    return tuple((q * Rotation.from_euler("x", roll_deg, degrees=True)).as_quat())


def m(t, d, v=0.0, turn_deg=0.0, roll_deg=0.0):
    return RouteMeasurement(t, d, v, orientation(turn_deg, roll_deg))


class Drive:
    """Feeds the core: each step advances ``speed × dt`` along the route (a perfect robot)."""

    def __init__(self, route=BEND, config=C):
        self.core = RouteFollower(config)
        self.t, self.d, self.turn, self.out = 0.0, 0.0, 0.0, None
        ok, _ = self.core.start(self.t, route)
        assert ok

    def step(self, dt=0.02, speed=None, turn_deg=None, roll_deg=0.0):
        v = self.out.crawl_speed_mps if speed is None and self.out is not None else speed or 0.0
        v = v or 0.0
        self.t += dt
        self.d += v * dt
        if turn_deg is not None:
            self.turn = turn_deg
        self.out = self.core.update(m(self.t, self.d, v, self.turn, roll_deg))
        return self.out

    def until(self, state, n=2000, **kw):
        for _ in range(n):
            self.step(**kw)
            if self.core.state is state:
                return self.out
        raise AssertionError(f"never {state}: {self.core.state} {self.core.error}")


def test_a_straight_route_crawls_slows_stops_at_its_end_and_is_done():
    run = Drive(STRAIGHT)
    assert run.step(speed=0.0).crawl_speed_mps == C.cruise_speed_mps
    speeds = []
    while run.core.state is State.CRAWLING:
        speeds.append(run.step().crawl_speed_mps)
    assert C.approach_speed_mps in speeds and speeds[-1] == 0.0
    assert run.core.state is State.STOPPING
    assert run.d == pytest.approx(0.5, abs=C.approach_speed_mps * 0.02 + 1e-9)
    out = run.until(State.DONE)
    assert out.crawl_speed_mps == 0.0 and run.core.segments_done == 1 and run.core.finished
    assert run.step().crawl_speed_mps is None  # held: one zero, then nothing


def test_a_bend_stop_before_roll_about_the_measured_axis_traverse_and_resume():
    run = Drive()
    run.until(State.STOPPING)
    assert run.core.route_m == pytest.approx(0.6 - C.stop_before_bend_m, abs=1e-3)
    out = run.until(State.ALIGNING)
    assert out.crawl_speed_mps == 0.0
    request = out.roll  # asked on entering the state
    assert request is not None and request.axis == pytest.approx((0, 0, 1), abs=1e-9)
    assert request.target_rad == pytest.approx(math.radians(30))
    assert run.step().roll is None  # asked once
    run.core.roll_state("done")  # an earlier alignment's: ignored
    assert run.core.state is State.ALIGNING
    run.core.roll_state("aligning")
    run.core.roll_state("done")
    assert run.core.state is State.TRAVERSING
    assert run.step().crawl_speed_mps == C.traverse_speed_mps
    assert run.core.segments_done == 1
    run.step(turn_deg=40.0)
    assert run.core.state is State.TRAVERSING
    out = run.step(turn_deg=90.0 - C.bend_done_tolerance_deg + 1)
    assert run.core.state is State.CRAWLING and out.crawl_speed_mps == C.cruise_speed_mps
    assert run.core.segments_done == 2
    # the new straight's axis is taken while module 2 settles, then a turn off it is a bend
    run.step(turn_deg=90.0)
    run.until(State.DONE, turn_deg=90.0)
    assert run.core.segments_done == 3
    assert run.core.route_m == pytest.approx(BEND.length_m, abs=0.01)


def test_a_bend_where_none_was_expected_fails_and_holds():
    run = Drive()
    run.step(speed=0.1)
    run.step(turn_deg=C.bend_detect_deg + 1)
    assert run.core.state is State.FAILED
    assert "a bend where none was expected" in run.core.error and "straight 0" in run.core.error
    assert run.out.crawl_speed_mps == 0.0
    assert run.step().crawl_speed_mps is None


def _traversing():
    run = Drive()
    run.until(State.ALIGNING)
    run.step()
    run.core.roll_state("aligning")
    run.core.roll_state("done")
    return run


def test_a_straight_far_longer_than_planned_no_bend_comes_fails():
    run = _traversing()
    out = run.until(State.FAILED, n=5000)
    assert out.crawl_speed_mps == 0.0
    assert "bend 1 not where planned: turned 0° of 90°" in run.core.error
    planned_end = 0.6 + BEND.segments[1].length_m
    assert run.core.route_m > planned_end + C.length_tolerance_m


def test_turning_more_than_the_bend_fails():
    run = _traversing()
    run.step(turn_deg=90.0 + C.bend_overturn_deg + 1)
    assert run.core.state is State.FAILED
    assert run.core.error == "bend 1: the pipe turned 116°, planned 90°"


@pytest.mark.parametrize("phase", ["aborted", "cancelled"])
def test_roll_alignment_ending_without_done_fails(phase):
    run = Drive()
    run.until(State.ALIGNING)
    run.step()
    run.core.roll_state("aligning")
    run.core.roll_state(phase, "imu stale")
    assert run.core.state is State.FAILED and f"bend 1 {phase}: imu stale" in run.core.error


def test_roll_alignment_not_done_in_time_fails():
    run = Drive()
    run.until(State.ALIGNING)
    run.until(State.FAILED, n=int(C.align_timeout_s / 0.02) + 10)
    assert "not done in" in run.core.error


def test_pause_holds_start_resumes_and_the_roll_is_asked_again():
    run = Drive()
    assert run.until(State.ALIGNING).roll is not None
    run.step()
    assert run.core.pause()[0]
    out = run.step()
    assert out.crawl_speed_mps == 0.0 and out.cancel_roll  # the running alignment is stopped
    assert run.core.state is State.PAUSED and run.step().crawl_speed_mps is None
    assert run.core.pause() == (False, "not running (paused)")
    ok, message = run.core.start(run.t)
    assert ok and message.startswith("resumed (aligning")
    assert run.step().roll is not None


def test_cancel_holds_and_start_begins_the_route_again_from_there():
    run = Drive(STRAIGHT)
    for _ in range(50):
        run.step()
    assert run.core.cancel() == (True, "cancelled")
    assert run.step().crawl_speed_mps == 0.0 and run.core.state is State.CANCELLED
    assert run.core.cancel()[0] is False
    assert run.core.start(run.t)[0]
    run.step(speed=0.0)
    assert run.core.route_m == 0.0 and run.core.state is State.CRAWLING


def test_start_refusals():
    core = RouteFollower(C)
    assert core.start(0.0) == (False, "no route (set route_file)")
    assert core.start(0.0, STRAIGHT)[0]
    assert core.start(0.0) == (False, "already crawling")
    assert core.update(m(0.1, 0.0)).crawl_speed_mps == C.cruise_speed_mps


def test_silent_odometry_fails_and_holds():
    run = Drive(STRAIGHT)
    run.step()
    assert run.core.tick(run.t + 0.1) is None
    out = run.core.tick(run.t + C.measurement_timeout_s + 0.01)
    assert run.core.state is State.FAILED and "no odometry" in run.core.error
    assert out.crawl_speed_mps == 0.0


@pytest.mark.parametrize("paused", [False, True])
def test_a_clock_reset_fails_a_running_route_its_position_is_lost(paused):
    run = Drive(STRAIGHT)
    for _ in range(10):
        run.step()
    if paused:
        run.core.pause()
        run.step()
    run.t -= 100.0  # a restarted simulation: stamps and the odometry start again
    run.d = 0.0
    out = run.step(speed=0.0)
    assert run.core.state is State.FAILED and "the clock went back" in run.core.error
    assert out.crawl_speed_mps == 0.0  # the hold
    # idle or done, a clock reset only restarts the timers: a new start works on the new clock
    assert run.core.start(run.t)[0]
    run.until(State.DONE)
    run.t -= 100.0
    run.step()
    assert run.core.state is State.DONE and run.core.tick(run.t) is None


def test_a_junction_left_rolls_relative_to_the_measured_roll():
    route = parse_route(
        {
            "route": {
                "segments": [
                    {"straight": {"length_m": 0.5}},
                    {"junction": {"branch": "left", "length_m": 0.3}},
                ]
            }
        }
    )
    run = Drive(route)
    request = run.until(State.ALIGNING, roll_deg=20.0).roll
    measured = roll_about_axis(orientation(0.0, 20.0), (0, 0, 1))
    assert request.target_rad == pytest.approx(measured + math.pi / 2)


LEFT = parse_route(
    {
        "route": {
            "segments": [
                {"straight": {"length_m": 0.5}},
                {"junction": {"branch": "left", "roll_deg": -90.0, "length_m": 0.314}},
                {"straight": {"length_m": 0.35}},
            ]
        }
    }
)


def releases(run, n, **kw):
    """The sea_release values of ``n`` steps that carried one."""
    return [
        out.sea_release for out in (run.step(**kw) for _ in range(n)) if out.sea_release is not None
    ]


def test_a_turning_junction_arms_the_branch_release_at_its_stop_and_ends_it_past_it():
    run = Drive(LEFT)
    seen = []
    for _ in range(2000):
        out = run.step()
        if out.sea_release is not None:
            seen.append((out.sea_release, run.core.state, run.core.index))
        if run.core.state is State.ALIGNING:
            break
    assert seen == [(True, State.ALIGNING, 1)]  # armed once, before the roll
    run.core.roll_state("aligning")
    run.core.roll_state("done")
    # the turn made: the junction is done, the release still armed until release_after_m past it
    assert releases(run, 400, turn_deg=90.0) == []
    assert run.core.index == 2 and run.core.state is State.CRAWLING
    junction_end = 0.5 + 0.314
    ended = []
    while not ended:
        ended = releases(run, 1)
    assert ended == [False]
    assert run.core.route_m == pytest.approx(junction_end + C.release_after_m, abs=0.003)
    run.until(State.DONE)


@pytest.mark.parametrize("hold", ["pause", "cancel", "fail"])
def test_any_hold_ends_an_armed_branch_release(hold):
    run = Drive(LEFT)
    run.until(State.ALIGNING)
    {"pause": run.core.pause, "cancel": run.core.cancel, "fail": lambda: run.core.fail("x")}[hold]()
    out = run.core.tick(run.t)
    assert out.crawl_speed_mps == 0.0 and out.sea_release is False
    assert run.core.tick(run.t) is None


def test_a_resume_into_the_junction_arms_the_branch_release_again():
    run = Drive(LEFT)
    run.until(State.ALIGNING)
    run.core.pause()
    assert run.core.tick(run.t).sea_release is False
    assert run.core.start(run.t)[0] and run.core.state is State.ALIGNING
    assert releases(run, 1) == [True]


def test_no_branch_release_straight_on_or_when_disabled():
    segments = LEFT.segments[0], replace(LEFT.segments[1], turn_rad=0.0), LEFT.segments[2]
    run = Drive(replace(LEFT, segments=segments))  # the same junction, rolled, straight on
    run.until(State.ALIGNING)
    run.core.roll_state("aligning")
    run.core.roll_state("done")
    assert releases(run, 3000) == [] and run.core.state is State.DONE
    off = RouteFollowerConfig.from_params({"branch_release": False})
    run = Drive(LEFT, off)
    run.until(State.ALIGNING)
    assert run.out.sea_release is None and releases(run, 50) == []


def test_a_straight_on_junction_without_roll_is_crossed_without_stopping():
    route = load_route(config_dir() / "routes" / "t_junction.yaml")
    run = Drive(route)
    states = {run.step().crawl_speed_mps and run.core.state for _ in range(600)}
    assert State.TRAVERSING in states and State.ALIGNING not in states
    run.until(State.DONE)
    assert run.core.segments_done == 3


def test_config_and_yaml():
    with pytest.raises(ValueError, match="approach_speed_mps"):
        RouteFollowerConfig.from_params({"approach_speed_mps": 0.2, "cruise_speed_mps": 0.1})
    data = yaml.safe_load((config_dir() / "route_follower.yaml").read_text())
    assert data["/**/route_follower"]["ros__parameters"] == defaults(ROUTE_FOLLOWER_SPECS)


# ----------------------------------------------------------------------- route files


def test_shipped_routes_load():
    for path in sorted((config_dir() / "routes").glob("*.yaml")):
        route = load_route(path)
        assert route.length_m > 0 and route.source == path


def _write(tmp_path, text):
    path = tmp_path / "r.yaml"
    path.write_text(text)
    return path


@pytest.mark.parametrize(
    ("text", "reason"),
    [
        ("route: {segments: []}", "route.segments: List should have at least 1 item"),
        ("route: {segments: [{straight: {length_m: -1}}]}", "length_m: Input should be greater"),
        (
            "route: {segments: [{straight: {length_m: 1}, bend: {angle_deg: 90, radius_m: 0.2, "
            "roll_deg: 0}}]}",
            "expected exactly one of straight / bend / junction",
        ),
        ("route: {segments: [{bend: {angle_deg: 90, radius_m: 0.2}}]}", "missing key"),
        ("route: {segments: [{straight: {length_m: 1, width: 2}}]}", "unknown keys ['width']"),
        (
            "route: {segments: [{junction: {branch: up, length_m: 0.2}}]}",
            "route.segments[0].junction.branch",
        ),
        (
            "route: {segments: [{junction: {branch: straight, length_m: 0.2, angle_deg: 90}}]}",
            "angle_deg: only a left or right branch turns",
        ),
        ("route: {segments: [{bend: {angle_deg: 90, radius_m: 0.2, roll_deg: 400}}]}", "roll_deg"),
        ("route: [", "cannot read route"),
    ],
)
def test_bad_route_files_are_refused_with_one_line(tmp_path, text, reason):
    path = _write(tmp_path, text)
    with pytest.raises(RouteError) as err:
        load_route(path)
    message = str(err.value)
    assert "\n" not in message and str(path) in message and reason in message, message


def test_unknown_route_name_lists_the_shipped_ones():
    with pytest.raises(RouteError, match=r"unknown route 'nowhere'; shipped: .*bend_90"):
        load_route("nowhere")
    assert load_route("bend_90").source == Path(config_dir() / "routes" / "bend_90.yaml")
