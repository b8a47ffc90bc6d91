"""mobman_ros.protocol.names: status names carry the namespace; consumers match by suffix.

ROS-free: no graph, no rclpy (the protocol package must import without it).
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from mobman_ros.protocol import names as sn
from support.child_python import ros_modules_loaded_by


@pytest.mark.parametrize(
    ("namespace", "expected"),
    [
        ("", "/mobman_planner"),
        ("/", "/mobman_planner"),
        ("robot1", "/robot1/mobman_planner"),
        ("/robot1/", "/robot1/mobman_planner"),
        ("/a/b", "/a/b/mobman_planner"),
    ],
)
def test_fully_qualified_name_is_rclpys(namespace: str, expected: str) -> None:
    assert sn.fully_qualified_name(namespace, sn.PLANNER_NODE) == expected
    assert sn.namespace_of(expected) == sn.normalize_namespace(namespace)


def test_a_status_matches_by_suffix_in_any_namespace_and_exactly_in_one() -> None:
    status = sn.PLANNER_PLANNING
    in_robot1 = status.full_name("/robot1/mobman_planner")
    assert in_robot1 == "/robot1/mobman_planner: planning"
    for name in (in_robot1, "/mobman_planner: planning", "mobman_planner: planning"):
        assert status.matches(name), name
    assert status.matches(in_robot1, "/robot1") and status.matches(in_robot1, "robot1")
    assert not status.matches(in_robot1, "/robot2") and not status.matches(in_robot1, "/")
    assert status.matches("/mobman_planner: planning", "/")
    # a different node or topic whose text merely ends alike does not match
    for other in (
        "/robot1/my_mobman_planner: planning",
        "/robot1/mobman_planner: inputs",
        "/robot1/mobman_planner: planning2",
        "/robot1/mobman_fake_robot: execution",
    ):
        assert not status.matches(other), other
    assert sn.namespace_of(in_robot1) == "/robot1"
    assert sn.namespace_of("mobman_planner: planning") == ""


def test_hardware_id_and_node_predicates() -> None:
    assert sn.is_node("/robot2/mobman_fake_robot", sn.FAKE_ROBOT_NODE)
    assert sn.is_node("mobman_fake_robot", sn.FAKE_ROBOT_NODE)  # bags from before namespaces
    assert sn.is_node("/robot2/mobman_fake_robot", sn.FAKE_ROBOT_NODE, "/robot2")
    assert not sn.is_node("/robot2/mobman_fake_robot", sn.FAKE_ROBOT_NODE, "/robot1")
    assert not sn.is_node("/robot2/other_mobman_fake_robot", sn.FAKE_ROBOT_NODE)
    assert sn.is_planner("/r/mobman_planner: robot state")
    assert not sn.is_planner("/r/mobman_fake_robot: execution")
    assert sn.is_robot("/r/mobman_fake_robot: execution", "/r")


def test_the_protocol_imports_no_ros(repo_root: Path) -> None:
    protocol = [f"mobman_ros.protocol.{m}" for m in ("names", "keys", "levels", "records")]
    assert ros_modules_loaded_by(protocol, repo_root) == []


# A status name spelled as a string literal: "mobman_planner: planning",
# "/robot1/mobman_fake_robot: execution", f"{NODE}: inputs", f"{ns}/{node}: state" (not prose
# in a docstring, which names a status between backticks).
STATUS_LITERAL = re.compile(
    r"""[fr]?["'](?:/?[\w/]*)?(?:mobman_(?:planner|fake_robot|recorder)|(?:\{[^}]*\}/?)+): """
    r"(?:planning|inputs|robot state|state|execution|safety)\b"
)


def test_the_literal_scanner_sees_every_spelling() -> None:
    spelled = [
        '"mobman_planner: planning"',
        "'/robot1/mobman_fake_robot: execution'",
        'f"{NODE}: inputs"',
        'f"{ns}/{node}: state"',
    ]
    prose = ["``mobman_planner: state``, 1 Hz", '"the planner: planning is slow"']
    assert all(STATUS_LITERAL.search(text) for text in spelled)
    assert not any(STATUS_LITERAL.search(text) for text in prose)


def test_no_other_source_spells_a_status_name(repo_root: Path) -> None:
    """Status names live in protocol/names.py only: the nodes, demo, review, bench and tests
    take them from there (STYLE.md: a protocol in one module, not in string literals)."""
    offenders = []
    for folder in ("mobman_ros", "bench", "test"):
        for path in sorted((repo_root / folder).rglob("*.py")):
            if path.parts[-2:] == ("protocol", "names.py") or path == Path(__file__).resolve():
                continue
            for number, line in enumerate(path.read_text("utf-8").splitlines(), 1):
                if STATUS_LITERAL.search(line):
                    offenders.append(f"{path.relative_to(repo_root)}:{number}: {line.strip()}")
    assert not offenders, "\n".join(offenders)
