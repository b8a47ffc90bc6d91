"""mobman's Fast DDS profile (``fastdds_profile.xml`` beside this module): reliable writers
send a heartbeat every :data:`HEARTBEAT_PERIOD_S` instead of Fast DDS's 3 s, so a sample a
loaded reader dropped is sent again within about that long.

:func:`use_default` points ``FASTRTPS_DEFAULT_PROFILES_FILE`` at the file unless the
environment already names a profile file (a user's own Fast DDS configuration wins). Fast
DDS reads the variable when rclpy creates the process's participant, so it must run before
``rclpy.init``: every node's entry point does (:func:`mobman_ros.nodes.lifecycle.run_node`),
and so does the test suite's conftest for its probes.
"""

from __future__ import annotations

import os
from collections.abc import MutableMapping
from pathlib import Path

PROFILE_FILE = Path(__file__).with_name("fastdds_profile.xml")
# The variables Fast DDS reads the profile file from (2.x and 3.x names).
PROFILE_VARIABLES = ("FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE")
HEARTBEAT_PERIOD_S = 0.1  # as in PROFILE_FILE


def use_default(environ: MutableMapping[str, str] = os.environ) -> str | None:
    """Name :data:`PROFILE_FILE` in ``environ`` unless a profile file is named there already
    or the file is missing; returns the profile file now in effect (None: Fast DDS's own
    defaults)."""
    for name in PROFILE_VARIABLES:
        if environ.get(name):
            return environ[name]
    if not PROFILE_FILE.is_file():
        return None
    environ[PROFILE_VARIABLES[0]] = str(PROFILE_FILE)
    return str(PROFILE_FILE)
