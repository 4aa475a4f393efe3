"""The one serve command line: ``flangedyn serve``, the Docker image, the browser tests.

    flangedyn serve [--address A] [--port P] [--allow-websocket-origin H:P ...]
    python app/serve.py [the same options]      (from a checkout)

both run ``python -P -m panel serve <this package>/dashboard.py`` with the server's
options. The package (the app/ folder, installed as ``flangedyn_app``) is found
wherever it is installed: the command works from any directory. ``-P``: the working
directory is not put on the import path, so the installed package is what runs.

Options, each with an environment variable for its default (the image sets them):
``--address`` (FLANGEDYN_ADDRESS, default ``localhost``; ``0.0.0.0`` for every
interface), ``--port`` (FLANGEDYN_PORT, default 5006), ``--allow-websocket-origin``
(FLANGEDYN_ALLOWED_ORIGIN, comma-separated host[:port]; default ``localhost:PORT``
and ``127.0.0.1:PORT``; never ``*``): the addresses the browsers use for the page.

Tested versions: the server mends internals of Panel and Bokeh, so it refuses to
start with a Panel, Bokeh, param or HoloViews outside the ranges the package declares
(`check_versions`); FLANGEDYN_ALLOW_UNTESTED=1 starts it anyway, with a warning.

Bounded: a websocket message over `MAX_MESSAGE_BYTES` closes that connection only
(uploads come in chunks well under it, and the browser refuses files over
``flangedyn.limits.MAX_BYTES`` before sending anything: app/mends/upload.py).

Warm: before it accepts a connection the server compiles (or loads) every kernel,
imports the dashboard and builds one throw-away page (``--setup`` app/warm.py), so
the first visitor waits no longer than the next; from its start on it keeps the next
visitor's page made ahead (app/mends/pages_ahead.py).

Offline: every stylesheet, script and font comes from the server itself
(`local_stylesheets`), none from a CDN.

Every change to Panel's, Bokeh's and Tornado's internals is in app/mends/, one
module a mend; the server's log says at start-up which are installed.

Memory: a server keeps the memory its closed sessions used (the sessions are
freed; CPython's and glibc's allocators keep the pages).
Where jemalloc is installed (Debian's ``libjemalloc2``, installed by the image and
by scripts/test.sh), the server runs on it, with CPython's small-object allocator
handing everything to it and freed pages returned to the system within a second or
two (``server_env``). Without it the server runs as before, only holding more.
"""

from __future__ import annotations

import argparse
import ctypes.util
import os
import pathlib
import sys

#: the installed package's folder (app/ in a checkout)
HERE = pathlib.Path(__file__).resolve().parent
#: the largest websocket message the server takes (Bokeh's default is 20 MB): an
#: upload chunk (1 MB, app/mends/upload.py) with room to spare
MAX_MESSAGE_BYTES = 4 * 1024 * 1024
#: the interval of the server's websocket pings [ms]
KEEP_ALIVE_MS = 5000
#: the packages whose versions the server is tested with (pyproject.toml's ``app``
#: extra gives the ranges: `check_versions` reads them from the installed metadata)
TESTED = ("panel", "bokeh", "param", "holoviews")


def tested_ranges() -> dict:
    """``{package: SpecifierSet}`` of `TESTED`, as the installed flangedyn declares them."""
    from importlib.metadata import PackageNotFoundError, requires

    from packaging.requirements import Requirement

    try:
        reqs = [Requirement(r) for r in requires("flangedyn") or []]
    except PackageNotFoundError:  # run from a checkout that was never installed
        return {}
    ranges = {}
    for r in reqs:
        if r.name in TESTED and r.marker is not None and r.marker.evaluate({"extra": "app"}):
            ranges[r.name] = r.specifier
    return ranges


def check_versions(environ=None) -> list[str]:
    """The installed UI packages outside their tested range, each as one line.

    The server refuses to start with any (`main`), unless FLANGEDYN_ALLOW_UNTESTED=1."""
    from importlib.metadata import PackageNotFoundError, version

    out = []
    for name, spec in tested_ranges().items():
        try:
            v = version(name)
        except PackageNotFoundError:
            out.append(f"{name} is not installed (tested: {name}{spec}); "
                       f"install the dashboard with: pip install 'flangedyn[app]'")
            continue
        if not spec.contains(v, prereleases=True):
            out.append(f"{name} {v} is outside the tested range {name}{spec}")
    return out


def parse_args(argv=None, environ=None) -> argparse.Namespace:
    env = os.environ if environ is None else environ
    p = argparse.ArgumentParser(
        prog="flangedyn serve", description="Serve the flangedyn dashboard (at /dashboard).")
    p.add_argument("--address", default=env.get("FLANGEDYN_ADDRESS", "localhost"),
                   help="the address to listen on (FLANGEDYN_ADDRESS; default localhost; "
                        "0.0.0.0 for every interface)")
    p.add_argument("--port", type=int, default=int(env.get("FLANGEDYN_PORT", "5006")),
                   help="the port (FLANGEDYN_PORT; default 5006)")
    p.add_argument("--allow-websocket-origin", action="append", metavar="HOST[:PORT]",
                   help="an address browsers open the page at (repeatable; "
                        "FLANGEDYN_ALLOWED_ORIGIN, comma-separated; default "
                        "localhost:PORT and 127.0.0.1:PORT)")
    args = p.parse_args(argv)
    if not 0 < args.port < 65536:
        p.error(f"--port must be 1-65535, got {args.port}")
    given = args.allow_websocket_origin
    if given is None:
        given = env.get("FLANGEDYN_ALLOWED_ORIGIN", f"localhost:{args.port},127.0.0.1:{args.port}")
        given = [given]
    origins = [o.strip() for g in given for o in g.split(",") if o.strip()]
    if not origins or any("*" in o for o in origins):
        p.error("the allowed websocket origins must list host[:port]; '*' is refused")
    args.origins = origins
    return args


