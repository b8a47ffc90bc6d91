"""The package scaffold: package.xml, setup.py/setup.cfg, the core's ROS-free rule, the CI
entry, the README's commands, and the test environment that test/conftest.py sets up.

Checks that scan the source (message imports, core imports, entry-point modules) stay true as
the code grows: they read the tree as it is, not a list frozen today.
"""

from __future__ import annotations

import configparser
import importlib
import importlib.util
import os
import re
import runpy
import xml.etree.ElementTree as ET
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
import setuptools

from support.child_python import ros_modules_loaded_by, run_python

# The message/service packages mobman_ros declares for its nodes; package.xml must name them
# all, and any other ROS package the source imports.
MESSAGE_PACKAGES = {
    "builtin_interfaces",
    "std_msgs",
    "std_srvs",
    "geometry_msgs",
    "nav_msgs",
    "sensor_msgs",
    "trajectory_msgs",
    "visualization_msgs",
    "diagnostic_msgs",
}
PYTHON_EXEC_DEPENDS = {"python3-numpy", "python3-yaml", "python3-matplotlib"}

EXPECTED_CONSOLE_SCRIPTS = {
    "mobman-plan": "mobman_ros.cli.plan:main",
    "mobman-paper-table": "mobman_ros.cli.paper_table:main",
    "mobman-review": "mobman_ros.review.cli:main",
    "planner_node": "mobman_ros.nodes.planner_node:main",
    "fake_robot_node": "mobman_ros.nodes.fake_robot_node:main",
    "recorder_node": "mobman_ros.nodes.recorder_node:main",
}

# `import rclpy`, `from geometry_msgs.msg import Pose`, `import std_srvs.srv`,
# `from rcl_interfaces.msg import ParameterDescriptor`: the ROS packages a file imports.
ROS_IMPORT = re.compile(
    r"^[ \t]*(?:from|import)[ \t]+(rclpy|\w+_msgs|\w+_srvs|\w+_interfaces)\b", re.MULTILINE
)


def python_files(folder: Path) -> list[Path]:
    return sorted(p for p in folder.rglob("*.py") if "__pycache__" not in p.parts)


def imported_ros_packages(text: str) -> set[str]:
    return set(ROS_IMPORT.findall(text))


@pytest.fixture(scope="module")
def package_xml(repo_root: Path) -> ET.Element:
    return ET.parse(repo_root / "package.xml").getroot()


@pytest.fixture(scope="module")
def setup_kwargs(repo_root: Path) -> dict[str, Any]:
    """The keyword arguments setup.py passes to setuptools.setup(), evaluated in the repo
    root (so its globs see the real config/ and msg_docs/), without building anything."""
    captured: dict[str, Any] = {}
    real_setup = setuptools.setup
    cwd = os.getcwd()
    setuptools.setup = lambda **kwargs: captured.update(kwargs)
    try:
        os.chdir(repo_root)
        runpy.run_path(str(repo_root / "setup.py"), run_name="__main__")
    finally:
        os.chdir(cwd)
        setuptools.setup = real_setup
    return captured


# --- package.xml -----------------------------------------------------------------------------


def test_package_xml_is_format_3_ament_python(package_xml: ET.Element) -> None:
    assert package_xml.tag == "package"
    assert package_xml.get("format") == "3"
    assert package_xml.findtext("name") == "mobman_ros"
    assert package_xml.findtext("version") == "0.1.0"
    assert package_xml.findtext("license") == "Apache-2.0"
    assert (package_xml.findtext("description") or "").strip()
    assert package_xml.find("maintainer").get("email")
    assert package_xml.findtext("export/build_type") == "ament_python"
    assert {e.text for e in package_xml.findall("test_depend")} >= {"python3-pytest"}


def test_ros_import_scanner_sees_every_import_form() -> None:
    text = (
        "import rclpy\n"
        "from geometry_msgs.msg import Pose, Twist\n"
        "    import std_msgs.msg\n"
        "from std_srvs.srv import Trigger\n"
        "from rcl_interfaces.msg import ParameterDescriptor\n"
        "import numpy as np\n"
        "# from nav_msgs.msg import Path  (a comment, not an import)\n"
        "x = 'from sensor_msgs.msg import Image'\n"
    )
    assert imported_ros_packages(text) == {
        "rclpy",
        "geometry_msgs",
        "std_msgs",
        "std_srvs",
        "rcl_interfaces",
    }


