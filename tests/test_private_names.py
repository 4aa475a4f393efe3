"""No module of the app outside app/mends/ names a private attribute of Panel,
Bokeh, Tornado or param (issue 24): each such change is a mend of app/mends/, with
its canary (tests/test_mends.py) and its upstream report (docs/upstream/)."""

from __future__ import annotations


#: ``._name`` accesses in app/ outside app/mends/ that are not on a private
#: attribute of Panel, Bokeh, Tornado or param: namedtuple's public ``_replace``
#: (results of ours: flangedyn's records), and FlangeState's own ``_emptied`` that its
#: number parameters call on their owner (app/state.py)
OWN_PRIVATE_NAMES = {"_replace", "_emptied"}


def private_names(root) -> list[str]:
    """``file:line: expr._name`` for every access of a ``_``-name on anything but
    ``self``, ``cls`` or ``super()`` (a class of ours reading its own), every
    ``getattr(x, "_name")`` and every ``from panel/bokeh/tornado/param... import _name``,
    in the app's modules outside app/mends/."""
    import ast
    import pathlib

    out = []
    for f in sorted(pathlib.Path(root).rglob("*.py")):
        if "mends" in f.relative_to(root).parts:
            continue
        tree = ast.parse(f.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            name, base = None, None
            if isinstance(node, ast.Attribute):
                name, base = node.attr, node.value
            elif (isinstance(node, ast.Call) and isinstance(node.func, ast.Name)
                  and node.func.id in ("getattr", "setattr", "hasattr", "delattr")
                  and len(node.args) > 1 and isinstance(node.args[1], ast.Constant)
                  and isinstance(node.args[1].value, str)):
                name, base = node.args[1].value, node.args[0]
            elif isinstance(node, ast.ImportFrom) and node.module and node.module.split(".")[0] in (
                    "panel", "bokeh", "tornado", "param"):
                out += [f"{f.name}:{node.lineno}: from {node.module} import {a.name}"
                        for a in node.names if a.name.startswith("_")]
                continue
            if name is None or not name.startswith("_") or name.endswith("__"):
                continue
            own = (isinstance(base, ast.Name) and base.id in ("self", "cls")) or (
                isinstance(base, ast.Call) and isinstance(base.func, ast.Name)
                and base.func.id == "super")
            if not own and name not in OWN_PRIVATE_NAMES:
                out.append(f"{f.name}:{node.lineno}: {ast.unparse(base)}.{name}")
    return out


def test_no_private_names_outside_the_mends():
    """No module of the app but app/mends/ reaches into ``_private`` names of the
    libraries it uses (a new one goes into a mend, with its canary and report)."""
    import pathlib

    import flangedyn_app

    assert private_names(pathlib.Path(flangedyn_app.__file__).parent) == []


def test_the_private_names_check_finds_what_it_looks_for(tmp_path):
    (tmp_path / "a.py").write_text(
        "import panel.io.document as pdoc\n"
        "from panel.io.document import _destroy_document\n"
        "def f(w, doc, state):\n"
        "    w._debounce = 10\n"
        "    pdoc._dispatch_msgs(doc)\n"
        "    getattr(doc, '_template_variables')\n"
        "    self._mine, super()._get_model, state.x._replace\n")
    (tmp_path / "mends").mkdir()
    (tmp_path / "mends" / "b.py").write_text("x._anything\n")
    assert sorted(ln.split(": ", 1)[1] for ln in private_names(tmp_path)) == [
        "doc._template_variables", "from panel.io.document import _destroy_document",
        "pdoc._dispatch_msgs", "w._debounce"]


#: names that Panel's documentation tells a component of ours to define (custom
#: components: ``_esm``, ``_stylesheets``, ``_importmap``; ``_rename`` for
#: parameters that are not properties of the browser's model), and those param and
#: Panel make for every class (``_param__*``, ``_all_slots_``, ``_data_model*``)
DOCUMENTED = {"_esm", "_stylesheets", "_importmap", "_rename", "_template", "_scripts",
              "_child_config", "_extension_name", "_all_slots_"}
LIBRARIES = ("panel", "bokeh", "tornado", "param")


def overrides(modules) -> list[str]:
    """``module.Class._name (Base)`` for every ``_``-name a class of ``modules`` defines
    (itself or through a mixin of ours) that a Panel, Bokeh, Tornado or param class
    after it in the class's order also defines: an override of a private method."""
    import inspect

    out = []
    for mod in modules:
        for cls in vars(mod).values():
            if not inspect.isclass(cls) or cls.__module__ != mod.__name__:
                continue
            mro = cls.__mro__
            for i, own in enumerate(mro):
                if own.__module__.split(".")[0] in LIBRARIES:
                    continue
                for attr in vars(own):
                    if (not attr.startswith("_") or attr.startswith("__") or attr in DOCUMENTED
                            or attr.startswith(("_param__", "_data_model"))):
                        continue
                    base = next((b for b in mro[i + 1:] if b.__module__.split(".")[0]
                                 in LIBRARIES and attr in vars(b)), None)
                    if base is not None:
                        out.append(f"{mod.__name__}.{cls.__name__}.{attr} ({base.__name__})")
    return sorted(set(out))


def test_no_class_outside_the_mends_overrides_a_private_method():
    """A class of the app that overrides a private method of Panel's (or Bokeh's...)
    is a mend of app/mends/ (`mends.SUBCLASSES`), with its canary and report."""
    import importlib
    import pkgutil

    import flangedyn_app

    names = [m.name for m in pkgutil.walk_packages(flangedyn_app.__path__, "flangedyn_app.")
             if ".mends" not in m.name and m.name != "flangedyn_app.dashboard"]
    assert overrides([importlib.import_module(n) for n in names]) == []


def test_the_override_check_finds_an_override_through_a_mixin():
    import types

    import panel as pn

    mod = types.ModuleType("m")

    class Mixin:
        def _update(self, ref, model):  # HTMLBasePane's
            pass

    class Pane(Mixin, pn.pane.HTML):
        _rename = {}  # documented: not an override

        def _mine(self):  # no library defines it
            pass
    for c in (Mixin, Pane):
        c.__module__ = "m"
        setattr(mod, c.__name__, c)
    assert overrides([mod]) == ["m.Pane._update (HTMLBasePane)"]
