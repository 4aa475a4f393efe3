"""What an install of flangedyn must hold: every module the library and the dashboard
import anywhere (at the top of a module or inside a function, on any tab), and the
files of the checkout (tests/test_install.py; the image: tests/ui/test_docker.py)."""

from __future__ import annotations

import ast
import pathlib

ROOT = pathlib.Path(__file__).resolve().parents[1]
#: the source folders and the package each is installed as
PACKAGES = {"flangedyn": ROOT / "flangedyn", "flangedyn_app": ROOT / "app"}
#: modules imported only for a feature of another extra than ``app``: name -> extra
OPTIONAL = {"dask": "cluster"}


def _module_of(path: pathlib.Path) -> str:
    for name, folder in PACKAGES.items():
        if folder in path.parents:
            rel = path.relative_to(folder).with_suffix("")
            parts = [name, *rel.parts]
            return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
    raise ValueError(path)


def from_module(node: ast.ImportFrom, package: str) -> str:
    """The absolute name of the module a ``from … import`` statement of a module of
    ``package`` imports from (relative imports resolved)."""
    if not node.level:
        return node.module
    base = package.split(".")
    base = base[:len(base) - node.level + 1]
    return ".".join(base + ([node.module] if node.module else []))


def imported_modules() -> list[str]:
    """Every module named by an import statement of the library or the dashboard,
    wherever it stands (relative imports resolved), but those of `OPTIONAL`."""
    found = set()
    for folder in PACKAGES.values():
        for path in sorted(folder.rglob("*.py")):
            module = _module_of(path)
            package = module if path.name == "__init__.py" else module.rpartition(".")[0]
            for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
                if isinstance(node, ast.Import):
                    found.update(a.name for a in node.names)
                elif isinstance(node, ast.ImportFrom):
                    name = from_module(node, package)
                    found.add(name)
                    # `from package import module`: the submodules too
                    for a in node.names:
                        found.add(f"{name}.{a.name}")
    return sorted(m for m in found
                  if m.split(".")[0] not in OPTIONAL and m != "__future__"
                  and not m.startswith("__future__."))


#: run by an interpreter of the install under test, given `imported_modules()` on
#: stdin: every module imported (``from X import name`` names may be attributes, not
#: modules: those are checked on their module); prints what failed, one per line
IMPORT_ALL = r"""
import importlib, sys
failed = []
for name in sys.stdin.read().split():
    try:
        importlib.import_module(name)
    except ModuleNotFoundError as e:
        parent, _, attr = name.rpartition(".")
        if e.name == name and parent:
            try:
                if hasattr(importlib.import_module(parent), attr):
                    continue
            except Exception as e2:
                failed.append(f"{parent}: {type(e2).__name__}: {e2}")
                continue
        failed.append(f"{name}: {type(e).__name__}: {e}")
    except Exception as e:
        failed.append(f"{name}: {type(e).__name__}: {e}")
print("\n".join(failed))
"""
