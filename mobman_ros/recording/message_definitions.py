"""Full ROS 2 message definitions and type hashes, read from the installed interface files.

A rosbag2 MCAP schema holds the top-level ``.msg`` text followed by every type it depends on,
each once, as::

    <text of pkg/msg/Type.msg>
    ================================================================================
    MSG: dep_pkg/Dep
    <text of dep_pkg/msg/Dep.msg>
    ...

This mirrors ``rosbag2_cpp::LocalMessageDefinitionSource::get_full_text`` (Jazzy): the
dependencies of one definition are visited in sorted order (a ``std::set``), depth first, and
a type already written anywhere earlier is not written again. When a type has no ``.msg`` file
the ``.idl`` files are used instead (``IDL:`` headers, encoding ``ros2idl``), as rosbag2 does.

The files come from ``<prefix>/share/<pkg>/msg/`` for each prefix of ``AMENT_PREFIX_PATH`` and
then ``sys.prefix`` (the ROS PyPI wheels install them under ``$VIRTUAL_ENV/share``). No rclpy.
"""

from __future__ import annotations

import json
import os
import re
import sys
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

__all__ = [
    "MessageDefinition",
    "MessageDefinitionNotFound",
    "full_message_definition",
    "interface_share_prefixes",
    "message_definition",
    "type_description_hash",
]

DELIMITER = "=" * 80 + "\n"

# 'nav_msgs/msg/Path' or 'nav_msgs/Path'.
_ROS_NAME = r"[a-zA-Z][a-zA-Z0-9_]*"
_TYPE_NAME = re.compile(rf"^({_ROS_NAME})/(?:({_ROS_NAME})/)?({_ROS_NAME})$")
# Field types in a .msg ("foo_msgs/Bar" in "foo_msgs/Bar[] bar"); the regex rosbag2 uses.
_MSG_FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
# Included types in an .idl ("foo_msgs/msg/Bar" in '#include "foo_msgs/msg/Bar.idl"').
_IDL_INCLUDE = re.compile(r"(?:^|\n)#include\s+(?:\"|<)([a-zA-Z0-9_/]+)\.idl(?:\"|>)")
_PRIMITIVES = frozenset(
    {
        "bool",
        "byte",
        "char",
        "float32",
        "float64",
        "int8",
        "uint8",
        "int16",
        "uint16",
        "int32",
        "uint32",
        "int64",
        "uint64",
        "string",
        "wstring",
    }
)


class MessageDefinitionNotFound(LookupError):
    """No installed interface file defines the requested message type (or one it uses)."""


@dataclass(frozen=True)
class MessageDefinition:
    """What a rosbag2 MCAP schema record holds for one message type.

    name: 'pkg/msg/Type'; encoding: 'ros2msg' or 'ros2idl'; text: the full definition;
    type_hash: 'RIHS01_<64 hex>' from the type's .json, or '' when the .json is absent.
    """

    name: str
    encoding: str
    text: str
    type_hash: str


