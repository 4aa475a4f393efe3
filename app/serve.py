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
``flangedyn.limits.MAX_BYTES`` before sending anything: app/upload.py).

Warm: before it accepts a connection the server compiles (or loads) every kernel,
imports the dashboard and builds one throw-away page (``--setup`` app/warm.py), so
the first visitor waits no longer than the next; from its start on it keeps the next
visitor's page made ahead (`build_sessions_beside_the_loop`).

Offline: every stylesheet, script and font comes from the server itself
(`local_stylesheets`), none from a CDN.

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
import itertools
import os
import pathlib
import sys
import threading
import time
import weakref

#: the installed package's folder (app/ in a checkout)
HERE = pathlib.Path(__file__).resolve().parent
#: the largest websocket message the server takes (Bokeh's default is 20 MB): an
#: upload chunk (1 MB, app/upload.py) with room to spare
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
    """Make every stylesheet of ``doc``'s models load from this server.

    Panel points its components' stylesheets at its CDN and rewrites them to the
    server's static route when it renders a session's HTML page (holoviz/panel#7073).
    Models made before that (a session created when its websocket connects, after
    the page's own session expired) or outside it (a lazily built tab, a design's
    modifiers) keep the CDN address. With the rewrite's target known from the start,
    every model is rewritten where it is made.

    Where Panel does not know the document (a design's modifiers applied to a model
    of a hidden tab) it "rewrites" to its CDN, turning a stylesheet of the server's
    into one of the CDN's: in a served page nothing is rewritten to the CDN
    (`_never_to_the_cdn`, installed once per process)."""
    _never_to_the_cdn()
    _page_css_patch_only_when_needed()
    doc._template_variables.setdefault("dist_url", local_dist_url(doc))


def mend_the_server() -> None:
    """The server's mends of Tornado's, Bokeh's and Panel's internals, installed once
    per process by the first session built (app/warm.py's warm-up builds one before
    the server accepts a connection): here, and those of app/mends/."""
    from .mends import install_all

    no_nagle()
    stranded_writes_sent()
    install_all()


def no_nagle() -> None:
    """Send every websocket frame at once: TCP_NODELAY on each connection opened
    from then on.

    Tornado leaves Nagle's algorithm on for websockets. A Bokeh message is a train of
    frames, each binary buffer (a data source's column) after a small JSON header:
    with Nagle, a small frame waits for the browser to acknowledge the data before
    it, and the browser delays its acknowledgement (by up to 40 ms). Measured on a
    slider step (eight columns of 2001 points, four energies): the last buffers came
    35-40 ms after the first ones while both sides were idle."""
    from bokeh.server.views.ws import WSHandler

    if getattr(WSHandler.open, "_fd_no_nagle", False):
        return
    opened = WSHandler.open

    def open(self):
        self.set_nodelay(True)
        return opened(self)
    open._fd_no_nagle = True
    WSHandler.open = open


def stranded_writes_sent() -> None:
    """Send the page changes that Panel queued but left behind.

    When a session's websocket is busy writing, Panel queues the changes it cannot
    send at once (``panel.io.document._WRITE_MSGS``) with a flag (``_WRITE_BLOCK``),
    and starts a task to send them. A task that finishes clears the flag; a later
    task that finds the flag clear returns at once, and the messages queued for it
    stay queued until some other change of that session is queued behind them. A
    slider step's result then never came: under load (50 sessions stepping every
    2 s on one process) 2 to 22 sessions of a 30 s trial lost a result this way,
    seen in their queue (one or two messages, the flag clear) while the server idled.
    Here a task that finds messages queued sends them, flag or not."""
    import panel.io.document as pdoc

    if getattr(pdoc._dispatch_msgs, "_fd_stranded", False):
        return
    dispatch = pdoc._dispatch_msgs

    async def dispatch_msgs(doc):
        if doc not in pdoc._WRITE_BLOCK and pdoc._WRITE_MSGS.get(doc):
            pdoc._WRITE_BLOCK[doc] = True
        return await dispatch(doc)
    dispatch_msgs._fd_stranded = True
    pdoc._dispatch_msgs = dispatch_msgs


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


def _never_to_the_cdn() -> None:
    import panel.io.resources as resources
    import panel.reactive as reactive

    original = resources.patch_stylesheet
    if getattr(original, "_flangedyn", False):
        return

    def patch_stylesheet(stylesheet, dist_url):
        if dist_url == resources.CDN_DIST and not resources.use_cdn():
            dist_url = resources.get_dist_path(cdn=False)  # the server's own route
        return original(stylesheet, dist_url)
    patch_stylesheet._flangedyn = True
    # theme/base.py imports it from resources where it uses it; reactive.py by name
    resources.patch_stylesheet = reactive.patch_stylesheet = patch_stylesheet


