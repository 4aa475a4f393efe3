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
