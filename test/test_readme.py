"""README stays true to the code: every make target, every pinned dependency and every
module a make target runs is named in README.md. Read from the Makefile and the
requirements files as they are, so a new target or pin without a README line fails here.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

# `name: prerequisites` at the start of a line, not `name := value` or `name ?= value`
RULE = re.compile(r"^([A-Za-z][A-Za-z0-9_-]*)[ \t]*:(?!=)", re.MULTILINE)
PIN = re.compile(r"^\s*([A-Za-z0-9][A-Za-z0-9._-]*==[^\s#;]+)", re.MULTILINE)
# `$(PY) -m mobman_ros.demo` in a recipe (pytest and pip are tools, not our modules)
RUN_MODULE = re.compile(r"^\t.*\$\(PY\) -m ([A-Za-z_][\w.]*)", re.MULTILINE)
TOOLS = {"pytest", "pip"}


@pytest.fixture(scope="module")
def readme(repo_root: Path) -> str:
    return (repo_root / "README.md").read_text(encoding="utf-8")


def make_targets(makefile: str) -> list[str]:
    return sorted(set(RULE.findall(makefile)))


def pins(requirements: str) -> list[str]:
    return PIN.findall(requirements)


def test_the_parsers_see_what_they_must() -> None:
    makefile = ".PHONY: a\nX := 1\nN ?= 5\nall: x\n\t$(PY) -m foo.bar --x\nfoo-bar:\n"
    assert make_targets(makefile) == ["all", "foo-bar"]
    assert RUN_MODULE.findall(makefile) == ["foo.bar"]
    assert pins("# c\nnumpy==2.4.6\nnumba==0.68.1  # why\n  pin==4.1.0\n") == [
        "numpy==2.4.6",
        "numba==0.68.1",
        "pin==4.1.0",
    ]


def test_readme_names_every_make_target(repo_root: Path, readme: str) -> None:
    targets = make_targets((repo_root / "Makefile").read_text(encoding="utf-8"))
    assert {"demo", "test", "test-repeat", "bench"} <= set(targets)
    missing = [t for t in targets if not re.search(rf"`make {re.escape(t)}\b", readme)]
    assert not missing, f"README.md does not name `make {'`, `make '.join(missing)}`"


def test_readme_names_what_each_target_runs(repo_root: Path, readme: str) -> None:
    makefile = (repo_root / "Makefile").read_text(encoding="utf-8")
    modules = [m for m in RUN_MODULE.findall(makefile) if m not in TOOLS]
    assert "mobman_ros.demo" in modules
    missing = [m for m in modules if f"python -m {m}" not in readme]
    assert not missing, f"README.md does not say `python -m` {missing}"


@pytest.mark.parametrize("requirements", ["requirements.txt", "bench/requirements.txt"])
def test_readme_names_every_pin(repo_root: Path, readme: str, requirements: str) -> None:
    pinned = pins((repo_root / requirements).read_text(encoding="utf-8"))
    assert pinned, requirements
    missing = [p for p in pinned if f"`{p}`" not in readme]
    assert not missing, f"README.md does not name {requirements} pins {missing}"


def test_readme_layout_names_every_top_level_folder(repo_root: Path, readme: str) -> None:
    layout = readme.split("## Layout", 1)[1].split("\n## ", 1)[0]
    folders = [
        p.name
        for p in sorted(repo_root.iterdir())
        if p.is_dir()
        and not p.name.startswith(".")
        and p.name not in {"runs"}
        and not p.name.endswith(".egg-info")
        and p.name not in {"build", "install", "log"}
        and any(p.rglob("*.*"))
    ]
    packages = [
        f"mobman_ros/{p.name}/"
        for p in sorted((repo_root / "mobman_ros").iterdir())
        if p.is_dir() and (p / "__init__.py").exists()
    ]
    missing = [
        f for f in folders if not re.search(rf"(^|\s|,){re.escape(f)}[/\s]", layout, re.MULTILINE)
    ]
    missing += [p for p in packages if p not in layout]
    assert not missing, f"README.md's Layout leaves out {missing}"