def _page_css_patch_only_when_needed() -> None:
    """Panel's rewrite of stylesheet addresses when it renders a session's page
    (``patch_model_css``) walks the document's whole model graph, on the event
    loop, for every page (0.1-0.2 s of this page's). With the addresses local from
    the start (`local_stylesheets`) it has nothing to rewrite: it runs only when a
    stylesheet of the document would change (a CDN address, a local one without
    Panel's version suffix, a page whose static route is not the plain local one)."""
    import panel.io.server as server
    from bokeh.models import ImportedStyleSheet
    from panel.io.resources import CDN_DIST, JS_VERSION, LOCAL_DIST

    original = server.patch_model_css
    if getattr(original, "_flangedyn", False):
        return
    suffix = f"?v={JS_VERSION}"

    def unchanged(url) -> bool:
        url = str(url)
        return not url.startswith(CDN_DIST) and (
            not url.startswith(LOCAL_DIST) or url.endswith(suffix))

    def patch_model_css(root, dist_url):
        doc = root.document
        if doc is not None and dist_url == LOCAL_DIST and all(
                unchanged(m.url) for m in doc.models if isinstance(m, ImportedStyleSheet)):
            return
        return original(root, dist_url)
    patch_model_css._flangedyn = True
    server.patch_model_css = patch_model_css


class _CurdocStacks:
    """Bokeh's stack of patched current documents (``bokeh.io.doc._PATCHED_CURDOCS``,
    a module-wide list), one per thread: a document built beside the event loop
    is never the loop's current document, nor the other way round."""

    def __init__(self, items=()):
        self._local = threading.local()
        self._first = list(items)  # what the importing thread had

    @property
    def _stack(self) -> list:
        if not hasattr(self._local, "stack"):
            self._local.stack, self._first = self._first, []
        return self._local.stack

    def __len__(self):
        return len(self._stack)

    def __getitem__(self, i):
        return self._stack[i]

    def append(self, item):
        self._stack.append(item)

    def pop(self, *i):
        return self._stack.pop(*i)


#: the page whose next visitor's document is made ahead (`build_sessions_beside_the_loop`)
DASHBOARD = HERE / "dashboard.py"
#: a spare document taken, the next one is made once the server has been quiet this
#: long [s] (no session made, no message from a page): a visitor who comes to a quiet
#: server finds a page ready, and a busy server builds no page for nobody beside the
#: pages of its visitors (a build holds the interpreter for a second or two: every
#: step of every visitor meanwhile waits)
SPARE_QUIET_S = 30.0
#: each application context's spare: (document, stand-in session context, its build)
SPARES: dict = {}
#: pages whose build was dropped because their client had gone before it started
DROPPED = {"pages": 0}
def local_dist_url(doc) -> str:
    """The address of Panel's own static files as ``doc``'s page sees it."""
    from panel.io.resources import LOCAL_DIST
    from panel.io.state import set_curdoc, state

    with set_curdoc(doc):
        rel = state.rel_path
    return f"{rel}/{LOCAL_DIST}" if rel else LOCAL_DIST


