"""What the command lines check of a file they will write, before the work."""

from __future__ import annotations

import os


def check_writable(path) -> None:
    """ValueError now, not after a long run or fit, when ``path`` cannot be written
    (a file that was not there is not left behind)."""
    existed = os.path.exists(path)
    try:
        with open(path, "a"):
            pass
    except OSError as e:
        raise ValueError(f"--out: cannot write {path}: {e.strerror}") from None
    if not existed:
        os.remove(path)
