import os
import sys

# tests import their helpers as a plain module
sys.path.insert(0, os.path.dirname(__file__))


#: a test file's rough cost on this 2-core machine [s], from the seconds per file
#: that a clean-clone run prints at its end (2026-12-20): files are handed to the
#: xdist workers in this order, the dearest first (the longest-processing-time
#: rule), so no long file starts last and keeps one worker busy while the others
#: idle. The image test comes after the first files (it costs about 100 s, listed
#: lower): the image is built in the background from the start of scripts/test.sh,
#: and a fresh machine needs ~5 min for it.
FILE_COST = {
    "ui/test_dashboard.py": 232, "ui/test_safety.py": 197, "ui/test_motion.py": 171,
    "ui/test_sessions.py": 120, "ui/test_offline.py": 103, "ui/test_docker.py": 76,
    "ui/test_cluster.py": 93, "ui/test_dynamics_tab.py": 85, "ui/test_serving.py": 58,
    "ui/test_teaching.py": 60, "ui/test_hostile.py": 43, "ui/test_memory.py": 42,
    "test_sweep.py": 39, "test_dynamics_view.py": 36, "test_solvers.py": 32,
    "test_spare.py": 32, "test_page_document.py": 31, "test_cli_limits.py": 25,
    "ui/test_stopping.py": 24, "test_executor.py": 19, "test_install.py": 19,
    "test_app_state.py": 16, "test_reproduce.py": 15,
}


def pytest_collection_modifyitems(config, items):
    here = os.path.dirname(__file__)

    def cost(item):
        rel = os.path.relpath(str(item.path), here).replace(os.sep, "/")
        return FILE_COST.get(rel, 0)
    items.sort(key=lambda item: -cost(item))  # stable: a file's tests keep their order


#: each test file's time [s] over this run, all its tests' setup, call and teardown
#: (the controller's view, with or without xdist): FILE_COST's measure
_FILE_SECONDS: dict = {}


def pytest_runtest_logreport(report):
    path = report.nodeid.split("::", 1)[0].removeprefix("tests/")  # as FILE_COST's keys
    _FILE_SECONDS[path] = _FILE_SECONDS.get(path, 0.0) + report.duration


def pytest_terminal_summary(terminalreporter):
    if not _FILE_SECONDS:
        return
    tr = terminalreporter
    tr.write_sep("=", "seconds per test file (setup + call + teardown; FILE_COST's measure)")
    total = sum(_FILE_SECONDS.values())
    for path, s in sorted(_FILE_SECONDS.items(), key=lambda kv: -kv[1])[:25]:
        tr.write_line(f"{s:8.1f} s  {path}")
    tr.write_line(f"{total:8.1f} s  in all ({len(_FILE_SECONDS)} files)")
