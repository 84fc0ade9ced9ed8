"""Statics optimiser: geometry, both LP models, stiffness, margin and infeasible designs."""

import dataclasses
import itertools
import json
import math
import re

import numpy as np
import pytest
from scipy.linalg import null_space

from crawler_model import equilibrium, geometry, statics, statics_lp
from crawler_model.config import RobotFile, RobotParams, config_dir, load_robot_file, load_yaml
from crawler_model.geometry import GeometryError
from crawler_model.statics import PipeCase
from crawler_model.sweep import sweep

PAPER_TORQUES = (0.2359, 0.3683, 0.2760, 0.1310)
PAPER_STIFFNESS = (0.0096, 0.0056, 0.0042, 0.0053)
MU_GRID = (0.2, 0.3, 0.4, 0.55, 0.7, 0.9, 1.2)
WEIGHT_N = (3 * 0.150 + 2 * 0.020) * 9.81


@pytest.fixture(scope="module")
def params() -> RobotParams:
    return RobotParams.from_yaml()


def _system(params, case, model):
    ch = geometry.chain(params, case.diameter_m)
    if model == "freebody":
        return equilibrium.freebody_system(params, ch, statics_lp.gravity_xy(params, case))
    return equilibrium.paper_system(params, ch)


# --------------------------------------------------------------------------- configuration


def test_config_is_table_one(params):
    assert (config_dir() / "robot.yaml").is_file()
    assert load_yaml("robot.yaml")["robot"]["module"]["mass_kg"] == pytest.approx(0.150)
    assert load_robot_file().robot.module.mass_kg == pytest.approx(0.150)
    assert params.module_length_m == pytest.approx(0.14)
    assert params.traction_limit_n == pytest.approx(80.0)  # 2 τmax / (d/2)
    assert params.total_weight_n == pytest.approx(WEIGHT_N)


def test_explicit_config_path(tmp_path, params):
    text = (config_dir() / "robot.yaml").read_text().replace("mass_kg: 0.150", "mass_kg: 0.300")
    path = tmp_path / "robot.yaml"
    path.write_text(text)
    assert RobotParams.from_yaml(path).module_mass_kg == pytest.approx(0.300)
    bad = tmp_path / "bad.yaml"
    bad.write_text("robot: {gravity_mps2: 9.81}\n")
    with pytest.raises(ValueError, match=r"bad\.yaml: missing key robot\.pipe_diameter_range_m"):
        RobotParams.from_yaml(bad)


def test_robot_yaml_is_parsed_once_per_version_of_the_file(tmp_path):
    import os

    path = tmp_path / "robot.yaml"
    path.write_text((config_dir() / "robot.yaml").read_text())
    first = load_robot_file(path)
    assert load_robot_file(path) is first  # the same file: not parsed again
    path.write_text(path.read_text().replace("mass_kg: 0.150", "mass_kg: 0.300"))
    os.utime(path, ns=(1, 1))  # a new version even where the clock is coarse
    assert load_robot_file(path).robot.module.mass_kg == pytest.approx(0.300)


def test_robot_file_is_the_one_reader_of_robot_yaml():
    file = load_robot_file()
    assert isinstance(file, RobotFile)
    assert RobotParams.from_dict(load_yaml("robot.yaml")) == RobotParams.from_yaml()
    assert RobotParams.from_dict(file) == RobotParams.from_spec(file.robot)
    assert RobotParams.from_spec(file.robot) == RobotParams.from_yaml()


