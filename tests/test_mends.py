"""Canaries of the mends (app/mends/): each fails when the Panel, Bokeh, BokehJS or
Tornado internal a mend patches changes shape (or stops being used through the name
patched), or when the mend stops taking effect. Each test installs the mend and
undoes it, so no later test runs against a patched Panel or Bokeh; and no module of
the app outside app/mends/ names a private attribute of those libraries
(tests/test_private_names.py)."""

from __future__ import annotations

import asyncio
import base64
import gzip
import inspect
import logging

import pytest
from bokeh.core.serialization import DeserializationError, Deserializer
from bokeh.protocol import Protocol
from bokeh.protocol.exceptions import ValidationError
from bokeh.protocol.message import Message
from bokeh.server.protocol_handler import ProtocolHandler

from flangedyn_app import mends
from flangedyn_app.mends import (curdocs, debounce, decoding, discard, held_changes,
                                 kept_stylesheets, local_styles, nodelay, page_css,
                                 pages_ahead, paint, pull, refusals, same_models,
                                 shown_later, stranded_writes, upload)


@pytest.fixture
def mended(request):
    mend = request.param
    mend.install()
    yield mend
    mend.uninstall()
    assert not mend.installed()


def gz(data: bytes) -> dict:
    return {"type": "bytes", "data": base64.b64encode(gzip.compress(data)).decode()}


# ---- bounded decoding ----------------------------------------------------------------

def test_bokeh_still_decodes_compressed_bytes_without_a_limit():
    """What the mend stands in for: Bokeh's own decoder inflates whatever it is given
    (when this fails, Bokeh bounds it itself: see docs/upstream/)."""
    assert not decoding.installed()
    src = inspect.getsource(Deserializer._decode_bytes)
    assert "gzip.decompress" in src
    out = Deserializer().deserialize({"v": gz(b"\0" * (decoding.MAX_DECODED_BYTES + 1))})
    assert len(out["v"]) == decoding.MAX_DECODED_BYTES + 1


