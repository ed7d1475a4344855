"""Shared helpers for the test layers (unit, validation, system)."""

import os
import sys

from contract import messages as M

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BIN = os.path.join(os.path.dirname(sys.executable), "reentry")


def default_sigint():
    """preexec_fn for a child a test will interrupt: SIGINT back to its default. A shell
    running the tests in the background (`make test &`, nohup) starts them with SIGINT
    ignored, and Python then leaves it ignored in every child: the interrupt would be lost."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_DFL)


def guidance_command(**fields) -> M.GuidanceCommand:
    """A guidance/command for a test: a steered, reachable answer at step 10, every field
    set; `fields` overrides any of them."""
    d = dict(
        step=10,
        t_ns=1_000_000_000,
        alpha_deg=45.0,
        bank_deg=45.6,
        mode="alpha_bank",
        reachable=True,
        converged=True,
        reason=None,
        detail="",
        predicted_lat_deg=0.0,
        predicted_lon_deg=0.0,
        predicted_miss_m=0.0,
        miss_along_m=0.0,
        miss_cross_m=0.0,
        current_lat_deg=0.0,
        current_lon_deg=0.0,
        current_miss_m=0.0,
        current_miss_along_m=0.0,
        current_miss_cross_m=0.0,
        peak_load_g=3.0,
        peak_heat_rate_wpm2=1e6,
        time_to_go_s=300.0,
        density_factor=1.0,
        iterations=1,
        trajectories=3,
        compute_ms=1.0,
    )
    d.update(fields)
    return M.make(M.GuidanceCommand, **d)


_MARK_BY_DIRECTORY = {"system": "system", "validation": "validation"}


def pytest_collection_modifyitems(config, items):
    """The markers follow the directory: tests/system/ is `system`, tests/validation/
    `validation` (`make test-fast` leaves out the system tests)."""
    import pytest

    for item in items:
        parts = item.path.relative_to(REPO).parts
        mark = _MARK_BY_DIRECTORY.get(parts[1]) if len(parts) > 2 and parts[0] == "tests" else None
        if mark is not None:
            item.add_marker(getattr(pytest.mark, mark))