@pytest.mark.parametrize(
    ("old", "new", "needle"),
    [
        (
            "yoke_mass_kg: 0.005",
            "yoke_mass_kg: 0.150",
            r"simulation\.yoke_mass_kg: 0\.15 is not below robot\.module\.mass_kg 0\.15",
        ),
        (
            "yoke_mass_kg: 0.005",
            "yoke_mass_kg: 0.0",
            r"simulation\.yoke_mass_kg: Input should be greater than 0",
        ),
        (
            "pipe_friction: 1.0",
            "pipe_friction: 0.0",
            r"simulation\.pipe_friction: Input should be greater than 0",
        ),
        (
            "collision_spheres: 3",
            "collision_spheres: 1",
            r"simulation\.collision_spheres: Input should be greater than or equal to 2",
        ),
        (
            "facets: 32",
            "facets: 4",
            r"simulation\.pipe\.facets: Input should be greater than or equal to 8",
        ),
        (
            "track_mass_kg: 0.02",
            "track_mass_kg: 0",
            r"robot\.drive\.track_mass_kg: Input should be greater than 0",
        ),
        (
            "torque_constant_nm_per_a: 1.33",
            "torque_constant_nm_per_a: 0",
            r"robot\.drive\.torque_constant_nm_per_a: Input should be greater than 0",
        ),
        (
            "stiffness_nm_per_deg: [0.0096, 0.0056, 0.0042, 0.0053]",
            "stiffness_nm_per_deg: [0.0096, 0.0056, 0.0042]",
            r"robot\.springs\.stiffness_nm_per_deg\[3\]: missing",
        ),
    ],
)
def test_robot_file_checks_ranges_and_names_the_path_and_the_field(tmp_path, old, new, needle):
    text = (config_dir() / "robot.yaml").read_text()
    assert text.count(old) == 1
    bad = tmp_path / "robot.yaml"
    bad.write_text(text.replace(old, new))
    with pytest.raises(ValueError, match=rf"^{re.escape(str(bad))}: {needle}"):
        load_robot_file(bad)
    with pytest.raises(ValueError, match=rf"^{re.escape(str(bad))}: {needle}"):
        RobotParams.from_yaml(bad)


# --------------------------------------------------------------------------------- geometry


@pytest.mark.parametrize(
    ("diameter", "theta1", "theta2"),
    [
        (0.065, 104.48, 75.52),
        (0.075, 114.62, 65.38),
        (0.080, 120.00, 60.00),
        (0.100, 146.44, 33.56),
    ],
)
def test_link_angles(params, diameter, theta1, theta2):
    t1, t2 = geometry.theta_deg(params, diameter)
    assert (t1, t2) == pytest.approx((theta1, theta2), abs=0.01)
    ch = geometry.chain(params, diameter)
    link1 = ch.joints[0] - ch.joints[1]
    link2 = ch.joints[2] - ch.joints[3]
    assert np.hypot(*link1) == pytest.approx(params.link_length_m)
    assert np.hypot(*link2) == pytest.approx(params.link_length_m)
    assert ch.wall_x[0] - ch.module_ends[0, 0, 0] == pytest.approx(params.module_diameter_m / 2)


@pytest.mark.parametrize(
    ("diameter", "mu", "changes", "name"),
    [
        (0.050, 0.7, {}, "diameter_m"),  # D = d
        (0.040, 0.7, {}, "diameter_m"),  # D < d
        (0.110, 0.7, {}, "diameter_m"),  # D − d = L
        (0.150, 0.7, {}, "diameter_m"),  # D − d > L
        (-0.075, 0.7, {}, "diameter_m"),
        (0.075, 0.0, {}, "mu"),
        (0.075, -0.3, {}, "mu"),
        (0.075, math.nan, {}, "mu"),
        (0.075, 0.7, {"module_length_m": 0.0}, "module_length_m"),
        (0.075, 0.7, {"module_diameter_m": -0.05}, "module_diameter_m"),
        (0.075, 0.7, {"link_length_m": 0.0}, "link_length_m"),
        (0.075, 0.7, {"module_mass_kg": -0.1}, "module_mass_kg"),
        (0.075, 0.7, {"gravity_mps2": 0.0}, "gravity_mps2"),
        (0.075, 0.7, {"sprocket_radius_m": 0.0}, "sprocket_radius_m"),
        (0.075, 0.7, {"joint_torque_limit_nm": -1.0}, "joint_torque_limit_nm"),
    ],
)
@pytest.mark.parametrize("model", statics.MODELS)
def test_impossible_parameters_name_themselves(params, diameter, mu, changes, name, model):
    bad = dataclasses.replace(params, **changes)
    with pytest.raises(GeometryError, match=rf"^{name} = .*: must be") as info:
        statics.solve(bad, PipeCase(diameter, mu), model)
    assert isinstance(info.value, ValueError)
    if name == "diameter_m":
        assert "(0.05, 0.11) m" in str(info.value)  # the valid range


