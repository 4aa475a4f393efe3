"""app/serve.py (``flangedyn serve``): the server's environment (allocator), its
command line and the versions it accepts. (The mends it installs, and their
canaries: tests/test_mends.py; no test here patches Panel or Bokeh in this process.)"""

from __future__ import annotations

import pathlib
import sys

import pytest
from packaging.specifiers import SpecifierSet

from flangedyn_app import serve


def test_jemalloc_is_preloaded_when_installed():
    env = serve.server_env({"PATH": "/bin"}, jemalloc="libjemalloc.so.2")
    assert env["LD_PRELOAD"] == "libjemalloc.so.2"
    assert env["PYTHONMALLOC"] == "malloc"  # small objects go to jemalloc too
    assert env["MALLOC_CONF"] == serve.JEMALLOC_CONF
    assert env["PATH"] == "/bin"


@pytest.mark.parametrize("given", [{"FLANGEDYN_JEMALLOC": "0"}, {"LD_PRELOAD": "libother.so"},
                                   {"PYTHONMALLOC": "debug"}])
def test_the_callers_choice_wins(given):
    env = serve.server_env(dict(given), jemalloc="libjemalloc.so.2")
    assert env == given


def test_without_jemalloc_the_environment_is_unchanged():
    assert serve.server_env({"A": "1"}, jemalloc="") == {"A": "1"}


def test_an_own_malloc_conf_is_kept():
    env = serve.server_env({"MALLOC_CONF": "narenas:2"}, jemalloc="libjemalloc.so.2")
    assert env["MALLOC_CONF"] == "narenas:2"


@pytest.mark.parametrize("given", [{"FLANGEDYN_ALLOWED_ORIGIN": "*"},
                                   {"FLANGEDYN_ALLOWED_ORIGIN": "a.example:80,*.example"}])
def test_command_refuses_a_wildcard_origin(given, capsys):
    with pytest.raises(SystemExit):
        serve.command([], given)
    assert "'*' is refused" in capsys.readouterr().err


def test_command_serves_the_installed_dashboard_from_any_directory():
    cmd = serve.command([], {})
    # -P: the working directory is not on the import path; the page is the package's
    assert cmd[1:5] == ["-P", "-m", "panel", "serve"]
    assert cmd[5] == str(serve.HERE / "dashboard.py")
    assert pathlib.Path(cmd[5]).is_file()
    # by default the machine's own browsers, at the port served
    assert cmd[cmd.index("--address") + 1] == "localhost"
    assert "--allow-websocket-origin=localhost:5006" in cmd
    assert "--allow-websocket-origin=127.0.0.1:5006" in cmd


def test_options_win_over_the_environment_which_wins_over_the_defaults():
    env = {"FLANGEDYN_PORT": "6000", "FLANGEDYN_ADDRESS": "0.0.0.0"}
    cmd = serve.command([], env)
    assert cmd[cmd.index("--port") + 1] == "6000"
    assert "--allow-websocket-origin=localhost:6000" in cmd
    cmd = serve.command(["--port", "7000", "--address", "127.0.0.1",
                         "--allow-websocket-origin", "lab.example:80",
                         "--allow-websocket-origin", "10.0.0.5:7000"], env)
    assert cmd[cmd.index("--port") + 1] == "7000"
    assert cmd[cmd.index("--address") + 1] == "127.0.0.1"
    assert [c for c in cmd if c.startswith("--allow")] == [
        "--allow-websocket-origin=lab.example:80", "--allow-websocket-origin=10.0.0.5:7000"]
    # a server listening everywhere is opened on this machine at localhost
    assert serve.page_url([], env) == "http://localhost:6000/dashboard"


def test_command_caps_websocket_messages_and_warms_before_serving():
    cmd = serve.command([], {})
    size = int(cmd[cmd.index("--websocket-max-message-size") + 1])
    from flangedyn.limits import MAX_BYTES
    # an upload chunk fits (app/mends/upload.py), a whole file over the limit never does
    assert 1_000_000 < size < MAX_BYTES
    assert cmd[cmd.index("--setup") + 1] == str(serve.HERE / "warm.py")


