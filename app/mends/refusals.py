"""Quiet refusals: a message the server refuses costs it one short log line, the
visitor gets no server traceback, a session that keeps sending invalid messages is
closed, and a connection asks for the whole document at most `MAX_PULLS` times, one
at a time.

What it changes (bokeh 3.9.2, verified; panel 1.9.6):

- ``bokeh.server.protocol_handler.ProtocolHandler.handle``, which dispatches every
  message of every connection to its handler. When the handler raised, Bokeh logged
  the message (its whole content, ``repr`` of the decoded values) and the
  exception with its traceback, and replied an ERROR whose text carries that
  traceback (``protocol.messages.error.create`` reads ``sys.exc_info()``): 500 patches
  with a string for a slider's value wrote 1.5 MB of log in a second, one 87 KB
  message with a large decoded value 604 MB, and every reply showed the server's
  file paths. Here the same dispatch, but a refused message is logged as one line of
  at most `MAX_LINE` characters (the message type, the session, the exception's
  type; its traceback only when it is not a validation error: a bug of ours stays
  visible), the reply says only that the message was refused, and a connection
  that sends more than `MAX_INVALID` refused messages within a second is closed.
  A ``PULL-DOC-REQ`` (the whole document serialised: 0.25 s of CPU for this page)
  is refused while the connection's previous one is in flight and after its
  `MAX_PULLS`-th (a page asks once): 50 of them in a second cost 12.5 s of CPU.
- A ``logging.Filter`` on Bokeh's websocket and protocol loggers (public API) keeps
  their own lines short too: any argument longer than `MAX_ARG` characters (a
  fragment, a header) is logged as its length.

Why: a visitor sending invalid messages could fill the server's disk with its log,
read the server's file paths in the replies and keep its CPU busy serialising the
document. The measurements are in docs/deployment.md ("A hostile visitor"). Upstream:
docs/upstream/bokeh-quiet-refusals.md.
"""

from __future__ import annotations

import collections
import logging
import time
import weakref

from . import decoding

log = logging.getLogger("flangedyn.server")
#: the longest log line a refused message writes [characters]
MAX_LINE = 300
#: a longer argument of a Bokeh log line is logged as its length [characters]
MAX_ARG = 120
#: refused messages a connection may send within a second before it is closed
MAX_INVALID = 5
#: PULL-DOC-REQ messages a connection may send (one at a time)
MAX_PULLS = 3
#: exceptions that say the message was invalid: logged without a traceback
VALIDATION = (ValueError,)
#: Bokeh's loggers whose lines may carry what a visitor sent
LOGGERS = ("bokeh.server.views.ws", "bokeh.server.protocol_handler", "bokeh.server.session",
           "bokeh.server.connection")
_ORIGINAL = {}


class ShortArguments(logging.Filter):
    """A record's long arguments become their length; its message at most MAX_LINE."""

    def filter(self, record: logging.LogRecord) -> bool:
        if record.args:
            args = record.args if isinstance(record.args, tuple) else (record.args,)
            record.args = tuple(_short(a) for a in args)
        if isinstance(record.msg, str) and len(record.msg) > MAX_LINE:
            record.msg = record.msg[:MAX_LINE] + "…"
        return True


def _short(arg):
    """``arg`` itself when it is short; else what stands for it (its length, type)."""
    if isinstance(arg, (str, bytes, bytearray)):
        return arg if len(arg) <= MAX_ARG else f"<{type(arg).__name__} of {len(arg)}>"
    if isinstance(arg, (int, float, type(None))):
        return arg
    if isinstance(arg, BaseException):
        return arg if len(str(arg)) <= MAX_ARG else (
            f"{type(arg).__name__}: {str(arg)[:MAX_ARG]}…")
    if _is_message(arg):
        return f"<{arg.msgtype} message>"
    return arg if len(repr(arg)) <= MAX_ARG else f"<{type(arg).__name__}>"


def _is_message(obj) -> bool:
    return hasattr(obj, "msgtype") and hasattr(obj, "header")


class _Conduct:
    """What one connection has done: its refused messages' instants, its pulls."""

    def __init__(self):
        self.refused = collections.deque(maxlen=MAX_INVALID + 1)
        self.pulls = 0
        self.pulling = False
        self.closing = False  # closed by us: what it still sends is dropped unread


def install() -> None:
    from bokeh.protocol.exceptions import ProtocolError
    from bokeh.server.protocol_handler import ProtocolHandler

    if _ORIGINAL:
        return
    conduct = weakref.WeakKeyDictionary()  # connection -> _Conduct

    async def handle(self, message, connection):
        handler = self._handlers.get(message.msgtype)
        if handler is None:
            raise ProtocolError(f"{message.msgtype!r} messages are not expected on server")
        seen = conduct.setdefault(connection, _Conduct())
        if seen.closing:
            return None
        pull = message.msgtype == "PULL-DOC-REQ"
        failed = None
        if pull and (seen.pulling or seen.pulls >= MAX_PULLS):
            failed = ValueError("the document was asked for again")
        else:
            seen.pulls += pull
            seen.pulling = pull
            try:
                return await handler(message, connection)
            except Exception as e:  # the reply and the log are made outside this block
                failed = e
            finally:
                if pull:
                    seen.pulling = False
        return _refuse(seen, message, connection, failed)

    def _refuse(seen, message, connection, error):
        session = getattr(getattr(connection, "session", None), "id", "?")
        line = (f"refused a {message.msgtype} message of session {session}: "
                f"{type(error).__name__}")[:MAX_LINE]
        if isinstance(error, VALIDATION):
            log.warning(line)
        else:  # not the visitor's mistake: ours, with where it happened
            log.error(line, exc_info=(type(error), error, error.__traceback__))
        now = time.monotonic()
        seen.refused.append(now)
        why = None
        if isinstance(error, decoding.over_limit_error()):
            why = "a value over the decoding bound"
        elif len(seen.refused) > MAX_INVALID and now - seen.refused[0] < 1.0:
            why = f"more than {MAX_INVALID} refused messages in a second"
        if why is not None:
            seen.closing = True
            log.warning(f"closed session {session}'s connection: {why}")
            socket = getattr(connection, "_socket", None)
            if socket is not None:
                socket.close(1008, "refused")
        # created outside any except block: the reply carries no traceback
        return connection.protocol.create("ERROR", message.header["msgid"],
                                          "the server refused this message")

    short = ShortArguments()
    for name in LOGGERS:
        logging.getLogger(name).addFilter(short)
    _ORIGINAL.update(handle=ProtocolHandler.handle, filter=short)
    ProtocolHandler.handle = handle


def uninstall() -> None:
    from bokeh.server.protocol_handler import ProtocolHandler

    if _ORIGINAL:
        ProtocolHandler.handle = _ORIGINAL.pop("handle")
        short = _ORIGINAL.pop("filter")
        for name in LOGGERS:
            logging.getLogger(name).removeFilter(short)


def installed() -> bool:
    return bool(_ORIGINAL)