def build_sessions_beside_the_loop(ahead: pathlib.Path | None = DASHBOARD) -> None:
    """Build each new session's document on a thread of its own (one at a time),
    not on the event loop, which meanwhile serves every other session, /liveness
    and new requests; and for the application served from ``ahead``, build the next
    visitor's document before they come.

    A page of the dashboard takes on the order of a second of Python to build; on
    the loop that second would stop everything else. Bokeh awaits an application's
    ``on_session_created`` before the document is initialised (it may "delay
    session creation until the Future completes"): the document is built there, in
    an executor, and ``initialize_document`` then finds it done. The document is
    not yet known to any session or connection while it is built; afterwards Panel
    is told it belongs to the loop's thread.

    Made ahead: there is always one spare document of the page, built (or being
    built) as a session's would be, for a stand-in session with no query. Bokeh
    makes a session's document with a plain ``Document()`` call; that call is given
    the spare, the session's context replaces the stand-in's, and the page reads
    the visitor's request again (Panel's paths, the Location). Only a page asked for
    without a query takes it: one with a query is built for it, since a page already
    made would change too much of itself, its tabs among them.
    The next spare is made once the server has been quiet for `SPARE_QUIET_S`: no
    session made and no message from any page (made at once, its build would slow
    the page that took the spare and the pages of a class arriving together; made
    while a class works, it would hold every visitor's next steps up). A class
    arriving at once takes the spare and builds the other pages one at a time on the
    same thread, as before; a visitor who finds the spare still being built takes it
    and waits for the rest of its build only.

    Run once per server process (by app/warm.py, the ``--setup`` script)."""
    import asyncio
    import contextvars
    from concurrent.futures import ThreadPoolExecutor

    import bokeh.io.doc
    import bokeh.server.contexts as contexts
    from bokeh.document import Document
    from bokeh.server.session import ServerSession, _needs_document_lock
    from bokeh.server.views.ws import WSHandler
    from panel.io.application import Application
    from panel.io.location import _get_location_params
    from panel.io.state import set_curdoc, state
    from panel.util import edit_readonly
    from tornado.web import Finish

    if getattr(Application, "_flangedyn_beside_the_loop", False):
        return
    bokeh.io.doc._PATCHED_CURDOCS = _CurdocStacks(bokeh.io.doc._PATCHED_CURDOCS)
    builder = FairBuilder()
    puller = ThreadPoolExecutor(max_workers=1, thread_name_prefix="flangedyn-pull")
    created, initialize = Application.on_session_created, Application.initialize_document
    built = weakref.WeakSet()
    taken = weakref.WeakKeyDictionary()  # a spare's document -> its build, once taken
    offered = []   # the spare that Bokeh's next Document() call returns
    count = itertools.count(1)
    busy = {"last": 0.0}  # when a session was last made or a page last sent [monotonic s]
    dropped = DROPPED

    def build(app, doc):
        # the thread is reused: the document is its current one for this build only.
        # Frozen: Bokeh walks the document's whole model graph again at every root
        # added and at every model that gains references (the template adds seven
        # roots, Panel's design hooks restyle each model); once, at the end, is enough
        if client_gone(request_of(doc)):  # asked for, then abandoned: not built
            dropped["pages"] += 1
            return
        with set_curdoc(doc), doc.models.freeze():
            initialize(app, doc)

    def serves_ahead(app_context) -> bool:
        paths = [getattr(getattr(h, "_runner", None), "path", None)
                 for h in app_context.application.handlers]
        return ahead is not None and any(
            p and pathlib.Path(p).resolve() == ahead.resolve() for p in paths)

    def make_spare(app_context) -> None:
        doc = Document()
        stand_in = contexts.BokehSessionContext(f"flangedyn-spare-{next(count)}",
                                                app_context.server_context, doc)
        stand_in._request = contexts._RequestProxy(None, arguments={}, cookies={}, headers={})
        doc._session_context = weakref.ref(stand_in)
        future = asyncio.wrap_future(builder.submit(
            "", contextvars.Context().run, build, app_context.application, doc))
        future.add_done_callback(lambda f: f.cancelled() or f.exception())  # seen when taken
        SPARES[app_context] = (doc, stand_in, future)

    def document():  # bokeh.server.contexts' Document(): the spare if one is offered
        return offered.pop() if offered else Document()

    create_session = contexts.ApplicationContext.create_session_if_needed
    load_hook = contexts.ApplicationContext.run_load_hook

    async def create_session_if_needed(self, session_id, request=None, token=None):
        new = session_id and session_id not in self._sessions and (
            session_id not in self._pending_sessions)
        if new:
            busy["last"] = time.monotonic()
            if page_request(request) and client_gone(request):
                # asked for and abandoned before its turn: no session, no page, no
                # log line (tornado's Finish ends the request quietly)
                dropped["pages"] += 1
                raise Finish()
        spare = SPARES.get(self)
        if new and spare is not None and not asks_anything(request, token):
            # Bokeh's Document() comes before its first await: it takes this one
            del SPARES[self]
            offered.append(spare[0])
            taken[spare[0]] = spare[2]
            self._loop.call_later(SPARE_QUIET_S, spare_when_quiet, self)
        try:
            return await create_session(self, session_id, request, token)
        finally:
            offered.clear()

    def asks_anything(request, token) -> bool:
        # a page whose address has a query (its own, or the one its token carries)
        # is built for it: the spare is the plain page's
        args = (contexts.get_token_payload(token).get("arguments") if token else None)
        if args is None:
            args = getattr(request, "arguments", None) or {}
        return any(not k.startswith("bokeh-") for k in args)

    def run_load_hook(self):
        load_hook(self)
        if serves_ahead(self):
            make_spare(self)

    def spare_when_quiet(app_context) -> None:
        if app_context in SPARES:
            return
        wait = busy["last"] + SPARE_QUIET_S - time.monotonic()
        if wait > 0:
            app_context._loop.call_later(wait, spare_when_quiet, app_context)
        else:
            make_spare(app_context)

    def adopt(app, doc) -> None:
        """A spare becomes its visitor's: what the page read from the stand-in's
        (empty) request it reads from the visitor's."""
        with set_curdoc(doc):
            rel = state.rel_path
            app._set_session_prefix(doc)
            if state.rel_path != rel:
                doc._template_variables["dist_url"] = local_dist_url(doc)
            req = doc.session_context.request
            loc = state._locations.get(doc)
            if loc is not None and req is not None and req._request is not None:
                with edit_readonly(loc):
                    loc.param.update(_get_location_params(req.protocol, req.host, req.uri))

    async def on_session_created(self, session_context):
        await created(self, session_context)
        doc = session_context._document
        spare = taken.pop(doc, None)
        if spare is None:
            request = request_of(doc)
            await asyncio.wrap_future(builder.submit(
                getattr(request, "remote_ip", None) or "", contextvars.Context().run,
                build, self, doc))
        else:
            await spare  # built, or being built: a failure is raised (and logged) here
        built.add(doc)
        # the document's changes are made on the loop's thread from now on (those
        # of a spare's adoption too: Panel takes a change made on another thread
        # than the document's for one to be handed over to it)
        state._thread_id_[doc] = threading.get_ident()
        if spare is not None:
            adopt(self, doc)

    def initialize_document(self, doc):
        if doc not in built:  # a document not built beside the loop (Panel's own stubs)
            initialize(self, doc)

    # the first message of a page's websocket asks for the whole document: its
    # serialisation (a fifth of a build) is made beside the loop too, under the
    # document's lock as Bokeh's other handlers are, on a thread of its own (not
    # behind a page being built)
    @_needs_document_lock
    async def _handle_pull(self, message, connection):
        return await asyncio.get_running_loop().run_in_executor(
            puller, connection.protocol.create, "PULL-DOC-REPLY", message.header["msgid"],
            self.document)

    received = WSHandler.on_message

    async def on_message(self, fragment):  # a page's message: the server is not quiet
        busy["last"] = time.monotonic()
        return await received(self, fragment)

    contexts.Document = document
    WSHandler.on_message = on_message
    contexts.ApplicationContext.create_session_if_needed = create_session_if_needed
    contexts.ApplicationContext.run_load_hook = run_load_hook
    Application.on_session_created = on_session_created
    Application.initialize_document = initialize_document
    ServerSession._handle_pull = _handle_pull
    Application._flangedyn_beside_the_loop = True


