"""app/serve.py: the server's environment (allocator) and its command line."""

from __future__ import annotations

import pathlib
import sys

import pytest

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / "app"))
import serve  # noqa: E402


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


def test_command_refuses_a_wildcard_origin(monkeypatch):
    monkeypatch.setenv("FLANGEDYN_ALLOWED_ORIGIN", "*")
    with pytest.raises(SystemExit, match="refused"):
        serve.command()


def test_command_serves_the_dashboard_with_the_repository_on_the_import_path(monkeypatch):
    monkeypatch.delenv("FLANGEDYN_ALLOWED_ORIGIN", raising=False)
    cmd = serve.command()
    # `-m panel`: the working directory (serve.py changes to the repository) is
    # where the `app` package is imported from
    assert cmd[1:4] == ["-m", "panel", "serve"]
    assert cmd[4] == str(serve.ROOT / "app" / "dashboard.py")
    assert "--allow-websocket-origin=localhost:5006" in cmd
