"""The install the tests run is the checkout as a user installs it, and holds every
module the library and the dashboard import (the image's own install is checked the
same way: tests/ui/test_docker.py)."""

from __future__ import annotations

import importlib.util
import pathlib
import subprocess
import sys

from installed import IMPORT_ALL, OPTIONAL, PACKAGES, ROOT, imported_modules


def test_the_walk_sees_the_imports_made_inside_functions():
    mods = imported_modules()
    # imported only inside functions: when a tab is first shown, when a file is saved
    for lazy in ("holoviews", "datashader", "holoviews.operation.datashader",
                 "matplotlib", "flangedyn_app.work", "packaging.requirements"):
        assert lazy in mods, lazy
    assert not any(m.split(".")[0] in OPTIONAL for m in mods)


def test_every_module_the_library_and_the_dashboard_import_is_installed():
    out = subprocess.run([sys.executable, "-P", "-c", IMPORT_ALL],
                         input="\n".join(imported_modules()), capture_output=True, text=True,
                         timeout=300)
    assert out.returncode == 0, out.stderr[-3000:]
    assert out.stdout.strip() == "", out.stdout


def test_every_package_of_the_checkout_is_installed():
    """pyproject.toml lists the packages (app/ is installed under another name): a
    new sub-package that is not listed is missing from every install but -e."""
    import tomllib
    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
                 ["packages"])
    found = set()
    for name, folder in PACKAGES.items():
        for init in folder.rglob("__init__.py"):
            rel = init.parent.relative_to(folder).parts
            found.add(".".join((name, *rel)))
    assert found == listed


def test_the_installed_package_is_this_checkout():
    """The tests run the installed package (scripts/test.sh installs the checkout
    without -e and runs pytest with -P): it must be this checkout's code and files."""
    stale = []
    for name, folder in PACKAGES.items():
        installed = pathlib.Path(importlib.util.find_spec(name).origin).parent
        for src in folder.rglob("*"):
            if not src.is_file() or "__pycache__" in src.parts:
                continue
            dst = installed / src.relative_to(folder)
            if not dst.is_file() or dst.read_bytes() != src.read_bytes():
                stale.append(str(src.relative_to(ROOT)))
    assert stale == [], ("the installed package is not this checkout (reinstall: "
                         f"bash scripts/test.sh, or pip install .): {stale[:10]}")
