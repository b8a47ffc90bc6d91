"""``kernels.warm_up`` (what the planner node runs at start) prepares every compiled kernel a
plan needs: after it, planning compiles nothing more, so no request pays a compilation (up
to seconds on a fresh install, where the disk cache is empty)."""

from __future__ import annotations

import pytest

from mobman_ros.core import kernels
from support.processes import script_result

pytestmark = pytest.mark.skipif(not kernels.AVAILABLE, reason="numba is not installed")

# In a fresh interpreter (a test process may have compiled kernels already): the signatures
# of every kernel dispatcher after warm_up, and those that planning added afterwards.
PROBE = """
import importlib, json, pkgutil, sys
from pathlib import Path
import numba
import mobman_ros.core.kernels as package
from mobman_ros.core.planner import plan_scenario
from mobman_ros.core.scenario import load_scenario
modules = [importlib.import_module(f"{package.__name__}.{m.name}")
           for m in pkgutil.iter_modules(package.__path__)]
def signatures():
    return {f"{m.__name__}.{name}": len(d.signatures) for m in modules
            for name, d in vars(m).items() if isinstance(d, numba.core.registry.CPUDispatcher)}
package.warm_up()
ready = signatures()
for name in ("paper_mixed", "paper_obstacle"):
    scenario = load_scenario(Path(sys.argv[1]) / f"{name}.yaml")
    for method in ("paper", "general"):
        plan_scenario(scenario.with_changes(method=method))
later = signatures()
added = {k: later[k] - ready[k] for k in later if later[k] > ready[k]}
print(json.dumps({"kernels": len(ready), "compiled_later": added}))
"""


def test_after_warm_up_planning_compiles_nothing(config_dir, repo_root):
    found = script_result(PROBE, str(config_dir / "scenarios"), cwd=repo_root)
    assert found["kernels"] >= 20  # the probe sees the kernels (ga, general, paper, ...)
    assert found["compiled_later"] == {}
