"""A hardening test at two sizes: a short run in the suite (marked ``integration``, as every
test that starts ROS processes) and the full run that only ``make stress`` takes (marked
``stress``); each writes its figures under its own name (``<name>_fast`` for the short)."""

from __future__ import annotations

from collections.abc import Sequence

import pytest


def short_and_full(
    argnames: Sequence[str], short: tuple, full: tuple, ids: tuple[str, str] = ("short", "full")
):
    """Parametrise a test's ``argnames`` over the ``short`` values (marked integration) and
    the ``full`` ones (marked stress)."""
    return pytest.mark.parametrize(
        argnames,
        [
            pytest.param(*short, marks=pytest.mark.integration, id=ids[0]),
            pytest.param(*full, marks=pytest.mark.stress, id=ids[1]),
        ],
    )