def test_package_xml_exec_depends_cover_every_ros_package_used(
    package_xml: ET.Element, repo_root: Path
) -> None:
    exec_depends = {e.text for e in package_xml.findall("exec_depend")}
    used: dict[str, str] = {}
    for path in python_files(repo_root / "mobman_ros"):
        for package in imported_ros_packages(path.read_text(encoding="utf-8")):
            used.setdefault(package, str(path.relative_to(repo_root)))
    required = {"rclpy"} | MESSAGE_PACKAGES | PYTHON_EXEC_DEPENDS | set(used)
    missing = sorted(required - exec_depends)
    assert not missing, f"package.xml lacks <exec_depend> for {missing} (first use: {used})"


def test_package_xml_ros_depends_are_installed(package_xml: ET.Element) -> None:
    ros_depends = sorted(
        e.text for e in package_xml.findall("exec_depend") if not e.text.startswith("python3-")
    )
    assert "rclpy" in ros_depends
    absent = [name for name in ros_depends if importlib.util.find_spec(name) is None]
    assert not absent, f"exec_depends not importable in this venv: {absent}"


# --- setup.py / setup.cfg --------------------------------------------------------------------


def test_setup_metadata_matches_package_xml(
    setup_kwargs: dict[str, Any], package_xml: ET.Element
) -> None:
    assert setup_kwargs["name"] == package_xml.findtext("name")
    assert setup_kwargs["version"] == package_xml.findtext("version")
    assert setup_kwargs["license"] == package_xml.findtext("license")
    assert "mobman_ros" in setup_kwargs["packages"]
    assert not [p for p in setup_kwargs["packages"] if p.split(".")[0] == "test"]


def test_setup_installs_ament_marker_package_xml_config_and_docs(
    setup_kwargs: dict[str, Any], repo_root: Path
) -> None:
    data_files = {dest: sorted(files) for dest, files in setup_kwargs["data_files"]}
    assert (repo_root / "resource" / "mobman_ros").is_file()
    assert data_files["share/ament_index/resource_index/packages"] == ["resource/mobman_ros"]
    assert data_files["share/mobman_ros"] == ["package.xml"]
    for dest, pattern in [
        ("share/mobman_ros/config", "config/*.yaml"),
        ("share/mobman_ros/config/scenarios", "config/scenarios/*.yaml"),
        ("share/mobman_ros/msg_docs", "msg_docs/*.md"),
    ]:
        on_disk = sorted(str(p.relative_to(repo_root)) for p in repo_root.glob(pattern))
        assert data_files[dest] == on_disk, dest
    assert "msg_docs/README.md" in data_files["share/mobman_ros/msg_docs"]


def console_scripts(setup_kwargs: dict[str, Any]) -> dict[str, str]:
    scripts = {}
    for line in setup_kwargs["entry_points"]["console_scripts"]:
        name, target = (part.strip() for part in line.split("="))
        scripts[name] = target
    return scripts


def test_setup_lists_every_expected_console_script(setup_kwargs: dict[str, Any]) -> None:
    scripts = console_scripts(setup_kwargs)
    for name, target in EXPECTED_CONSOLE_SCRIPTS.items():
        assert scripts.get(name) == target, name


@pytest.mark.parametrize("name", sorted(EXPECTED_CONSOLE_SCRIPTS))
def test_console_script_module_defines_its_function(
    name: str, setup_kwargs: dict[str, Any], repo_root: Path
) -> None:
    module_name, function_name = console_scripts(setup_kwargs)[name].split(":")
    module_path = repo_root.joinpath(*module_name.split("."))
    if not (module_path.with_suffix(".py").is_file() or (module_path / "__init__.py").is_file()):
        pytest.skip(f"{module_name} is not written yet")
    module = importlib.import_module(module_name)
    assert callable(getattr(module, function_name, None)), f"{module_name}.{function_name}"


def test_setup_cfg_puts_scripts_in_lib_package(repo_root: Path) -> None:
    cfg = configparser.ConfigParser()
    cfg.read(repo_root / "setup.cfg")
    assert cfg.get("develop", "script_dir") == "$base/lib/mobman_ros"
    assert cfg.get("install", "install_scripts") == "$base/lib/mobman_ros"


# --- the core stays pure numpy ----------------------------------------------------------------


def test_core_source_never_imports_ros(repo_root: Path) -> None:
    offenders = {
        str(path.relative_to(repo_root)): sorted(imported_ros_packages(path.read_text("utf-8")))
        for path in python_files(repo_root / "mobman_ros" / "core")
    }
    assert not {k: v for k, v in offenders.items() if v}


