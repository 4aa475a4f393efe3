"""The load benchmark's protocol client (benchmarks/bench_load.py), without a server:
the messages it sends are valid Bokeh protocol messages that apply to a real
document, and it recognises the response data among the server's messages."""

from __future__ import annotations

import asyncio
import concurrent.futures
import pathlib
import sys

import pytest
from bokeh.document import Document
from bokeh.models import ColumnDataSource, Column, Slider
from bokeh.protocol import Protocol
from bokeh.protocol.receiver import Receiver

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / "benchmarks"))
import bench_load as bl  # noqa: E402


def decode(parts):
    """Our frames through bokeh's own receiver: the message a server would get."""
    rec = Receiver(Protocol())

    async def run():
        msg = None
        for p in parts:
            msg = await rec.consume(p)
        return msg
    # in a thread of its own: an event loop may be running in this one (a browser
    # test's Playwright, run before in the same worker)
    with concurrent.futures.ThreadPoolExecutor(1) as ex:
        return ex.submit(asyncio.run, run()).result()


def a_document():
    doc = Document()
    src = ColumnDataSource(name=bl.SOURCE, data={"t": [0.0, 1.0]}, tags=[3])
    slider = Slider(start=0, end=10, value=1.0, step=0.1, css_classes=[bl.SLIDER_CLASS])
    entry = Slider(start=0, end=10, value=1.0, css_classes=[bl.SLIDER_CLASS + "-entry"])
    doc.add_root(Column(entry, slider))
    doc.add_root(ColumnDataSource(name="other"))
    doc.add_root(src)
    return doc, src, slider


def test_finds_the_slider_and_the_source_in_a_pulled_document():
    doc, src, slider = a_document()
    reply = Protocol().create("PULL-DOC-REPLY", "req", doc)
    ids = bl.find_models(decode([reply.header_json, reply.metadata_json,
                                 reply.content_json]).content["doc"])
    assert ids == {"slider": slider.id, "source": src.id, "generation": 3, "value": 1.0}


def test_a_document_without_the_slider_is_an_error():
    with pytest.raises(RuntimeError, match="slider"):
        bl.find_models({"roots": [{"type": "object", "name": "ColumnDataSource", "id": "p1",
                                   "attributes": {"name": bl.SOURCE}}]})


def test_the_step_and_document_ready_apply_to_a_document():
    doc, _, slider = a_document()
    events = []
    doc.on_event("document_ready", lambda e: events.append(e))
    for parts in (bl.set_value(slider.id, 2.5, "m1"), bl.document_ready("m2")):
        msg = decode(parts)
        assert msg.msgtype == "PATCH-DOC"
        msg.apply_to_document(doc)
    assert slider.value == 2.5 and slider.value_throttled == 2.5
    assert len(events) == 1


def test_recognises_new_data_of_the_source_only():
    doc, src, slider = a_document()
    seen = []
    doc.on_change(lambda e: seen.append(e))
    src.data = {"t": [0.0, 2.0]}
    src.tags = [4]
    slider.value = 3.0
    msg = Protocol().create("PATCH-DOC", seen)
    content = decode([msg.header_json, msg.metadata_json, msg.content_json]).content
    assert bl.new_data(content, src.id) == (True, 4)
    assert bl.new_data(content, "p-other") == (False, None)
    only_value = Protocol().create("PATCH-DOC", seen[-1:])
    assert bl.new_data(only_value.content, src.id) == (False, None)


def test_percentiles_and_the_websocket_address():
    assert bl.pct([], 0.5) is None
    assert bl.pct([3, 1, 2], 0.5) == 2 and bl.pct(list(range(101)), 0.95) == 95
    assert bl.ws_url("http://h:8080/dashboard") == "ws://h:8080/dashboard/ws"
    assert bl.ws_url("https://h/app/dashboard/") == "wss://h/app/dashboard/ws"