def test_other_bad_input(params):
    with pytest.raises(ValueError, match="margin"):
        statics.solve(params, PipeCase(0.075, 0.7), margin=0.99)
    with pytest.raises(ValueError, match="model"):
        statics.solve(params, PipeCase(0.075, 0.7), model="adams")
    with pytest.raises(ValueError, match="vertical-only"):
        statics.solve(params, PipeCase(0.075, 0.7, incline_deg=45.0), model="paper")
    with pytest.raises(ValueError, match="torques"):
        geometry.stiffness_from_torques(params, 0.075, (0.1, 0.2, 0.3))


# ------------------------------------------------------------------------------- LP results


CASES = [(model, mu) for model in statics.MODELS for mu in (0.4, 0.55, 0.7, 0.9)]


@pytest.mark.parametrize(("model", "mu"), CASES)
def test_equilibrium_and_no_slip(params, model, mu):
    case = PipeCase(0.075, mu)
    r = statics.solve(params, case, model)
    assert r.feasible and r.message == "ok"
    a, b = _system(params, case, model)
    x = np.array(r.x)
    assert np.max(np.abs(a @ x - b)) < 1e-9
    assert r.residual < 1e-9
    friction, normal = np.array(r.friction_n), np.array(r.normal_n)
    assert np.all(normal >= -1e-12)
    assert np.all(np.abs(friction) <= mu * normal + 1e-9)
    assert np.all(np.abs(friction) <= params.traction_limit_n)
    assert friction.sum() == pytest.approx(WEIGHT_N, abs=1e-9)  # vertical: friction = weight
    assert np.all(np.abs(r.torque_nm) <= params.joint_torque_limit_nm + 1e-12)
    assert sum(abs(f) for f in friction) > 0  # something actually grips


@pytest.mark.parametrize(("incline", "roll"), [(90.0, 0.0), (30.0, 0.0), (0.0, 0.0), (0.0, 180.0)])
def test_freebody_global_balance_independent_of_matrix(params, incline, roll):
    """The external loads of the returned solution balance as a whole (forces and moment)."""
    case = PipeCase(0.075, 0.7, incline, roll)
    r = statics.solve(params, case)
    ch = geometry.chain(params, 0.075)
    gx, gy = statics_lp.gravity_xy(params, case)
    fx = fy = moment = 0.0
    for i in range(3):
        wall, (top, bottom) = ch.wall_x[i], ch.module_ends[i]
        away = -np.sign(wall)
        fy += r.friction_n[i]
        moment += wall * r.friction_n[i]
        n_top, n_bottom = r.normal_ends_n[i]
        fx += away * (n_top + n_bottom)
        moment -= top[1] * away * n_top + bottom[1] * away * n_bottom
        centre = ch.module_ends[i].mean(axis=0)
        m = params.module_mass_kg
        fx, fy = fx + m * gx, fy + m * gy
        moment += centre[0] * m * gy - centre[1] * m * gx
    for k in range(2):
        centre = ch.joints[2 * k : 2 * k + 2].mean(axis=0)
        m = params.link_mass_kg
        fx, fy = fx + m * gx, fy + m * gy
        moment += centre[0] * m * gy - centre[1] * m * gx
    assert (fx, fy, moment) == pytest.approx((0.0, 0.0, 0.0), abs=1e-9)
    assert all(n >= 0 for pair in r.normal_ends_n for n in pair)


@pytest.mark.parametrize("model", statics.MODELS)
@pytest.mark.parametrize("preload_only", [True, False])
def test_lower_mu_never_needs_less_torque(params, model, preload_only):
    totals = [
        sum(
            abs(t)
            for t in statics.solve(
                params, PipeCase(0.075, mu), model, preload_only=preload_only
            ).torque_nm
        )
        for mu in MU_GRID
    ]
    assert all(a >= b - 1e-9 for a, b in itertools.pairwise(totals))
    assert totals[0] > totals[-1]  # and it is not flat


def test_paper_lp_does_not_reproduce_published_torques(params):
    """The LP over the printed rows gives about half the published J1/J2 torques."""
    r = statics.solve(params, PipeCase(0.075, 0.7), "paper")
    assert r.torque_nm == pytest.approx((0.1132, 0.2004, 0.2308, 0.1123), abs=1e-4)
    assert not np.allclose(r.torque_nm, PAPER_TORQUES, rtol=0.05)
    # The published torques are no equilibrium of the printed rows at any μ ...
    assert statics.holding_mu(params, 0.075, PAPER_TORQUES, "paper") is None
    # ... but hold the free-body chain down to μ ≈ 0.47 (a pybullet probe: ≈ 0.45).
    assert statics.holding_mu(params, 0.075, PAPER_TORQUES) == pytest.approx(0.475, abs=0.005)


