"""No Nagle: every websocket frame of a session is sent at once (TCP_NODELAY).

What it changes (tornado 6.6.2, bokeh 3.9.2, verified; panel 1.9.6):
``bokeh.server.views.ws.WSHandler.open``, called by Tornado once per websocket
connection, is wrapped to call Tornado's public ``WebSocketHandler.set_nodelay(True)``
first. Nothing else of the connection changes.

Why: Tornado leaves Nagle's algorithm on for websockets, and a Bokeh message is a
train of frames (each binary buffer after a small JSON header). With Nagle, a small
frame waits for the browser to acknowledge the data before it, and the browser
delays its acknowledgement: a slider step's last buffers came tens of milliseconds
after its first ones while both sides were idle. Bokeh offers no option for it.

Upstream (with the measurement): docs/upstream/bokeh-websocket-nodelay.md.
"""

from __future__ import annotations

_ORIGINAL = {}


def install() -> None:
    from bokeh.server.views.ws import WSHandler

    if _ORIGINAL:
        return
    opened = WSHandler.open

    def open(self):
        self.set_nodelay(True)
        return opened(self)
    _ORIGINAL["open"] = opened
    WSHandler.open = open


def uninstall() -> None:
    from bokeh.server.views.ws import WSHandler

    if _ORIGINAL:
        WSHandler.open = _ORIGINAL.pop("open")


def installed() -> bool:
    return bool(_ORIGINAL)
