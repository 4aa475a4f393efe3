"""Pages built beside the loop, the next one made ahead: each new session's document
is built on a thread of its own (one build at a time, the visitors' addresses in
turn), not on the event loop; for the page served from `AHEAD`, the next visitor's
document is built before they come.

What it changes (bokeh 3.9.2, panel 1.9.6, tornado 6.6.2, verified):

- ``panel.io.application.Application.on_session_created`` builds the document in an
  executor (`FairBuilder`) and awaits it (Bokeh awaits it before it initialises the
  document); ``Application.initialize_document`` then skips a document so built.
  Afterwards Panel is told the document belongs to the loop's thread
  (``panel.io.state.state._thread_id_``).
- ``bokeh.server.contexts.Document`` (the name Bokeh's ``create_session_if_needed``
  calls for a session's new document) returns the spare document when one is
  offered; ``ApplicationContext.create_session_if_needed`` offers it to a page asked
  for without a query, and refuses quietly (tornado's ``Finish``) a page whose client
  has gone; ``ApplicationContext.run_load_hook`` makes the first spare. A spare is
  built for a stand-in ``BokehSessionContext`` (its ``_request`` an empty
  ``contexts._RequestProxy``, the document's ``_session_context`` pointing at it);
  taken, the page reads the visitor's request again: Panel's paths
  (``Application._set_session_prefix``), the Location
  (``state._locations``, ``panel.io.location._get_location_params``), the
  stylesheets' target (app/mends/local_styles.py). The next spare is made once the
  server has been quiet (``ApplicationContext._loop.call_later``) for `SPARE_QUIET_S`.
- ``bokeh.server.views.ws.WSHandler.on_message`` notes that a page sent a message
  (the server is not quiet).

It installs app/mends/curdocs.py (a document built on the thread is never the loop's
current document) and app/mends/pull.py (the first message's reply made beside the
loop too).

Why: a page of the dashboard takes on the order of a second of Python to build; on
the loop that second stopped every other session, /liveness and new requests, and
the first visitor of a quiet server waited for all of it. Bokeh and Panel have no
hook to build a session's document elsewhere or ahead of its request.

Upstream (with the measurements): docs/upstream/bokeh-build-sessions-off-the-loop.md.
"""

from __future__ import annotations

import collections
import itertools
import pathlib
import threading
import time
import weakref

from . import curdocs, local_styles, pull

#: the page whose next visitor's document is made ahead (the dashboard)
AHEAD = pathlib.Path(__file__).resolve().parents[1] / "dashboard.py"
#: a spare document taken, the next one is made once the server has been quiet this
#: long [s] (no session made or built, no message from a page, no page waiting to be
#: built): a visitor who comes to a server left alone for a few seconds finds a page
#: ready, and a server at work builds no page for nobody beside its visitors' (a
#: build holds the interpreter for a second or two: every step of every visitor
#: meanwhile waits). A class stepping its sliders sends messages many times a
#: second; a visitor who pauses for 3 s gets the one build (which the next visitor
#: would have waited for) then. (At 30 s, a visitor who came while another used
#: their page found none ready and waited for a build of their own: drawn in
#: 2.5-3.4x the one-slider app's first page against 1.5-2.0x for a page made ahead,
#: docs/benchmarks.md.) Work of the server's own (a study's workers, the Article
#: tab's claims) does not count as busy.
SPARE_QUIET_S = 3.0
#: each application context's spare: (document, stand-in session context, its build)
SPARES: dict = {}
#: pages whose build was dropped because their client had gone before it started
DROPPED = {"pages": 0}
_ORIGINAL = {}