def test_sign_convention_is_the_preload_sense(params):
    # Level pipe, module 2 at the bottom: J1/J4 must lift the cantilevered end modules onto
    # wall A (the top) and J2/J3 spread the zig-zag: all positive even when either sign is free.
    # (The bare model: the grip condition's minimum normal force would add to the cantilever.)
    level = statics.solve(
        params, PipeCase(0.075, 0.7, incline_deg=0.0), preload_only=False, min_normal_n=0.0
    )
    cantilever = params.module_mass_kg * params.gravity_mps2 * params.module_length_m / 2
    assert level.torque_nm[0] == pytest.approx(cantilever, rel=1e-6)
    assert level.torque_nm[3] == pytest.approx(cantilever, rel=1e-6)
    assert min(level.torque_nm) > 0
    # Vertical: the free-sign optimum pulls module 3's free end off the wall (τ4 < 0), which a
    # spring wound in the preload sense cannot do; the default forbids it.
    free = statics.solve(params, PipeCase(0.075, 0.7), preload_only=False)
    assert free.torque_nm[3] < -0.01
    preload = statics.solve(params, PipeCase(0.075, 0.7))
    assert min(preload.torque_nm) >= 0
    assert sum(preload.torque_nm) >= sum(abs(t) for t in free.torque_nm) - 1e-12


@pytest.mark.parametrize("model", statics.MODELS)
@pytest.mark.parametrize("margin", [1.0, 1.25, 2.0])
def test_margin_scales_torques(params, model, margin):
    base = statics.solve(params, PipeCase(0.075, 0.55), model)
    r = statics.solve(params, PipeCase(0.075, 0.55), model, margin=margin)
    assert r.torque_nm == pytest.approx([margin * t for t in base.torque_nm])
    assert r.stiffness_nm_per_deg == pytest.approx([margin * k for k in base.stiffness_nm_per_deg])
    assert r.friction_n == pytest.approx(base.friction_n)


def test_margin_counts_against_the_joint_limit(params):
    case = PipeCase(0.075, 0.08)
    assert statics.solve(params, case).feasible
    tight = statics.solve(params, case, margin=1.5)
    assert not tight.feasible
    limit = float(re.search(r"joint torque limit ≥ (\d+\.\d+) Nm", tight.message)[1])
    relaxed = dataclasses.replace(params, joint_torque_limit_nm=limit)
    r = statics.solve(relaxed, case, margin=1.5)
    assert r.feasible and max(r.torque_nm) <= limit + 1e-9


# ------------------------------------------------------------------------------- infeasible

_MESSAGE = re.compile(
    r"^infeasible: needs μ ≥ (\d+\.\d{3}) or joint torque limit ≥ (\d+\.\d{3}) Nm "
    r"\(a larger drive-motor τmax does not help\)$"
)


@pytest.mark.parametrize("model", statics.MODELS)
@pytest.mark.parametrize("mu", [0.01, 0.04])
def test_low_mu_is_infeasible_with_a_usable_message(params, model, mu):
    r = statics.solve(params, PipeCase(0.075, mu), model)
    assert not r.feasible
    assert r.torque_nm is None and r.friction_n is None and r.stiffness_nm_per_deg is None
    assert r.theta_deg == pytest.approx((114.62, 65.38), abs=0.01)
    json.dumps(r.to_dict(), allow_nan=False)
    match = _MESSAGE.match(r.message)
    assert match, r.message
    mu_needed, limit_needed = float(match[1]), float(match[2])
    assert statics.solve(params, PipeCase(0.075, mu_needed), model).feasible
    assert not statics.solve(params, PipeCase(0.075, mu_needed - 0.002), model).feasible
    relaxed = dataclasses.replace(params, joint_torque_limit_nm=limit_needed)
    assert statics.solve(relaxed, PipeCase(0.075, mu), model).feasible
    tighter = dataclasses.replace(params, joint_torque_limit_nm=limit_needed * 0.99)
    assert not statics.solve(tighter, PipeCase(0.075, mu), model).feasible