def command(argv=None, environ=None) -> list[str]:
    """The server's command line for these options."""
    args = parse_args(argv, environ)
    cmd = [sys.executable, "-P", "-m", "panel", "serve", str(HERE / "dashboard.py"),
           "--address", args.address, "--port", str(args.port), "--liveness",
           "--num-procs", "1",
           # closed sessions are cleaned up within seconds
           # (5 s: a page whose scripts take longer than that to connect is given a
           # session made at its websocket's connection instead, built a second time)
           "--check-unused-sessions", "1000", "--unused-session-lifetime", "5000",
           "--websocket-max-message-size", str(MAX_MESSAGE_BYTES),
           # a ping to every page every KEEP_ALIVE_MS: a proxy in front (nginx's
           # proxy_read_timeout, scripts/nginx.conf.template) then closes the
           # websockets of a server that stopped answering within seconds, and their
           # pages say the connection was lost (Bokeh's default: 37 s)
           "--keep-alive", str(KEEP_ALIVE_MS),
           "--setup", str(HERE / "warm.py")]
    cmd += [f"--allow-websocket-origin={o}" for o in args.origins]
    return cmd


def page_url(argv=None, environ=None) -> str:
    """The address to open: a listening address of every interface is opened locally."""
    args = parse_args(argv, environ)
    host = "localhost" if args.address in ("0.0.0.0", "::", "") else args.address
    return f"http://{host}:{args.port}/dashboard"


def main(argv=None) -> None:
    """Check the versions, say where the page is, become the server (SIGTERM goes to it)."""
    cmd = command(argv)
    bad = check_versions()
    if bad:
        if os.environ.get("FLANGEDYN_ALLOW_UNTESTED") != "1":
            sys.exit("flangedyn serve: refused: " + "; ".join(bad)
                     + " (pip install -c constraints.txt '.[app]' installs the tested ones;"
                       " FLANGEDYN_ALLOW_UNTESTED=1 serves anyway)")
        print("flangedyn serve: WARNING, untested: " + "; ".join(bad), file=sys.stderr)
    print(f"flangedyn: the dashboard will be at {page_url(argv)} once warm", file=sys.stderr,
          flush=True)
    os.execve(cmd[0], cmd, server_env())


def local_stylesheets(doc) -> None:
    """Make every stylesheet of ``doc``'s models load from this server, none from
    Panel's CDN, and Panel's rewrite of them when it renders the page run only when
    one would change (app/mends/local_styles.py, app/mends/page_css.py)."""
    from .mends import local_styles, page_css

    local_styles.install()
    page_css.install()
    local_styles.point_at_the_server(doc)


def mend_the_server() -> None:
    """The server's mends of Tornado's, Bokeh's and Panel's internals that every
    served page needs (app/mends/: `MENDS`), installed once per process by the first
    session built (app/warm.py's warm-up builds one before the server accepts a
    connection)."""
    from .mends import install_all

    install_all()


def page_query(location) -> None:
    """Give ``location`` the query of the page its session serves, when it has none.

    A session is normally made by the page's request and its Location parses that
    request's query. One made when the page's websocket connects (the page's own
    session expired before its scripts ran: a slow network, a busy server) has
    only the websocket's request, without the query; the query the page was asked
    with is in the session's arguments all the same."""
    from urllib.parse import urlencode

    from panel.io.state import state

    if location is None or location.search:
        return
    pairs = []
    for k, values in (state.session_args or {}).items():
        if k.startswith("bokeh-") or not values:
            continue
        v = values[-1]
        pairs.append((k, v.decode("utf-8", "replace") if isinstance(v, bytes) else str(v)))
    if pairs:
        location.search = "?" + urlencode(pairs)


#: the page whose next visitor's document is made ahead (app/mends/pages_ahead.py)
DASHBOARD = HERE / "dashboard.py"


#: jemalloc: purge freed pages after 1 s, in its own thread (no request waits for it)
JEMALLOC_CONF = "background_thread:true,dirty_decay_ms:1000,muzzy_decay_ms:0"


def server_env(environ: dict | None = None, jemalloc: str | None = None) -> dict:
    """The server's environment: ``environ`` (default os.environ) plus jemalloc
    preloaded when it is installed, unless LD_PRELOAD or PYTHONMALLOC is already set
    (the caller's choice wins) or FLANGEDYN_JEMALLOC=0."""
    env = dict(os.environ if environ is None else environ)
    if env.get("FLANGEDYN_JEMALLOC", "1") == "0" or "LD_PRELOAD" in env or "PYTHONMALLOC" in env:
        return env
    lib = jemalloc if jemalloc is not None else ctypes.util.find_library("jemalloc")
    if lib:
        env.update(LD_PRELOAD=lib, PYTHONMALLOC="malloc",
                   MALLOC_CONF=env.get("MALLOC_CONF", JEMALLOC_CONF))
    return env


if __name__ == "__main__":
    main()
