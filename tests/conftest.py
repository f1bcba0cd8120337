"""Shared test set-up.

``tests/core`` tests the Blender-independent mathematics and needs only numpy; ``tests/blender``
runs real Blender (the bpy module) with the add-on built, installed from its zip and enabled,
the way a user gets it.  Run everything with ``python -m pytest tests`` (see README).
"""

import importlib.util
import os
import re
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]

# Under tools/test.sh and CI (which set AB_STRICT=1) a missing or broken bpy fails the run
# (tests/blender/conftest.py imports it without importorskip) and every skip must be on the
# allow-list below, at most as many times as it says; anything else fails the session.
STRICT = os.environ.get("AB_STRICT") == "1"

# (test id prefix, reason regex, at most this many, why it may skip)
ALLOWED_SKIPS = (
    ("tests/blender/test_eevee.py::", r"EEVEE cannot render here: no GPU/EGL", 1,
     "EEVEE needs a GPU context (EGL); a headless machine without one cannot open it"),
    ("tests/blender/test_farm.py::test_flamenco", r"needs node", 1,
     "the Flamenco job compiler is JavaScript: node (a system package, not pip) runs it where installed"),
)

try:  # the parser fuzz tests (tests/core/test_expr_fuzz.py); tools/env.sh installs hypothesis
    from hypothesis import settings as _hypothesis_settings
except ImportError:  # pragma: no cover - the fuzz module then fails to import, loudly
    pass
else:
    # "ab": bounded and reproducible (derandomized: the same examples on every run and
    # machine, no example database); "explore": HYPOTHESIS_PROFILE=explore, random and longer.
    _hypothesis_settings.register_profile("ab", max_examples=300, derandomize=True, database=None,
                                          deadline=None, print_blob=True)
    _hypothesis_settings.register_profile("explore", max_examples=5000, deadline=None)
    _hypothesis_settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ab"))


def load_source_package():
    """The repository itself imported as the package ``analytic_bump`` (no bpy needed: the root
    ``__init__`` imports bpy only inside ``register``)."""
    name = "analytic_bump"
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(
        name, REPO / "__init__.py", submodule_search_locations=[str(REPO)]
    )
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


load_source_package()


def pytest_configure(config):
    config.addinivalue_line(
        "markers", "slow: one of the suite's longest tests (5-30 s: whole-teapot bakes, script runs in a "
        "subprocess); tools/test.sh's default run has them on tools/env.sh AB_FULL_SUITE only (see README)")


@pytest.fixture(scope="session")
def repo_root() -> Path:
    return REPO


@pytest.hookimpl(trylast=True)
def pytest_unconfigure(config):
    """bpy 4.x can crash while the interpreter shuts down, after every test has passed; a crash
    there would turn a green run red (or hide the real exit status).  Once pytest has reported,
    leave with its own exit status and skip the interpreter's teardown."""
    if "bpy" in sys.modules:
        import os

        status = getattr(config, "_ab_exitstatus", None)
        if status is not None:
            sys.stdout.flush()
            sys.stderr.flush()
            os._exit(int(status))


_SKIPS: list[tuple[str, str]] = []  # (test id, reason) of every skip in this session


def _skip_reason(report) -> str:
    longrepr = report.longrepr
    if isinstance(longrepr, tuple) and len(longrepr) == 3:
        reason = str(longrepr[2])
    else:
        reason = str(longrepr)
    if getattr(report, "wasxfail", None) is not None:
        reason = f"xfail: {report.wasxfail}"
    return reason.removeprefix("Skipped: ")


def pytest_runtest_logreport(report):
    if report.skipped:
        _SKIPS.append((report.nodeid, _skip_reason(report)))


def pytest_collectreport(report):
    if report.skipped:  # a whole module skipped (importorskip at module level)
        _SKIPS.append((report.nodeid or "<collection>", _skip_reason(report)))


def unexpected_skips(skips) -> list[str]:
    """The skips not covered by ALLOWED_SKIPS (or beyond an entry's count), as lines."""
    used = [0] * len(ALLOWED_SKIPS)
    bad = []
    for nodeid, reason in skips:
        for i, (prefix, pattern, most, _) in enumerate(ALLOWED_SKIPS):
            if nodeid.startswith(prefix) and re.search(pattern, reason) and used[i] < most:
                used[i] += 1
                break
        else:
            bad.append(f"{nodeid}: {reason}")
    return bad


def pytest_terminal_summary(terminalreporter):
    if not _SKIPS:
        return
    bad = unexpected_skips(_SKIPS)
    terminalreporter.section("skips")
    for nodeid, reason in _SKIPS:
        terminalreporter.write_line(f"skipped {nodeid}: {reason}")
    if STRICT and bad:
        terminalreporter.write_line(f"error: {len(bad)} skip(s) not on the allow-list (tests/conftest.py "
                                    "ALLOWED_SKIPS); under AB_STRICT=1 that fails the run", red=True)


def pytest_sessionfinish(session, exitstatus):
    if STRICT and unexpected_skips(_SKIPS) and exitstatus == 0:
        session.exitstatus = exitstatus = pytest.ExitCode.TESTS_FAILED
    session.config._ab_exitstatus = exitstatus
