"""Canaries of the server's mends (app/mends/): each fails when the Bokeh internal a
mend patches changes shape, or when the mend stops taking effect. Each test installs
the mend and undoes it, so no later test runs against a patched Bokeh."""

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
from flangedyn_app.mends import decoding, refusals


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


def test_install_all_installs_every_mend_and_names_it():
    try:
        assert mends.install_all() == ["decoding", "refusals"]
        assert decoding.installed() and refusals.installed()
    finally:
        mends.uninstall_all()
    assert not decoding.installed() and not refusals.installed()