class FairBuilder:
    """One thread that builds pages one at a time, taking the addresses in turn: the
    next build is the oldest one of the address after the last one served. A
    visitor whose address asked for one page waits for at most one build of every
    other address, however many pages one address asks for (100 page requests from
    one client kept a real visitor behind 60 of them waiting 48 s). A class behind
    one NAT is one address: it is served as before, one page after the other."""

    def __init__(self, name: str = "flangedyn-session"):
        import collections

        self._queues = collections.OrderedDict()  # address -> deque of (fn, future)
        self._ready = threading.Condition()
        self._thread = threading.Thread(target=self._work, name=name, daemon=True)
        self._thread.start()

    def submit(self, address: str, fn, *args):
        """``fn(*args)`` on the builder's thread, in turn; a concurrent Future."""
        import collections
        from concurrent.futures import Future

        future = Future()
        with self._ready:
            self._queues.setdefault(address, collections.deque()).append((fn, args, future))
            self._ready.notify()
        return future

    def pending(self) -> dict:
        with self._ready:
            return {a: len(q) for a, q in self._queues.items()}

    def _next(self):
        with self._ready:
            while not self._queues:
                self._ready.wait()
            address, queue = next(iter(self._queues.items()))
            item = queue.popleft()
            del self._queues[address]
            if queue:  # the address goes to the end of the turn
                self._queues[address] = queue
            return item

    def _work(self):
        while True:
            fn, args, future = self._next()
            if not future.set_running_or_notify_cancel():
                continue
            try:
                future.set_result(fn(*args))
            except BaseException as e:  # handed to whoever awaits the page
                future.set_exception(e)


def request_of(doc):
    """The tornado request that asked for ``doc``'s page, or None (a spare's)."""
    ctx = doc.session_context
    proxy = getattr(ctx, "request", None) if ctx is not None else None
    return getattr(proxy, "_request", None)


def page_request(request) -> bool:
    """``request`` asks for a page (not a websocket's upgrade)."""
    headers = getattr(request, "headers", None)
    return headers is not None and headers.get("Upgrade", "").lower() != "websocket"


def client_gone(request) -> bool:
    """The client of ``request`` closed its connection (a page nobody will see).

    Tornado reads nothing more of a connection while its request is handled, so it
    would learn of the close only when it writes the page: the socket is asked
    (a peek: nothing is consumed, and an end of file means the client is gone)."""
    import socket

    stream = getattr(getattr(request, "connection", None), "stream", None)
    if stream is None:
        return False
    if stream.closed():
        return True
    sock = getattr(stream, "socket", None)
    if sock is None:
        return True
    try:
        return sock.recv(1, socket.MSG_PEEK | socket.MSG_DONTWAIT) == b""
    except (BlockingIOError, InterruptedError):
        return False
    except OSError:
        return True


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
