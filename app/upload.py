"""The one upload control of the dashboard (a measured response, a load curve).

Bounded before anything is parsed: the browser refuses a file over
`flangedyn.limits.MAX_BYTES` (FilePond's size check, with its own message in the
widget) and sends the others in 1 MB chunks, well under the server's websocket
message limit (app/serve.py); the server drops an upload whose chunks add up to
more than the limit all the same (a client that skips the browser's check). The
content is handed to ``on_upload(name, data)``, never logged.
"""

from __future__ import annotations

import logging

import panel as pn
import param

from flangedyn.limits import MAX_BYTES

log = logging.getLogger("flangedyn.app")
CHUNK_BYTES = 1_000_000


class Upload(pn.widgets.FileDropper):
    """A single CSV file, at most `MAX_BYTES`, handed to ``on_upload``."""

    on_upload = param.Callable(default=None, doc="on_upload(name, data: bytes | str)")
    on_refused = param.Callable(default=None, doc="on_refused(message): a refused upload")

    _rename = {**pn.widgets.FileDropper._rename, "on_upload": None, "on_refused": None}

    def __init__(self, **params):
        params.setdefault("accepted_filetypes", [".csv", "text/csv", "text/plain"])
        params.setdefault("max_file_size", f"{MAX_BYTES // 1000}KB")
        params.setdefault("chunk_size", CHUNK_BYTES)
        params.setdefault("multiple", False)
        params.setdefault("layout", "compact")
        params.setdefault("previews", [])
        super().__init__(**params)
        self._received = {}  # name -> bytes received so far

    def _process_event(self, event):
        data = event.data if isinstance(event.data, dict) else {}
        if event.event_name == "upload_event":
            name, chunk = data.get("name"), data.get("chunk")
            if chunk == 1:
                self._received[name] = 0
            elif name not in self._received:  # a chunk of no upload begun: ignored
                return
            self._received[name] += len(data.get("data") or b"")
            if self._received[name] > MAX_BYTES:
                self._received.pop(name, None)
                self._file_buffer.pop(name, None)
                log.warning("upload refused: over %d bytes", MAX_BYTES)
                if self.on_refused is not None:
                    self.on_refused(f"the file is larger than {MAX_BYTES // 1_000_000} MB")
                return
            if chunk != data.get("total_chunks"):
                super()._process_event(event)
                return
            self._received.pop(name, None)
            super()._process_event(event)
            # handed on, not kept: the widget holds no upload once it is read
            content = self.value.pop(name, None)
            self.mime_type.pop(name, None)
            if content is not None and self.on_upload is not None:
                self.on_upload(name, content)
            return
        super()._process_event(event)