def test_the_tested_ranges_are_the_declared_ones_and_hold_what_is_installed():
    from importlib.metadata import version
    ranges = serve.tested_ranges()
    assert set(ranges) == set(serve.TESTED)
    for name, spec in ranges.items():
        assert spec.contains(version(name)), (name, version(name), spec)
        # bounded above: a release not yet tested is refused
        assert any(s.operator == "<" for s in spec), (name, spec)
    assert serve.check_versions() == []


def test_a_version_outside_the_range_is_refused_with_one_line(monkeypatch, capsys):
    monkeypatch.setattr(serve, "tested_ranges", lambda: {"panel": SpecifierSet(">=0.1,<0.2")})
    [line] = serve.check_versions()
    assert line.startswith("panel ") and line.endswith("outside the tested range panel<0.2,>=0.1")
    monkeypatch.setattr(serve.os, "execve", lambda *a: pytest.fail("served anyway"))
    monkeypatch.delenv("FLANGEDYN_ALLOW_UNTESTED", raising=False)
    with pytest.raises(SystemExit, match="refused: panel"):
        serve.main([])
    # the override serves, with a warning
    ran = []
    monkeypatch.setattr(serve.os, "execve", lambda *a: ran.append(a))
    monkeypatch.setenv("FLANGEDYN_ALLOW_UNTESTED", "1")
    serve.main(["--port", "5999"])
    assert ran and "WARNING, untested: panel" in capsys.readouterr().err


def test_work_done_on_a_thread_is_handed_to_the_servers_loop():
    """A worker thread's result reaches its session through the server's loop: the
    session callback is registered on the loop's thread (between two of its
    callbacks, outside any hold of the document), never on the worker's."""
    import asyncio
    import threading
    import types

    from tornado.ioloop import IOLoop

    from flangedyn_app.work import on_the_loop

    box, ready = {}, threading.Event()

    def run():
        asyncio.set_event_loop(asyncio.new_event_loop())
        box["loop"], box["thread"] = IOLoop.current(), threading.get_ident()
        ready.set()
        box["loop"].start()

    threading.Thread(target=run, daemon=True).start()
    assert ready.wait(10)
    added, done = [], threading.Event()

    def add_next_tick_callback(fn):  # the document's side, as Bokeh's
        added.append(threading.get_ident())
        done.set()
    doc = types.SimpleNamespace(
        add_next_tick_callback=add_next_tick_callback,
        session_context=types.SimpleNamespace(server_context=types.SimpleNamespace(
            application_context=types.SimpleNamespace(io_loop=box["loop"]))))
    try:
        worker = threading.Thread(target=on_the_loop, args=(doc, lambda: None))
        worker.start()
        worker.join()
        assert done.wait(10)
        assert added == [box["thread"]]
    finally:
        box["loop"].add_callback(box["loop"].stop)


def test_the_servers_setup_warms_and_gives_the_loop_the_interpreter_back_quickly():
    """app/warm.py, run as `panel serve --setup` runs it: the kernels and a first page
    made, sessions built beside the loop, and the thread switch interval shortened
    (the loop waits for the interpreter at each read and write while a page is
    built)."""
    import subprocess

    code = (f"import runpy, sys; runpy.run_path({str(serve.HERE / 'warm.py')!r}, "
            "run_name='panel_setup_module');"
            "from flangedyn_app.mends import pages_ahead;"
            "print('SWITCH', sys.getswitchinterval(), pages_ahead.installed())")
    proc = subprocess.run([sys.executable, "-c", code], cwd=serve.HERE.parent,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    line = [ln for ln in proc.stdout.splitlines() if ln.startswith("SWITCH")][-1]
    _, interval, beside = line.split()
    from flangedyn_app.warm import SWITCH_INTERVAL_S
    assert float(interval) == SWITCH_INTERVAL_S < 0.005 and beside == "True"
    assert "warm start:" in proc.stderr
    # the log names every mend installed, those applied to one object at a time and
    # the mended classes
    from flangedyn_app import mends
    [line] = [ln for ln in proc.stderr.splitlines() if ln.startswith("mends installed:")]
    every = [mends.name(m) for m in mends.MENDS + mends.SERVER_MENDS]
    assert line == ("mends installed: " + ", ".join(every) + "; per object: "
                    + ", ".join(mends.name(m) for m in mends.PER_OBJECT) + "; classes: "
                    + ", ".join(mends.name(m) for m in mends.SUBCLASSES)), line
