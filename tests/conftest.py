import os
import sys

# tests import their helpers as a plain module
sys.path.insert(0, os.path.dirname(__file__))


#: the longest modules start first, so that two workers (scripts/test.sh: pytest -n 2
#: --dist loadfile) end together instead of one finishing a long module alone; the
#: image test late (scripts/test.sh builds the image beside the install and the
#: first modules)
FIRST = ("ui/test_sessions.py", "ui/test_safety.py", "ui/test_dashboard.py",
         "ui/test_dynamics_tab.py", "ui/test_motion.py")
LAST = ("ui/test_docker.py",)


def pytest_collection_modifyitems(items):
    def rank(item):
        path = item.nodeid.split("::")[0].removeprefix("tests/")
        if path in FIRST:
            return FIRST.index(path)
        return len(FIRST) + 1 if path in LAST else len(FIRST)
    items.sort(key=rank)  # stable: the order within a module is kept