def test_weak_drive_motors_are_reported(params):
    weak = dataclasses.replace(params, saturation_torque_nm=0.01)  # 0.8 N per module < weight/3
    r = statics.solve(weak, PipeCase(0.075, 0.7))
    match = re.fullmatch(r"infeasible: needs drive-motor τmax ≥ (\d+\.\d{3}) Nm", r.message)
    assert match, r.message  # more μ cannot help a traction-limited robot
    fixed = dataclasses.replace(params, saturation_torque_nm=float(match[1]))
    assert statics.solve(fixed, PipeCase(0.075, 0.7)).feasible


# -------------------------------------------------------------------------------- stiffness


@pytest.mark.parametrize("model", statics.MODELS)
def test_grip_condition_every_module_grips_and_no_crawler_fights_the_weight(params, model):
    r = statics.solve(params, PipeCase(0.075, 0.7), model)
    assert min(r.normal_n) >= statics.MIN_NORMAL_N - 1e-9 and min(r.friction_n) >= -1e-9


def test_grip_condition_rules_out_the_zero_torque_jam(params):
    # Ø100 mm: the bare LP "holds" the chain with no torque at all, jammed by opposed crawler
    # forces (module 2 pushing down, module 3 up) that synchronised drives never deliver.
    bare = statics.solve(params, PipeCase(0.1, 0.7), min_normal_n=0.0)
    assert max(bare.torque_nm) == 0.0 and min(bare.friction_n) < -1.0
    grip = statics.solve(params, PipeCase(0.1, 0.7))
    assert sum(grip.torque_nm) > 0.01 and min(grip.friction_n) >= -1e-9
    assert min(grip.normal_n) >= statics.MIN_NORMAL_N - 1e-9
    with pytest.raises(ValueError, match="min_normal_n"):
        statics.solve(params, PipeCase(0.1, 0.7), min_normal_n=-1.0)


@pytest.mark.parametrize(
    ("diameter", "mu", "incline"), [(0.075, 0.55, 90.0), (0.075, 0.7, 45.0), (0.1, 0.7, 90.0)]
)
def test_solve_sea_keeps_the_given_springs_and_balances(params, diameter, mu, incline):
    springs = (0.12, 0.13)
    r = statics.solve_sea(params, PipeCase(diameter, mu, incline), springs, 0.9)
    assert r.feasible and r.torque_nm[0::3] == pytest.approx(springs)
    assert min(r.torque_nm[1:3]) >= 0.0 and max(r.torque_nm[1:3]) <= 0.9
    assert r.residual < 1e-9 and min(r.normal_n) >= statics.MIN_NORMAL_N - 1e-9
    # the four torques hold the chain at μ (the model's own check, any force split)
    assert statics.holding_mu(params, diameter, r.torque_nm, incline_deg=incline) <= mu + 1e-3
    # the optimum of all four torques is no solution for these springs in general
    free = statics.solve(params, PipeCase(diameter, mu, incline))
    assert free.torque_nm[0::3] != pytest.approx(springs)


def test_solve_sea_answers_the_same_measurements_from_the_stored_solution(params, monkeypatch):
    statics.clear_solve_cache()
    lps = []
    optimum = statics.LinearProgram.optimum
    monkeypatch.setattr(
        statics.LinearProgram, "optimum", lambda self, *a: lps.append(a) or optimum(self, *a)
    )
    case = PipeCase(0.075, 0.458, 89.9)
    first = statics.solve_sea(params, case, (0.1245, 0.1236), 0.9, diagnose=False)
    again = statics.solve_sea(params, case, (0.1245, 0.1236), 0.9, diagnose=False)
    assert again is first and len(lps) == 1  # no second LP
    other = statics.solve_sea(params, case, (0.1246, 0.1236), 0.9, diagnose=False)
    assert len(lps) == 2 and other.torque_nm[0] == 0.1246  # a new spring torque: solved
    statics.clear_solve_cache()
    assert statics.solve_sea(params, case, (0.1245, 0.1236), 0.9, diagnose=False) == first
    assert len(lps) == 3


def test_solve_sea_infeasible_names_the_reason(params):
    r = statics.solve_sea(params, PipeCase(0.075, 0.08), (0.12, 0.12), 0.9)
    assert not r.feasible and r.message.startswith("infeasible: needs μ ≥")
    fast = statics.solve_sea(params, PipeCase(0.075, 0.08), (0.12, 0.12), 0.9, diagnose=False)
    assert fast.message == "infeasible"
    with pytest.raises(ValueError, match="torque_bound_nm"):
        statics.solve_sea(params, PipeCase(0.075, 0.7), (0.12, 0.12), 0.0)


