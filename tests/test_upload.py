"""The upload control refuses a file as soon as it streams past the row limit (a
million short rows fit in the byte limit and used to be parsed whole, 0.9 s on the
event loop, before they were refused)."""

from __future__ import annotations

from types import SimpleNamespace

from flangedyn.limits import MAX_BYTES, MAX_ROWS
from flangedyn_app.mends.upload import CHUNK_BYTES, Upload


def chunks(text: bytes, size: int = CHUNK_BYTES):
    return [text[i:i + size] for i in range(0, len(text), size)]


def test_a_file_of_too_many_rows_is_refused_while_it_streams():
    rows = b"t,u\n" + b"0,1\n" * 1_000_000   # 4 MB: under the byte limit
    assert len(rows) < MAX_BYTES
    parts = chunks(rows)
    got, refused, seen = [], [], []
    up = Upload(on_upload=lambda n, d: got.append(n), on_refused=refused.append)
    for i, part in enumerate(parts, 1):
        up._process_event(SimpleNamespace(event_name="upload_event", data=dict(
            name="rows.csv", chunk=i, total_chunks=len(parts), data=part, type="text/csv")))
        seen.append(bool(refused))
    assert refused == [f"the file has more than {MAX_ROWS} rows"] and got == []
    # refused at the chunk that passed the limit, long before the last one
    first = seen.index(True) + 1
    assert first * CHUNK_BYTES // 4 > MAX_ROWS and first < len(parts) // 2, (first, len(parts))
    assert up._file_buffer == {} and up.value == {}


def test_a_file_at_the_row_limit_is_handed_on():
    rows = b"t,u\n" + b"0,1\n" * MAX_ROWS
    parts = chunks(rows)
    got, refused = [], []
    up = Upload(on_upload=lambda n, d: got.append((n, len(d))), on_refused=refused.append)
    for i, part in enumerate(parts, 1):
        up._process_event(SimpleNamespace(event_name="upload_event", data=dict(
            name="ok.csv", chunk=i, total_chunks=len(parts), data=part, type="text/csv")))
    assert refused == [] and got == [("ok.csv", len(rows))]
