"""colcon installs executables to lib/omnicrawler and data to share, as `ros2 run` expects."""

import configparser
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[1]


def _console_scripts() -> list[str]:
    cfg = configparser.ConfigParser()
    cfg.read(ROOT / "setup.cfg")
    lines = cfg["options.entry_points"]["console_scripts"].strip().splitlines()
    return [line.split("=")[0].strip() for line in lines]


@pytest.fixture(scope="module")
def colcon_install(tmp_path_factory) -> Path:
    colcon = Path(sys.executable).with_name("colcon")
    if not colcon.exists():
        pytest.skip("colcon-core/colcon-ros not installed (pip install -e .[test])")
    tmp = tmp_path_factory.mktemp("ws")
    src = tmp / "src" / "omnicrawler"
    files = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True)
    if files.returncode != 0:
        pytest.skip("not a git checkout: the shipped file list is git's")
    for rel in files.stdout.split():
        if (ROOT / rel).is_file():
            (src / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(ROOT / rel, src / rel)
    result = subprocess.run(
        [str(colcon), "build", "--base-paths", "src"],
        cwd=tmp,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 0, result.stdout + result.stderr
    return tmp / "install" / "omnicrawler"


def test_ros2_run_finds_every_executable(colcon_install):
    scripts = _console_scripts()
    assert "omnicrawler" in scripts
    missing = [s for s in scripts if not (colcon_install / "lib" / "omnicrawler" / s).is_file()]
    assert missing == []


def test_share_holds_index_marker_manifest_config_and_launch(colcon_install):
    share = colcon_install / "share"
    assert (share / "ament_index" / "resource_index" / "packages" / "omnicrawler").is_file()
    assert (share / "omnicrawler" / "package.xml").is_file()
    for rel in (ROOT / "config").rglob("*"):
        if rel.is_file():
            assert (
                share / "omnicrawler" / "config" / rel.relative_to(ROOT / "config")
            ).is_file(), rel
    for launch in (ROOT / "launch").glob("*.launch.py"):
        assert (share / "omnicrawler" / "launch" / launch.name).is_file()


def test_every_layer_package_and_every_backend_is_installed(colcon_install):
    from crawler_msgs_py.backend import BACKENDS, ENTRY_POINT_GROUP

    cfg = configparser.ConfigParser()
    cfg.read(ROOT / ".importlinter")
    packages = cfg["importlinter"]["root_packages"].split()
    assert {p.name for p in (ROOT / "src").iterdir() if p.is_dir() and "." not in p.name} >= set(
        packages
    )
    site = next((colcon_install / "lib").glob("python3*/site-packages"))
    assert [p for p in packages if not (site / p / "__init__.py").is_file()] == []
    entry_points = configparser.ConfigParser()
    entry_points.read(next(site.glob("omnicrawler*/entry_points.txt")))
    assert set(entry_points[ENTRY_POINT_GROUP]) == set(BACKENDS)


def test_package_xml_is_format_3_ament_python():
    xml = (ROOT / "package.xml").read_text()
    assert '<package format="3">' in xml
    assert "<build_type>ament_python</build_type>" in xml
    for dep in (
        "rclpy",
        "std_msgs",
        "sensor_msgs",
        "geometry_msgs",
        "diagnostic_msgs",
        "std_srvs",
        "rosgraph_msgs",
    ):
        assert f"<exec_depend>{dep}</exec_depend>" in xml


def test_launch_file_names_real_executables_and_configs():
    # launch/launch_ros are not on PyPI, so the launch file is checked by reading it.
    import ast

    from crawler_bringup.launch_args import launch_arguments, pad_profiles

    tree = ast.parse((ROOT / "launch" / "crawler.launch.py").read_text())
    calls = [n for n in ast.walk(tree) if isinstance(n, ast.Call)]
    launched = [c for c in calls if getattr(c.func, "id", "") == "node"]
    executables = {c.args[0].value for c in launched}
    yamls = {a.value for c in launched for a in c.args[1:] if isinstance(a, ast.Constant)}
    scripts = set(_console_scripts())
    assert {
        "bridge",
        "teleop",
        "module_sync",
        "roll_alignment",
        "sea_torque_controller",
    } <= executables
    assert executables <= scripts
    assert yamls and all((ROOT / "config" / name).is_file() for name in yamls)
    for pad in ("teleop_xbox", "teleop_ps"):
        assert (ROOT / "config" / f"{pad}.yaml").is_file()
    # the arguments are crawler_bringup.launch_args' table (test_launch_args.py)
    assert "launch_arguments" in {n.id for n in ast.walk(tree) if isinstance(n, ast.Name)}
    assert {"scenario", "pad", "sea"} <= {
        a.name for a in launch_arguments(pad_profiles(ROOT / "config"))
    }


def test_launch_plan_gives_every_launched_node_known_parameters():
    # What the launch file passes on top of the YAMLs: the bringup's plan for the scenario.
    from crawler_bringup.plan import RunOptions, plan_run

    nodes = {
        "bridge",
        "teleop",
        "module_sync",
        "roll_alignment",
        "sea_torque_controller",
    }
    for backend in ("sim", "can"):
        plan = plan_run(RunOptions("vertical_glossy", backend=backend, sea="on"))
        assert set(plan.params) <= nodes
        assert plan.params["sea_torque_controller"]