def test_importing_the_core_loads_no_ros_module(repo_root: Path) -> None:
    """Catches indirect imports too (a core module importing something that imports rclpy)."""
    core = repo_root / "mobman_ros" / "core"
    modules = [
        ".".join(p.relative_to(repo_root).with_suffix("").parts).removesuffix(".__init__")
        for p in python_files(core)
    ]
    assert "mobman_ros.core" in modules
    assert ros_modules_loaded_by(modules, repo_root) == []


# --- CI entry and README ----------------------------------------------------------------------


def test_ci_run_is_strict_bash_and_calls_make_test(repo_root: Path) -> None:
    text = (repo_root / ".ci" / "run").read_text(encoding="utf-8")
    assert text.startswith("#!/usr/bin/env bash\n")
    assert re.search(r"^set -euo pipefail$", text, re.MULTILINE)
    assert re.search(r"^(exec )?make test$", text, re.MULTILINE)
    assert re.search(r"^export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST$", text, re.MULTILINE)


def test_readme_shows_the_two_commands(repo_root: Path) -> None:
    text = (repo_root / "README.md").read_text(encoding="utf-8")
    assert "make demo" in text
    assert "make test" in text


# --- the test environment from conftest.py ----------------------------------------------------


def test_this_process_has_a_local_ros_environment() -> None:
    assert os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    assert 1 <= int(os.environ["ROS_DOMAIN_ID"]) <= 232
    assert "RMW_IMPLEMENTATION" not in os.environ
    assert "ROS_LOCALHOST_ONLY" not in os.environ
    assert os.environ["ROS_LOG_DIR"]


def test_make_ros_env_hands_out_fresh_domains(make_ros_env: Callable[[], dict[str, str]]) -> None:
    domains = [int(make_ros_env()["ROS_DOMAIN_ID"]) for _ in range(20)]
    assert len(set(domains)) == len(domains)
    assert int(os.environ["ROS_DOMAIN_ID"]) not in domains
    assert all(1 <= d <= 232 for d in domains)


def test_a_second_test_process_never_gets_a_domain_this_one_holds(
    make_ros_env: Callable[[], dict[str, str]], repo_root: Path
) -> None:
    """Two pytest runs side by side: the domains each leases are disjoint (test/conftest.py),
    even when both searches start at the same domain."""
    held = [int(make_ros_env()["ROS_DOMAIN_ID"]) for _ in range(5)]
    child = (
        "import importlib.util, sys\n"
        f"path = {str(repo_root / 'test' / 'conftest.py')!r}\n"
        "spec = importlib.util.spec_from_file_location('c', path)\n"
        "c = importlib.util.module_from_spec(spec)\n"
        "spec.loader.exec_module(c)\n"
        # start where this process started: every domain it holds is met and must be skipped
        f"c._domain_base, c._domain_next = {held[0] - 1}, 0\n"
        "print(*[c._next_domain_id() for _ in range(20)], *c.LEASED_DOMAINS[:1])\n"
    )
    theirs = [int(d) for d in run_python(child, timeout=60).split()]
    ours = {*held, int(os.environ["ROS_DOMAIN_ID"])}
    assert len(theirs) == 21 and not set(theirs) & ours, (theirs, ours)


def test_ros_env_is_a_copy_with_its_own_domain(ros_env: dict[str, str]) -> None:
    assert ros_env["ROS_DOMAIN_ID"] != os.environ["ROS_DOMAIN_ID"]
    ros_env["MOBMAN_PROBE"] = "1"
    assert "MOBMAN_PROBE" not in os.environ
    assert ros_env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"


@pytest.mark.integration
def test_child_ros_process_gets_the_domain_and_log_dir(
    ros_env: dict[str, str], tmp_path: Path
) -> None:
    ros_env["ROS_LOG_DIR"] = str(tmp_path)
    probe = (
        "import rclpy\n"
        "rclpy.init()\n"
        "node = rclpy.create_node('layout_probe')\n"
        "node.get_logger().info('probe')\n"
        "print(rclpy.get_default_context().get_domain_id())\n"
        "node.destroy_node()\n"
        "rclpy.try_shutdown()\n"
    )
    assert run_python(probe, env=ros_env, timeout=60).strip() == ros_env["ROS_DOMAIN_ID"]
    assert list(tmp_path.glob("*.log")), "rclpy wrote no log file into ROS_LOG_DIR"
