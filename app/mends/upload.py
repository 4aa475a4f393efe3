"""Bounded upload: the one upload control of the dashboard (a measured response, a
load curve), refused while it streams past the size or row limit.

What it changes (panel 1.9.6, verified; bokeh 3.9.2), per class of ours: `Upload` (a
``pn.widgets.FileDropper``) overrides ``FileDropper._process_event``, the method that
takes each ``upload_event`` chunk (a dict of ``name``, ``chunk``, ``total_chunks``,
``data``), to count the bytes and line ends of each file as its chunks come; past
`flangedyn.limits.MAX_BYTES` or `flangedyn.limits.MAX_ROWS` it drops what Panel
buffered of the file (``FileDropper._file_buffer``) and hands on nothing. The last
chunk of a file within the limits is processed by Panel, then the content is handed
to ``on_upload(name, data)``, never logged nor kept in the widget's ``value``.

Why: the browser refuses a file over the byte limit (FilePond's size check) and sends
the others in 1 MB chunks, well under the server's websocket message limit
(app/serve.py); a client that skips the browser's check is only stopped on the
server, and a million short rows fit in the byte limit and took the event loop 0.9 s
to parse before they were refused. Panel's FileDropper has a per-file size for the
browser, no bound on what the server buffers.

Upstream: docs/upstream/panel-filedropper-server-bound.md.
"""

from __future__ import annotations

import logging

import panel as pn
import param

from flangedyn.limits import MAX_BYTES, MAX_ROWS

log = logging.getLogger("flangedyn.app")
CHUNK_BYTES = 1_000_000
#: FilePond's drop label is one line (nowrap) that ran out of a narrow box
UPLOAD_CSS = (".filepond--drop-label, .filepond--drop-label label { white-space: normal; "
              "overflow-wrap: anywhere; max-width: 100%; text-align: center; } "
              ".filepond--root { max-width: 100%; }")


class Upload(pn.widgets.FileDropper):
    """A single CSV file, at most `MAX_BYTES`, handed to ``on_upload``."""

    on_upload = param.Callable(default=None, doc="on_upload(name, data: bytes | str)")
    on_refused = param.Callable(default=None, doc="on_refused(message): a refused upload")

    # not properties of the browser's model (Panel merges the classes' renames)
    _rename = {"on_upload": None, "on_refused": None}

    def __init__(self, **params):
        params.setdefault("accepted_filetypes", [".csv", "text/csv", "text/plain"])
        params.setdefault("max_file_size", f"{MAX_BYTES // 1000}KB")
        params.setdefault("chunk_size", CHUNK_BYTES)
        params.setdefault("multiple", False)
        params.setdefault("layout", "compact")
        params.setdefault("previews", [])
        # its words inside its box on a phone: the label wraps, the box keeps a width
        params.setdefault("min_width", 240)
        params.setdefault("stylesheets", [UPLOAD_CSS])
        super().__init__(**params)
        self._received = {}  # name -> bytes received so far
        self._lines = {}     # name -> line ends received so far

    def _process_event(self, event):
        data = event.data if isinstance(event.data, dict) else {}
        if event.event_name == "upload_event":
            name, chunk = data.get("name"), data.get("chunk")
            if chunk == 1:
                self._received[name] = 0
                self._lines[name] = 0
            elif name not in self._received:  # a chunk of no upload begun: ignored
                return
            part = data.get("data") or b""
            self._received[name] += len(part)
            self._lines[name] += part.count(b"\n" if isinstance(part, bytes) else "\n")
            refused = None
            if self._received[name] > MAX_BYTES:
                refused = f"the file is larger than {MAX_BYTES // 1_000_000} MB"
            elif self._lines[name] > MAX_ROWS + 1:  # the header line and MAX_ROWS rows
                refused = f"the file has more than {MAX_ROWS} rows"
            if refused is not None:
                self._received.pop(name, None)
                self._lines.pop(name, None)
                self._file_buffer.pop(name, None)
                log.warning("upload refused: %s", refused)
                if self.on_refused is not None:
                    self.on_refused(refused)
                return
            if chunk != data.get("total_chunks"):
                super()._process_event(event)
                return
            self._received.pop(name, None)
            self._lines.pop(name, None)
            super()._process_event(event)
            # handed on, not kept: the widget holds no upload once it is read
            content = self.value.pop(name, None)
            self.mime_type.pop(name, None)
            if content is not None and self.on_upload is not None:
                self.on_upload(name, content)
            return
        super()._process_event(event)