@pytest.mark.parametrize("joint", range(4))
def test_paper_stiffness_table_from_paper_torques(params, joint):
    k = geometry.stiffness_from_torques(params, 0.075, PAPER_TORQUES)
    assert float(f"{k[joint]:.2g}") == PAPER_STIFFNESS[joint]


def test_windup_convention(params):
    assert geometry.windup_deg(params, 0.075) == pytest.approx(
        (24.62, 65.38, 65.38, 24.62), abs=0.01
    )
    theta1 = geometry.theta_deg(params, 0.075)[0]
    relaxed = dataclasses.replace(params, free_angle_deg=(90.0, 0.0, 0.0, theta1))
    with pytest.raises(GeometryError, match=r"free_angle_deg\[3\]"):
        geometry.stiffness_from_torques(relaxed, 0.075, PAPER_TORQUES)


def test_stiffness_of_a_solution_is_torque_over_windup(params):
    r = statics.solve(params, PipeCase(0.08, 0.6))
    windup = geometry.windup_deg(params, 0.08)
    assert r.stiffness_nm_per_deg == pytest.approx(
        [t / w for t, w in zip(r.torque_nm, windup, strict=True)]
    )


# ------------------------------------------------------------------------------------ sweep


@pytest.mark.parametrize("model", statics.MODELS)
def test_sweep_matches_single_solves(params, model):
    diameters, mus = (0.07, 0.09), (0.02, 0.5, 0.8)
    sw = sweep(params, diameters, mus, model, margin=1.2)
    assert sw.torque_nm.shape == (2, 3, 4) and sw.feasible.shape == (2, 3)
    for i, d in enumerate(diameters):
        for k, mu in enumerate(mus):
            r = statics.solve(params, PipeCase(d, mu), model, margin=1.2)
            assert sw.feasible[i, k] == r.feasible
            if r.feasible:
                assert sw.torque_nm[i, k] == pytest.approx(r.torque_nm, abs=1e-9)
                assert sw.stiffness_nm_per_deg[i, k] == pytest.approx(r.stiffness_nm_per_deg)
                assert sw.normal_n[i, k] == pytest.approx(r.normal_n, abs=1e-9)
            else:
                assert np.isnan(sw.torque_nm[i, k]).all()
    json.dumps(sw.to_dict(), allow_nan=False)


def test_sweep_rejects_bad_points(params):
    with pytest.raises(GeometryError, match="diameter_m"):
        sweep(params, (0.07, 0.2), (0.5,))
    with pytest.raises(GeometryError, match="mu"):
        sweep(params, (0.07,), (0.5, 0.0))


def _solution_space(a, b):
    return np.hstack([a, b[:, None]])


def test_two_typo_fixes_turn_the_printed_rows_into_a_centre_contact_free_body(params):
    """Row-space check: eliminate the joint reactions of the free-body system with one normal
    force at each module's centre (N_top = N_bot); the printed rows match only with both fixes."""
    ch = geometry.chain(params, 0.075)
    fa, fb = equilibrium.freebody_system(
        params, ch, statics_lp.gravity_xy(params, PipeCase(0.075, 1.0))
    )
    centre = np.hstack([fa[:, :3], 0.5 * (fa[:, 3:9:2] + fa[:, 4:9:2]), fa[:, 9:13]])
    left_null = null_space(fa[:, 13:].T)  # eliminates R1..R4
    reduced = _solution_space(left_null.T @ centre, left_null.T @ fb)

    def same_space(rows):
        stacked = np.vstack([reduced, rows])
        return np.linalg.matrix_rank(stacked, tol=1e-10) == np.linalg.matrix_rank(rows, tol=1e-10)

    a, b = equilibrium.paper_system(params, ch)
    mj2 = a.copy(), b.copy()
    mj2[0][3, 0] *= -1  # typo 2: the cos θ1 terms of MJ2 (F1 and the weights on the right)
    mj2[1][3] *= -1
    both = mj2[0].copy(), mj2[1]
    length = params.module_length_m
    both[0][4, 3:5] = (length, -length / 2)  # typo 1: N1 l1 − N2 l2/2 in MJ3
    assert not same_space(_solution_space(a, b))
    assert not same_space(_solution_space(*mj2))
    assert same_space(_solution_space(*both))