def interface_share_prefixes() -> list[Path]:
    """Install prefixes searched for ``share/<pkg>/msg`` files, in order of precedence."""
    prefixes = [Path(p) for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    if Path(sys.prefix) not in prefixes:
        prefixes.append(Path(sys.prefix))
    return prefixes


def _split_type_name(type_name: str) -> tuple[str, str, str]:
    """'pkg/msg/Type' or 'pkg/Type' -> ('pkg', 'msg', 'Type'); ValueError otherwise."""
    match = _TYPE_NAME.match(type_name)
    if match is None:
        raise ValueError(
            f"message type name {type_name!r} not understood: expected 'pkg/msg/Type' or 'pkg/Type'"
        )
    pkg, namespace, name = match.groups()
    return pkg, namespace or "msg", name


@lru_cache(maxsize=512)
def _interface_file(pkg: str, namespace: str, name: str, extension: str) -> Path | None:
    """First ``<prefix>/share/<pkg>/<namespace>/<name><extension>`` that exists, or None."""
    for prefix in interface_share_prefixes():
        path = prefix / "share" / pkg / namespace / f"{name}{extension}"
        if path.is_file():
            return path
    return None


@lru_cache(maxsize=512)
def _read_interface(pkg: str, namespace: str, name: str, extension: str) -> str:
    path = _interface_file(pkg, namespace, name, extension)
    if path is None:
        searched = ", ".join(str(p / "share") for p in interface_share_prefixes())
        raise MessageDefinitionNotFound(
            f"no {pkg}/{namespace}/{name}{extension} under {searched}: install the package "
            f"that provides {pkg} or add its prefix to AMENT_PREFIX_PATH"
        )
    return path.read_text(encoding="utf-8")


def _msg_dependencies(text: str, pkg: str) -> list[str]:
    """Sorted 'pkg/Type' names of the non-primitive field types of a .msg text."""
    deps = set()
    for field_type in _MSG_FIELD_TYPE.findall(text):
        if field_type in _PRIMITIVES:
            continue
        deps.add(field_type if "/" in field_type else f"{pkg}/{field_type}")
    return sorted(deps)


def _full_text(root: str, extension: str) -> str:
    """Depth-first, sorted, each dependency once; as rosbag2's get_full_text."""
    header = "MSG: " if extension == ".msg" else "IDL: "
    seen: set[str] = set()

    def append_recursive(type_name: str, depth: int) -> str:
        if depth <= 0:
            raise RecursionError(f"definition of {root!r} nests deeper than 50 types")
        pkg, namespace, name = _split_type_name(type_name)
        text = _read_interface(pkg, namespace, name, extension)
        if extension == ".msg":
            deps = _msg_dependencies(text, pkg)
        else:
            deps = sorted(set(_IDL_INCLUDE.findall(text)))
        for dep in deps:
            if dep not in seen:
                seen.add(dep)
                text += "\n" + DELIMITER + header + dep + "\n" + append_recursive(dep, depth - 1)
        return text

    text = append_recursive(root, 50)
    if extension == ".idl":  # rosbag2 heads an IDL definition with its own delimiter too
        text = DELIMITER + header + root + "\n" + text
    return text


@lru_cache(maxsize=256)
def message_definition(type_name: str) -> MessageDefinition:
    """The schema of ``type_name`` ('pkg/msg/Type' or 'pkg/Type') as rosbag2 records it.

    Raises ValueError for a malformed name and MessageDefinitionNotFound when neither the
    .msg nor the .idl files of the type (and of everything it uses) are installed.
    """
    pkg, namespace, name = _split_type_name(type_name)
    canonical = f"{pkg}/{namespace}/{name}"
    try:
        text, encoding = _full_text(canonical, ".msg"), "ros2msg"
    except MessageDefinitionNotFound as msg_error:
        try:
            text, encoding = _full_text(canonical, ".idl"), "ros2idl"
        except MessageDefinitionNotFound:
            raise msg_error from None
    return MessageDefinition(canonical, encoding, text, type_description_hash(canonical))


def full_message_definition(type_name: str) -> str:
    """Full ``ros2msg`` (or ``ros2idl``) text of ``type_name``; see ``message_definition``."""
    return message_definition(type_name).text


@lru_cache(maxsize=256)
def type_description_hash(type_name: str) -> str:
    """The RIHS01 type hash of ``type_name`` from ``share/<pkg>/msg/<Type>.json`` ('' if the
    .json is not installed or lists no hash for the type)."""
    pkg, namespace, name = _split_type_name(type_name)
    path = _interface_file(pkg, namespace, name, ".json")
    if path is None:
        return ""
    canonical = f"{pkg}/{namespace}/{name}"
    try:
        hashes = json.loads(path.read_text(encoding="utf-8")).get("type_hashes", [])
    except (OSError, ValueError):
        return ""
    for entry in hashes:
        if entry.get("type_name") == canonical:
            return str(entry.get("hash_string", ""))
    return ""