def install(ahead: pathlib.Path | None = AHEAD) -> None:
    """Build every session's document beside the loop; the next one of ``ahead``'s
    page before it is asked for (None: none ahead). Once per process."""
    import asyncio
    import contextvars

    import bokeh.server.contexts as contexts
    from bokeh.document import Document
    from bokeh.server.views.ws import WSHandler
    from panel.io.application import Application
    from panel.io.location import _get_location_params
    from panel.io.state import set_curdoc, state
    from panel.util import edit_readonly
    from tornado.web import Finish

    if _ORIGINAL:
        return
    curdocs.install()
    pull.install()
    builder = FairBuilder()
    created, initialize = Application.on_session_created, Application.initialize_document
    built = weakref.WeakSet()
    taken = weakref.WeakKeyDictionary()  # a spare's document -> its build, once taken
    offered = []   # the spare that Bokeh's next Document() call returns
    count = itertools.count(1)
    busy = {"last": 0.0}  # when a session was last made or a page last sent [monotonic s]

    def build(app, doc):
        # the thread is reused: the document is its current one for this build only.
        # Frozen: Bokeh walks the document's whole model graph again at every root
        # added and at every model that gains references (the template adds seven
        # roots, Panel's design hooks restyle each model); once, at the end, is enough
        if client_gone(request_of(doc)):  # asked for, then abandoned: not built
            DROPPED["pages"] += 1
            return
        try:
            with set_curdoc(doc), doc.models.freeze():
                initialize(app, doc)
        finally:  # a build is work: the quiet time counts from its end
            busy["last"] = time.monotonic()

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
                DROPPED["pages"] += 1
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
        if app_context in SPARES or not _ORIGINAL:
            return
        wait = busy["last"] + SPARE_QUIET_S - time.monotonic()
        if wait <= 0 and builder.pending():  # visitors' pages waiting to be built
            wait = SPARE_QUIET_S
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
                local_styles.point_at_the_server(doc, again=True)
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

    received = WSHandler.on_message

    async def on_message(self, fragment):  # a page's message: the server is not quiet
        busy["last"] = time.monotonic()
        return await received(self, fragment)

    _ORIGINAL.update(
        document=contexts.Document, on_message=received, create=create_session,
        load_hook=load_hook, created=created, initialize=initialize)
    contexts.Document = document
    WSHandler.on_message = on_message
    contexts.ApplicationContext.create_session_if_needed = create_session_if_needed
    contexts.ApplicationContext.run_load_hook = run_load_hook
    Application.on_session_created = on_session_created
    Application.initialize_document = initialize_document


def uninstall() -> None:
    """Bokeh's and Panel's own session making again (the spares are forgotten); and
    app/mends/pull.py's and curdocs.py's undone."""
    import bokeh.server.contexts as contexts
    from bokeh.server.views.ws import WSHandler
    from panel.io.application import Application

    if not _ORIGINAL:
        return
    contexts.Document = _ORIGINAL.pop("document")
    WSHandler.on_message = _ORIGINAL.pop("on_message")
    contexts.ApplicationContext.create_session_if_needed = _ORIGINAL.pop("create")
    contexts.ApplicationContext.run_load_hook = _ORIGINAL.pop("load_hook")
    Application.on_session_created = _ORIGINAL.pop("created")
    Application.initialize_document = _ORIGINAL.pop("initialize")
    SPARES.clear()
    pull.uninstall()
    curdocs.uninstall()


def installed() -> bool:
    return bool(_ORIGINAL)


class FairBuilder:
    """One thread that builds pages one at a time, taking the addresses in turn: the
    next build is the oldest one of the address after the last one served. A
    visitor whose address asked for one page waits for at most one build of every
    other address, however many pages one address asks for (measured:
    docs/upstream/bokeh-build-sessions-off-the-loop.md). A class behind one NAT is
    one address: it is served as before, one page after the other."""

    def __init__(self, name: str = "flangedyn-session"):
        self._queues = collections.OrderedDict()  # address -> deque of (fn, future)
        self._ready = threading.Condition()
        self._thread = threading.Thread(target=self._work, name=name, daemon=True)
        self._thread.start()

    def submit(self, address: str, fn, *args):
        """``fn(*args)`` on the builder's thread, in turn; a concurrent Future."""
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