@pytest.mark.parametrize("mended", [decoding], indirect=True)
def test_decoding_is_bounded_per_message_and_a_normal_value_still_decodes(mended):
    assert Deserializer().deserialize({"v": gz(b"abc" * 1000)})["v"] == b"abc" * 1000
    with pytest.raises(DeserializationError, match="more than"):
        Deserializer().deserialize({"v": gz(b"\0" * (decoding.MAX_DECODED_BYTES + 1))})
    # two values of one message, each under the bound, together over it
    half = gz(b"\0" * (decoding.MAX_DECODED_BYTES // 2 + 1))
    with pytest.raises(decoding.over_limit_error()):
        Deserializer().deserialize({"a": half, "b": half})
    # multi-member gzip, as gzip.decompress takes it
    two = base64.b64encode(gzip.compress(b"x") + gzip.compress(b"y")).decode()
    assert Deserializer().deserialize({"v": {"type": "bytes", "data": two}})["v"] == b"xy"


@pytest.mark.parametrize("mended", [decoding], indirect=True)
def test_a_message_may_carry_only_a_bounded_number_and_size_of_buffers(mended):
    assert list(inspect.signature(Message.assemble_buffer).parameters) == [
        "self", "buf_header", "buf_payload"]
    proto = Protocol()

    def message(n):
        return proto.assemble(f'{{"msgid": "1", "msgtype": "PATCH-DOC", "num_buffers": {n}}}',
                              "{}", '{"events": []}')
    with pytest.raises(ValidationError, match="at most"):
        message(10**6).assemble_buffer({"id": "a"}, b"x")
    m = message(3)
    m.assemble_buffer({"id": "a"}, b"\0" * (decoding.MAX_DECODED_BYTES // 2))
    with pytest.raises(ValidationError, match="bytes"):
        m.assemble_buffer({"id": "b"}, b"\0" * (decoding.MAX_DECODED_BYTES // 2 + 1))
    ok = message(1)
    ok.assemble_buffer({"id": "a"}, b"abc")
    assert ok.complete and ok.buffers[0].data == b"abc"


# ---- quiet refusals ------------------------------------------------------------------

class _Conn:
    """What the handler uses of a ServerConnection."""

    def __init__(self):
        self.protocol = Protocol()
        self.closed = None
        self._socket = self

    def close(self, code, reason):
        self.closed = (code, reason)

    def error(self, message, text):  # ServerConnection.error, as Bokeh's is
        return self.protocol.create("ERROR", message.header["msgid"], text)


def _message(msgtype="PATCH-DOC"):
    return Protocol().assemble(f'{{"msgid": "m1", "msgtype": "{msgtype}"}}', "{}", "{}")


def test_bokeh_still_replies_an_error_with_the_servers_traceback():
    """What the mend stands in for: Bokeh's dispatch logs and replies the traceback."""
    assert not refusals.installed()
    handler = ProtocolHandler()
    assert set(handler._handlers) == {"PULL-DOC-REQ", "PUSH-DOC", "PATCH-DOC", "SERVER-INFO-REQ"}
    assert list(inspect.signature(ProtocolHandler.handle).parameters) == [
        "self", "message", "connection"]

    async def bad(message, connection):
        raise ValueError("a value " + "x" * 1000)
    handler._handlers["PATCH-DOC"] = bad
    logging.getLogger("bokeh.server.protocol_handler").disabled = True
    try:
        reply = asyncio.run(handler.handle(_message(), _Conn()))
    finally:
        logging.getLogger("bokeh.server.protocol_handler").disabled = False
    # (a connection.error is `protocol.create("ERROR", ...)` inside the except block)
    assert reply.msgtype == "ERROR" and "Traceback" in (reply.content["traceback"] or "")


@pytest.mark.parametrize("mended", [refusals], indirect=True)
def test_a_refused_message_is_one_short_line_and_a_reply_without_traceback(mended, caplog):
    handler, conn = ProtocolHandler(), _Conn()

    async def bad(message, connection):
        raise ValueError("a value " + "x" * 1000)
    handler._handlers["PATCH-DOC"] = bad
    with caplog.at_level(logging.WARNING, logger="flangedyn.server"):
        reply = asyncio.run(handler.handle(_message(), conn))
    assert reply.msgtype == "ERROR" and reply.content["traceback"] is None
    assert "refused" in reply.content["text"] and "x" * 10 not in reply.content["text"]
    [record] = caplog.records
    assert len(record.getMessage()) <= refusals.MAX_LINE and record.exc_info is None
    assert conn.closed is None
    # a flood: the connection is closed after MAX_INVALID in a second, then dropped
    for _ in range(refusals.MAX_INVALID + 3):
        asyncio.run(handler.handle(_message(), conn))
    assert conn.closed is not None
    assert asyncio.run(handler.handle(_message(), conn)) is None


@pytest.mark.parametrize("mended", [refusals], indirect=True)
def test_a_bug_of_ours_keeps_its_traceback_in_the_log(mended, caplog):
    handler = ProtocolHandler()

    async def buggy(message, connection):
        raise AttributeError("no such thing")
    handler._handlers["PATCH-DOC"] = buggy
    with caplog.at_level(logging.WARNING, logger="flangedyn.server"):
        asyncio.run(handler.handle(_message(), _Conn()))
    [record] = caplog.records
    assert record.levelno == logging.ERROR and record.exc_info is not None


@pytest.mark.parametrize("mended", [refusals], indirect=True)
def test_the_document_is_pulled_once_at_a_time_and_a_few_times_at_most(mended):
    handler, conn, pulled = ProtocolHandler(), _Conn(), []

    async def pull(message, connection):
        pulled.append(1)
        await asyncio.sleep(0.01)
        return connection.protocol.create("OK", "m1")
    handler._handlers["PULL-DOC-REQ"] = pull

    async def burst():
        return await asyncio.gather(*(handler.handle(_message("PULL-DOC-REQ"), conn)
                                      for _ in range(3)))
    replies = asyncio.run(burst())
    assert [r.msgtype for r in replies] == ["OK", "ERROR", "ERROR"] and len(pulled) == 1
    for _ in range(5):
        asyncio.run(handler.handle(_message("PULL-DOC-REQ"), conn))
    assert len(pulled) == refusals.MAX_PULLS


@pytest.mark.parametrize("mended", [refusals], indirect=True)
def test_bokehs_own_lines_keep_what_a_visitor_sent_short(mended, caplog):
    with caplog.at_level(logging.ERROR, logger="bokeh.server.views.ws"):
        logging.getLogger("bokeh.server.views.ws").error(
            "Unhandled exception receiving a message: %r: %r", ValueError("v"), "f" * 10**6)
    [record] = caplog.records
    assert len(record.getMessage()) < 300
    caplog.clear()
    with caplog.at_level(logging.ERROR, logger="bokeh.server.views.ws"):
        logging.getLogger("bokeh.server.views.ws").error(
            "Refusing websocket connection from Origin '%s'; currently we allow origins %r",
            "http://127.0.0.2:5006", {"127.0.0.1:5006"})
    # a short argument is logged as it is
    assert caplog.records[0].getMessage() == (
        "Refusing websocket connection from Origin 'http://127.0.0.2:5006'; "
        "currently we allow origins {'127.0.0.1:5006'}")


# ---- helpers of the canaries below ---------------------------------------------------

def uses(fn, name: str) -> bool:
    """``fn``'s code (its nested functions' too) looks ``name`` up (a global or an
    attribute): it still goes through the name a mend patches."""
    fn = inspect.unwrap(fn)
    stack = [fn.__code__]
    while stack:
        code = stack.pop()
        if name in code.co_names:
            return True
        stack += [c for c in code.co_consts if inspect.iscode(c)]
    return False


@pytest.fixture
def installed_mend(request):
    """The mend given (``indirect``), installed for the test and undone after it,
    with everything it patched back as it was."""
    mend = request.param
    assert not mend.installed()
    mend.install()
    yield mend
    mend.uninstall()
    assert not mend.installed()


# ---- no Nagle (nodelay) --------------------------------------------------------------

def _nodelay_of_a_real_session() -> int:
    """TCP_NODELAY of a real Bokeh server's websocket to a real client, read on the
    server's side."""
    import pathlib
    import socket
    import sys
    import threading

    from bokeh.application import Application
    from bokeh.application.handlers.function import FunctionHandler
    from bokeh.client import pull_session
    from bokeh.server.server import Server
    from tornado.ioloop import IOLoop

    sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / "scripts"))
    from browser import free_port

    port, box, ready = free_port(), {}, threading.Event()

    def run():
        asyncio.set_event_loop(asyncio.new_event_loop())
        srv = Server({"/app": Application(FunctionHandler(lambda doc: None))}, port=port,
                     address="127.0.0.1", io_loop=IOLoop.current(),
                     allow_websocket_origin=[f"127.0.0.1:{port}"])
        srv.start()
        box["srv"] = srv
        ready.set()
        srv.io_loop.start()

    threading.Thread(target=run, daemon=True).start()
    assert ready.wait(20)
    srv = box["srv"]
    try:
        with pull_session(url=f"http://127.0.0.1:{port}/app"):
            conns = list(srv._tornado._clients)
            assert len(conns) == 1
            sock = conns[0]._socket.ws_connection.stream.socket
            return sock.getsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY)
    finally:
        srv.io_loop.add_callback(srv.io_loop.stop)


def test_bokeh_still_opens_websockets_through_wshandler_open_with_nagle_on():
    """What the mend stands in for: Tornado calls ``WSHandler.open()`` for each
    connection, and neither Bokeh nor Tornado turns Nagle's algorithm off."""
    from bokeh.server.views.ws import WSHandler
    from tornado.websocket import WebSocketHandler

    assert not nodelay.installed()
    assert "open" in vars(WSHandler) and list(inspect.signature(WSHandler.open).parameters) == [
        "self"]
    assert issubclass(WSHandler, WebSocketHandler) and callable(WebSocketHandler.set_nodelay)
    assert _nodelay_of_a_real_session() == 0


@pytest.mark.parametrize("installed_mend", [nodelay], indirect=True)
def test_a_websocket_sends_each_frame_at_once(installed_mend):
    assert _nodelay_of_a_real_session() == 1


# ---- stranded writes -----------------------------------------------------------------

class _Socket:  # a socket type of its own: Panel's extra_socket_handlers writes to it
    pass


class _Writer:
    def __init__(self):
        self._socket = _Socket()


def _dispatch_a_stranded_message() -> list:
    """A message left queued with the queue's flag clear, and a write task after it:
    what the task sends."""
    import panel.io.document as pdoc
    from bokeh.document import Document

    sent = []
    pdoc.extra_socket_handlers[_Socket] = lambda conn, events=None, msg=None: (
        sent.append(msg) or [])
    doc, conn = Document(), _Writer()
    try:
        pdoc._WRITE_MSGS[doc] = {conn: ["the result"]}  # queued; the flag cleared
        assert doc not in pdoc._WRITE_BLOCK
        asyncio.run(pdoc._dispatch_msgs(doc))
        return sent
    finally:
        pdoc.extra_socket_handlers.pop(_Socket, None)
        pdoc._WRITE_MSGS.pop(doc, None)
        pdoc._WRITE_BLOCK.pop(doc, None)


def test_panel_still_writes_through_dispatch_msgs_and_strands_a_message():
    """What the mend stands in for: Panel starts its write tasks with the module's
    ``_dispatch_msgs`` (looked up when called), and a task that finds the flag clear
    sends nothing."""
    import panel.io.document as pdoc

    assert not stranded_writes.installed()
    assert inspect.iscoroutinefunction(pdoc._dispatch_msgs)
    from collections.abc import MutableMapping
    assert isinstance(pdoc._WRITE_BLOCK, MutableMapping)
    assert isinstance(pdoc._WRITE_MSGS, MutableMapping)
    assert uses(pdoc.schedule_write_events, "_dispatch_msgs")
    assert _dispatch_a_stranded_message() == []


@pytest.mark.parametrize("installed_mend", [stranded_writes], indirect=True)
def test_changes_panel_queued_behind_a_finished_write_task_are_sent(installed_mend):
    assert _dispatch_a_stranded_message() == ["the result"]


# ---- local stylesheets ---------------------------------------------------------------

def test_panel_still_rewrites_stylesheets_through_patch_stylesheet_to_its_cdn():
    """What the mend stands in for: Panel rewrites through the names patched, and,
    not knowing the document, rewrites a local stylesheet to its CDN."""
    import panel.io.resources as resources
    import panel.reactive as reactive
    from bokeh.document import Document
    from bokeh.models import ImportedStyleSheet
    from panel.theme.base import Design

    assert not local_styles.installed()
    assert reactive.patch_stylesheet is resources.patch_stylesheet
    assert uses(reactive.Reactive._get_properties, "patch_stylesheet")
    assert uses(Design._apply_params, "patch_stylesheet")  # imported when called
    assert uses(resources.patch_model_css, "patch_stylesheet")
    assert "dist_url" not in Document()._template_variables
    sheet = ImportedStyleSheet(url=f"{resources.LOCAL_DIST}css/loading.css")
    resources.patch_stylesheet(sheet, resources.CDN_DIST)
    assert sheet.url.startswith(resources.CDN_DIST)


@pytest.mark.parametrize("installed_mend", [local_styles], indirect=True)
def test_local_stylesheets_point_every_model_at_the_server(installed_mend):
    import panel.io.resources as resources
    from bokeh.document import Document
    from bokeh.models import ImportedStyleSheet

    doc = Document()
    local_styles.point_at_the_server(doc)
    assert local_styles.dist_url(doc) == resources.LOCAL_DIST
    # Panel's rewrite to its CDN (when it does not know the document) stays local
    sheet = ImportedStyleSheet(url=f"{resources.LOCAL_DIST}css/loading.css")
    resources.patch_stylesheet(sheet, resources.CDN_DIST)
    assert sheet.url.startswith(resources.LOCAL_DIST)
    sheet = ImportedStyleSheet(url=f"{resources.CDN_DIST}css/select.css")
    resources.patch_stylesheet(sheet, resources.CDN_DIST)
    assert not sheet.url.startswith("http")


# ---- page CSS rewritten only when needed ---------------------------------------------

def test_panel_still_rewrites_a_pages_css_through_patch_model_css():
    import panel.io.server as server

    assert not page_css.installed()
    assert list(inspect.signature(server.patch_model_css).parameters) == ["root", "dist_url"]
    assert uses(server.server_html_page_for_session, "patch_model_css")


def test_the_pages_css_is_rewritten_only_when_a_stylesheet_would_change(monkeypatch):
    import panel.io.server as server
    from bokeh.document import Document
    from bokeh.models import Div, ImportedStyleSheet
    from panel.io.resources import CDN_DIST, JS_VERSION, LOCAL_DIST

    walked = []
    monkeypatch.setattr(server, "patch_model_css", lambda root, dist_url: walked.append(root))
    page_css.install()
    try:
        local = Div(stylesheets=[ImportedStyleSheet(url=f"{LOCAL_DIST}a.css?v={JS_VERSION}")])
        Document().add_root(local)
        server.patch_model_css(local, dist_url=LOCAL_DIST)
        assert walked == []  # nothing to rewrite: not walked
        cdn = Div(stylesheets=[ImportedStyleSheet(url=f"{CDN_DIST}a.css")])
        Document().add_root(cdn)
        server.patch_model_css(cdn, dist_url=LOCAL_DIST)
        server.patch_model_css(local, dist_url="/prefix/" + LOCAL_DIST)
        assert walked == [cdn, local]
    finally:
        page_css.uninstall()
    assert not page_css.installed()


# ---- current documents per thread ----------------------------------------------------

def test_bokeh_still_keeps_its_patched_curdocs_in_one_module_list():
    import bokeh.io.doc

    assert not curdocs.installed()
    assert type(bokeh.io.doc._PATCHED_CURDOCS) is list
    assert uses(bokeh.io.doc.curdoc, "_PATCHED_CURDOCS")
    assert uses(bokeh.io.doc.patch_curdoc, "_PATCHED_CURDOCS")


def test_the_curdoc_stack_is_one_per_thread():
    import threading

    stacks = curdocs.CurdocStacks(["main"])
    assert len(stacks) == 1 and stacks[-1] == "main"
    seen = []

    def other():
        seen.append(len(stacks))
        stacks.append("built")
        seen.append(stacks[-1])
        stacks.pop()
    t = threading.Thread(target=other)
    t.start()
    t.join()
    assert seen == [0, "built"] and stacks[-1] == "main"


@pytest.mark.parametrize("installed_mend", [curdocs], indirect=True)
def test_a_document_patched_on_another_thread_is_not_this_threads_curdoc(installed_mend):
    import threading

    from bokeh.document import Document
    from bokeh.io.doc import curdoc, patch_curdoc

    mine, theirs, seen = curdoc(), Document(), []
    inside, leave = threading.Event(), threading.Event()

    def build():
        with patch_curdoc(theirs):
            seen.append(curdoc() is theirs)
            inside.set()
            leave.wait(10)
    t = threading.Thread(target=build)
    t.start()
    assert inside.wait(10)
    try:
        assert curdoc() is mine and seen == [True]
    finally:
        leave.set()
        t.join()


# ---- the whole document serialised beside the loop (pull) ----------------------------

def test_bokeh_still_answers_a_pull_through_handle_pull_on_the_loop():
    from bokeh.server.session import ServerSession

    assert not pull.installed()
    assert list(inspect.signature(ServerSession._handle_pull).parameters) == [
        "self", "message", "connection"]
    assert uses(ServerSession.pull, "_handle_pull")
    assert "PULL-DOC-REPLY" in inspect.getsource(ServerSession._handle_pull)


@pytest.mark.parametrize("installed_mend", [pull], indirect=True)
def test_a_pull_is_answered_from_a_thread_beside_the_loop(installed_mend):
    import threading
    import types

    from bokeh.document import Document
    from bokeh.server.session import ServerSession

    made_on = []

    class Proto(Protocol):
        def create(self, msgtype, *args, **kw):
            made_on.append(threading.current_thread().name)
            return super().create(msgtype, *args, **kw)

    async def answer():
        session = ServerSession("s1", Document())
        message = Protocol().assemble('{"msgid": "p1", "msgtype": "PULL-DOC-REQ"}', "{}", "{}")
        return await session._handle_pull(message, types.SimpleNamespace(protocol=Proto()))
    reply = asyncio.run(answer())
    assert reply.msgtype == "PULL-DOC-REPLY"
    assert made_on and made_on[0].startswith("flangedyn-pull")


# ---- pages built beside the loop, made ahead -----------------------------------------

def test_bokeh_and_panel_still_make_sessions_through_the_names_patched():
    """The names pages_ahead patches or reads are there and used as it assumes; its
    effect, a real server making pages ahead, is tests/test_spare.py's (in a child
    process: the mend is process-wide)."""
    import bokeh.server.contexts as contexts
    from bokeh.document import Document
    from bokeh.server.views.ws import WSHandler
    from panel.io.application import Application
    from panel.io.location import _get_location_params
    from panel.io.state import state

    assert not pages_ahead.installed()
    assert contexts.Document is Document
    create = contexts.ApplicationContext.create_session_if_needed
    assert list(inspect.signature(create).parameters) == [
        "self", "session_id", "request", "token"]
    assert uses(create, "Document") and uses(create, "_sessions")
    assert uses(create, "_pending_sessions")
    assert uses(contexts.ApplicationContext.__init__, "_loop")
    assert inspect.iscoroutinefunction(Application.on_session_created)
    assert list(inspect.signature(Application.initialize_document).parameters) == ["self", "doc"]
    assert callable(Application._set_session_prefix)
    assert inspect.iscoroutinefunction(WSHandler.on_message)
    assert list(inspect.signature(_get_location_params).parameters) == [
        "protocol", "host", "uri"]
    assert isinstance(state._locations, dict) or hasattr(state._locations, "get")
    assert hasattr(state._thread_id_, "__setitem__")
    ctx = contexts.BokehSessionContext("x", None, Document())
    assert hasattr(ctx, "_request") and hasattr(ctx, "_document")
    assert uses(type(Document()).session_context.fget, "_session_context")
    assert contexts._RequestProxy(None, arguments={}, cookies={}, headers={}).arguments == {}


def test_pages_ahead_installs_and_undoes_every_patch():
    import bokeh.io.doc
    import bokeh.server.contexts as contexts
    from bokeh.server.session import ServerSession
    from bokeh.server.views.ws import WSHandler
    from panel.io.application import Application

    def names():
        return (contexts.Document, WSHandler.on_message,
                contexts.ApplicationContext.create_session_if_needed,
                contexts.ApplicationContext.run_load_hook, Application.on_session_created,
                Application.initialize_document, ServerSession._handle_pull,
                bokeh.io.doc._PATCHED_CURDOCS)
    before = names()
    pages_ahead.install()
    try:
        assert pages_ahead.installed() and pull.installed() and curdocs.installed()
        assert all(a is not b for a, b in zip(before, names()))
    finally:
        pages_ahead.uninstall()
    assert all(a is b for a, b in zip(before, names()))
    assert not (pages_ahead.installed() or pull.installed() or curdocs.installed())


def test_the_page_builder_takes_the_addresses_in_turn():
    import threading

    builder, order = pages_ahead.FairBuilder("test-builder"), []
    gate, holding = threading.Event(), threading.Event()
    first = builder.submit("a", lambda: holding.set() or gate.wait(10))
    assert holding.wait(10)  # the thread is held while the rest queue
    futures = [builder.submit(addr, order.append, f"{addr}{i}")
               for addr, i in (("a", 1), ("a", 2), ("a", 3), ("b", 1), ("c", 1))]
    assert builder.pending() == {"a": 3, "b": 1, "c": 1}
    gate.set()
    for f in (first, *futures):
        f.result(10)
    assert order == ["a1", "b1", "c1", "a2", "a3"]


# ---- held changes --------------------------------------------------------------------

def _hold_seen(hold: bool) -> list:
    """A browser change of a widget whose watcher changes the page: was the
    document held meanwhile?"""
    import panel as pn
    from bokeh.document import Document

    doc, w, seen = Document(), pn.widgets.TextInput(), []
    w.get_root(doc)
    if hold:
        held_changes.hold_changes(w)
    w.param.watch(lambda e: seen.append(doc.callbacks.hold_value), "value")
    w._events = {"value": "typed"}  # what the browser sent, as Panel records it
    w._change_event(doc)
    return seen


def test_panel_still_handles_browser_changes_in_change_event_unheld():
    from panel.reactive import Syncable

    assert list(inspect.signature(Syncable._change_event).parameters) == ["self", "doc"]
    assert uses(Syncable._change_coroutine, "_change_event")
    assert uses(Syncable._server_change, "_change_event")
    assert _hold_seen(False) == [None]


def test_a_held_widgets_browser_change_is_sent_as_one_message():
    assert _hold_seen(True) == ["combine"]


# ---- debounce ------------------------------------------------------------------------

def test_panel_still_debounces_browser_changes_by_a_class_attribute():
    import panel as pn
    from panel.reactive import Syncable

    assert debounce.panels_debounce() == Syncable._debounce == 50
    assert uses(Syncable._server_change, "_debounce")
    assert "debounce" not in pn.widgets.FloatSlider.param  # no option for it


def test_a_debounced_widget_waits_its_own_delay():
    import panel as pn

    w, other = pn.widgets.FloatSlider(), pn.widgets.FloatSlider()
    debounce.debounce(w, 10)
    assert debounce.debounce_of(w) == 10 and debounce.debounce_of(other) == 50


# ---- same models ---------------------------------------------------------------------

def test_bokeh_still_recomputes_models_unless_its_freeze_count_is_up():
    from bokeh.document import Document
    from bokeh.document.models import DocumentModelManager

    assert isinstance(Document().models._freeze_count, int)
    assert uses(DocumentModelManager.invalidate, "_freeze_count")
    assert uses(DocumentModelManager._pop_freeze, "recompute")  # freeze() ends in a walk


def test_a_change_of_the_same_models_walks_nothing(monkeypatch):
    from bokeh.document import Document
    from bokeh.models import Column, Div

    doc = Document()
    a, b = Div(), Div()
    col = Column(children=[a], tags=[b])
    doc.add_root(col)
    walks = []
    monkeypatch.setattr(doc.models, "recompute", lambda: walks.append(1))
    col.update(children=[a, b], tags=[])
    assert walks  # Bokeh's own: a walk
    walks.clear()
    with same_models.same_models(doc):
        col.update(children=[a], tags=[b])
    assert walks == [] and doc.models._freeze_count == 0


# ---- discard a page built outside a session ------------------------------------------

def test_panel_still_keeps_records_of_a_page_in_views_and_templates():
    from panel.io.document import _destroy_document
    from panel.io.state import state

    from collections.abc import MutableMapping
    assert isinstance(state._views, MutableMapping)
    assert isinstance(state._templates, MutableMapping)
    assert list(inspect.signature(_destroy_document).parameters) == ["self", "session"]


def test_a_discarded_page_leaves_no_record_behind():
    import panel as pn
    from bokeh.document import Document

    doc = Document()
    pn.Row(pn.pane.Markdown("a"), pn.widgets.FloatSlider()).get_root(doc)
    assert discard.kept(doc) > 0
    discard.discard(doc)
    assert discard.kept(doc) == 0


# ---- BokehJS paints without CSS lookups (paint) --------------------------------------

def test_bokehjs_still_looks_visual_properties_up_in_css():
    """The method the script replaces is still BokehJS's (when this fails, the
    script leaves BokehJS alone, and the page paints as slowly as Bokeh does)."""
    import pathlib

    import bokeh

    js = pathlib.Path(bokeh.__file__).parent / "server" / "static" / "js" / "bokeh.js"
    src = js.read_text(encoding="utf-8")
    assert f"{paint.METHOD}(" in src and "core/visuals/visual" in src
    assert paint.METHOD in paint.SCRIPT.read_text(encoding="utf-8")


def test_every_page_lists_the_paint_script_from_the_package():
    assert paint.SCRIPT.is_file()
    assert paint.BokehPaint.__javascript__ == [
        paint.SCRIPT.relative_to(paint.SCRIPT.parents[1]).as_posix()]


# ---- classes of ours over Panel's private methods -------------------------------------

def _updates(model, monkeypatch):
    """The keyword names of every ``model.update`` call from now on."""
    seen = []
    cls = type(model)
    update = cls.update

    def record(self, **kw):
        if self is model:
            seen.append(set(kw))
        return update(self, **kw)
    monkeypatch.setattr(cls, "update", record)
    return seen


def test_panel_still_resends_an_html_panes_stylesheets_through_update(monkeypatch):
    import panel as pn
    from bokeh.document import Document

    assert list(inspect.signature(pn.pane.HTML._update).parameters) == ["self", "ref", "model"]
    pane = pn.pane.HTML("a", stylesheets=[":host { color: red }"])
    model = pane.get_root(Document())
    seen = _updates(model, monkeypatch)
    pane.object = "b"
    assert seen and "stylesheets" in set().union(*seen) and model.text.endswith("b")


def test_a_live_pane_sends_its_text_without_its_stylesheets(monkeypatch):
    from bokeh.document import Document

    for cls in (kept_stylesheets.LiveHTML, kept_stylesheets.LiveAlert):
        pane = cls("a", stylesheets=[":host { color: red }"])
        model = pane.get_root(Document())
        sheets = list(model.stylesheets)
        seen = _updates(model, monkeypatch)
        pane.object = "b"
        assert seen and "stylesheets" not in set().union(*seen), cls
        assert "b" in model.text and "a" not in model.text, cls
        assert list(model.stylesheets) == sheets, cls


def test_panel_still_builds_a_columns_children_in_get_model():
    import panel as pn
    from panel.layout.base import ListLike, Panel

    assert list(inspect.signature(Panel._get_model).parameters) == [
        "self", "doc", "root", "parent", "comm"]
    assert list(inspect.signature(Panel._update_model).parameters) == [
        "self", "events", "msg", "root", "model", "doc", "comm"]
    assert issubclass(pn.Column, ListLike)
    assert "_get_model" in vars(Panel) and "_update_model" in vars(Panel)
    # the held-back children's models are those the plain column builds, in order
    col = pn.Column(pn.pane.HTML("a"), pn.pane.HTML("b"))
    root = col.get_root()
    assert [m.text for m in root.children] == [o._models[root.ref["id"]][0].text
                                                for o in col.objects]


def test_a_shown_later_column_is_an_ordinary_one_outside_a_served_page():
    """(Served, its later children are held back until the page is drawn: the browser
    test tests/ui/test_dashboard.py::test_the_figures_below_the_fold_are_drawn_once_the_page_is.)"""
    import panel as pn

    a, b = pn.pane.HTML("a"), pn.pane.HTML("b")
    col = shown_later.ShownLater(a, b, later=[b])
    root = col.get_root()
    assert len(root.children) == 2 and root.tags == []


def test_panel_still_takes_upload_chunks_through_process_event():
    from types import SimpleNamespace

    import panel as pn

    assert "_process_event" in vars(pn.widgets.FileDropper)
    fd = pn.widgets.FileDropper()
    for i, part in enumerate((b"t,u\n", b"0,1\n"), 1):
        fd._process_event(SimpleNamespace(event_name="upload_event", data=dict(
            name="a.csv", chunk=i, total_chunks=2, data=part, type="text/csv")))
        if i == 1:  # the chunks so far, in the buffer the mend drops on a refusal
            assert list(fd._file_buffer) == ["a.csv"]
    assert fd.value == {"a.csv": "t,u\n0,1\n"}
    assert issubclass(upload.Upload, pn.widgets.FileDropper)


# ---- every mend, and nothing outside them --------------------------------------------

def test_every_mend_module_is_listed_and_says_what_why_versions_and_upstream():
    import pathlib
    import pkgutil

    every = mends.MENDS + mends.SERVER_MENDS + mends.PER_OBJECT + mends.SUBCLASSES
    listed = {mends.name(m) for m in every}
    found = {m.name for m in pkgutil.iter_modules(mends.__path__)}
    assert listed == found
    docs = pathlib.Path(__file__).resolve().parents[1] / "docs" / "upstream"
    for m in every:
        doc = m.__doc__
        assert "What it changes" in doc and "Why" in doc and "verified" in doc, m
        [report] = {w.strip(".,()") for w in doc.split() if w.startswith("docs/upstream/")}
        text = (docs.parent.parent / report).read_text(encoding="utf-8")
        assert text.startswith("# ") and "## Minimal reproduction" in text, report
        assert "## Proposed fix" in text, report


def test_install_all_installs_every_mend_and_names_it_and_undoes_it():
    try:
        assert mends.install_all() == [mends.name(m) for m in mends.MENDS]
        assert mends.install_all(server=True) == [
            mends.name(m) for m in mends.MENDS + mends.SERVER_MENDS]
        assert mends.summary().startswith("mends installed: decoding, refusals, ")
    finally:
        mends.uninstall_all()
    assert mends.installed() == []
