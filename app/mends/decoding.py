"""Bounded decoding: no incoming message can make the server allocate more than
`MAX_DECODED_BYTES` for it.

What it changes (bokeh 3.9.2, verified; panel 1.9.6):

- ``bokeh.core.serialization.Deserializer._decode_bytes``: a ``bytes`` value given
  as a base64 string is gzip-decompressed with ``gzip.decompress`` and no limit, so a
  22 KB message decoded to 16 MB, an 87 KB one to 64 MB and a 1.36 MB one drove a
  server past 17 GB. Here it is decompressed in steps that stop, with a
  ``DeserializationError``, once the message's values together pass the bound.
- ``bokeh.protocol.message.Message.assemble_buffer``: a message header may promise any
  number of binary buffers, and each frame may be as large as the websocket's frame
  limit, so one message held 300 MB (1e6 buffers promised, 100 frames of 3 MB) until
  the connection closed. Here a message may carry at most `MAX_BUFFERS` buffers of at
  most `MAX_DECODED_BYTES` in all; past that, a ``ValidationError``.

Why: a visitor (or anything that reaches the websocket) could make the server
allocate without bound with a few kilobytes sent, and so stop every other session.

Either closes that connection with one log line (the buffers' through Bokeh's
``_protocol_error``, the values' through app/mends/refusals.py); the other sessions
are not touched. The measurements are in
docs/deployment.md ("A hostile visitor"). Upstream: docs/upstream/bokeh-bounded-decoding.md
(a security report: Bokeh asks for those to be sent privately).
"""

from __future__ import annotations

import base64
import zlib

#: the most a message may decode to, its binary buffers included [bytes]: four
#: times the largest websocket message the server takes (app/serve.py)
MAX_DECODED_BYTES = 16 * 1024 * 1024
#: the most binary buffers a message may carry (a page sends a handful at most)
MAX_BUFFERS = 256
_ORIGINAL = {}


def over_limit_error():
    """The error a value over the bound raises: a ``DeserializationError`` (which
    Bokeh's handlers take for an invalid message) that the server's refusals close
    the connection for (app/mends/refusals.py)."""
    from bokeh.core.serialization import DeserializationError

    if "error" not in _ERROR:
        _ERROR["error"] = type("OverLimit", (DeserializationError,), {
            "__doc__": "a value of a message decodes to more than the bound"})
    return _ERROR["error"]


_ERROR = {}


def bounded_gunzip(data: bytes, limit: int) -> bytes:
    """``gzip.decompress(data)`` (every member), refused once the output passes ``limit``."""
    out, size = [], 0
    while data:
        d = zlib.decompressobj(16 + zlib.MAX_WBITS)
        chunk = d.decompress(data, limit - size + 1)
        size += len(chunk)
        if size > limit:
            raise ValueError(f"compressed bytes decode to more than {limit} bytes")
        if not d.eof:
            raise ValueError("compressed bytes are truncated")
        out.append(chunk)
        data = d.unused_data
    return b"".join(out)


def install() -> None:
    from bokeh.core.serialization import Deserializer
    from bokeh.protocol.exceptions import ValidationError as ProtocolValidationError
    from bokeh.protocol.message import Message

    if _ORIGINAL:
        return
    decode_bytes, assemble_buffer = Deserializer._decode_bytes, Message.assemble_buffer

    def _decode_bytes(self, obj):
        data = obj["data"]
        if not isinstance(data, str):
            return decode_bytes(self, obj)
        used = getattr(self, "_fd_decoded", 0)
        try:
            out = bounded_gunzip(base64.b64decode(data), MAX_DECODED_BYTES - used)
        except (ValueError, zlib.error) as e:
            raise over_limit_error()(f"refused a bytes value: {e}") from None
        self._fd_decoded = used + len(out)
        return out

    def _assemble_buffer(self, buf_header, buf_payload):
        promised = self.header.get("num_buffers", 0)
        if not isinstance(promised, int) or promised > MAX_BUFFERS:
            raise ProtocolValidationError(
                f"a message may carry at most {MAX_BUFFERS} buffers")
        held = getattr(self, "_fd_buffered", 0) + len(buf_payload)
        if held > MAX_DECODED_BYTES:
            raise ProtocolValidationError(
                f"a message's buffers may hold at most {MAX_DECODED_BYTES} bytes")
        self._fd_buffered = held
        return assemble_buffer(self, buf_header, buf_payload)

    _ORIGINAL.update(decode_bytes=decode_bytes, assemble_buffer=assemble_buffer)
    Deserializer._decode_bytes = _decode_bytes
    Message.assemble_buffer = _assemble_buffer


def uninstall() -> None:
    from bokeh.core.serialization import Deserializer
    from bokeh.protocol.message import Message

    if _ORIGINAL:
        Deserializer._decode_bytes = _ORIGINAL.pop("decode_bytes")
        Message.assemble_buffer = _ORIGINAL.pop("assemble_buffer")


def installed() -> bool:
    return bool(_ORIGINAL)
