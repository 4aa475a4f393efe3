import os
import sys

# tests import their helpers as a plain module
sys.path.insert(0, os.path.dirname(__file__))


#: a test file's rough cost on this 2-core machine [s], from `--durations=0` of a
#: clean-clone run: files are handed to the xdist workers in this order, the
#: dearest first (the longest-processing-time rule), so no long file starts last
#: and keeps one worker busy while the others idle. The image test comes after the
#: first files: the image is built in the background from the start of
#: scripts/test.sh, and a fresh machine needs ~5 min for it.
FILE_COST = {
    "ui/test_dashboard.py": 272, "ui/test_safety.py": 195, "ui/test_dynamics_tab.py": 183,
    "ui/test_motion.py": 163, "ui/test_cluster.py": 121, "ui/test_docker.py": 85,
    "ui/test_teaching.py": 100, "ui/test_sessions.py": 130, "ui/test_offline.py": 120,
    "ui/test_memory.py": 72, "ui/test_serving.py": 64, "ui/test_hostile.py": 51,
    "test_solvers.py": 35, "test_page_document.py": 24, "test_install.py": 20,
    "test_sweep.py": 19, "ui/test_stopping.py": 18, "test_reproduce.py": 18,
    "test_dynamics_view.py": 18, "test_spare.py": 17,
}


def pytest_collection_modifyitems(config, items):
    here = os.path.dirname(__file__)

    def cost(item):
        rel = os.path.relpath(str(item.path), here).replace(os.sep, "/")
        return FILE_COST.get(rel, 0)
    items.sort(key=lambda item: -cost(item))  # stable: a file's tests keep their order
