"""What every script that drives the dashboard in Debian's chromium shares: the
launch flags, a free port, waiting for the server, the server's memory. Used by the browser tests
(tests/ui/conftest.py), the dashboard benchmark and the screenshot script."""

from __future__ import annotations

import socket
import subprocess
import time
import urllib.request

# headless, as root, on a machine whose network is closed: without the
# background-networking flags chromium keeps trying (and failing) to reach Google
CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update",
                 "--disable-sync"]


def rss_mb(pid: int) -> float:
    """Resident memory of process ``pid`` [MB] (Linux)."""
    for line in open(f"/proc/{pid}/status"):
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    raise RuntimeError(f"no VmRSS for process {pid}")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_http(url: str, timeout: float = 60.0) -> None:
    """Until ``url`` answers; a first request builds a session, so each try is patient."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        try:
            urllib.request.urlopen(url, timeout=15)
            return
        except OSError:
            time.sleep(0.1)
    raise RuntimeError(f"{url} did not answer within {timeout} s")


def stop_server(proc: subprocess.Popen, timeout: float = 10.0) -> None:
    """Stop a server started with subprocess: SIGTERM, then SIGKILL if it lingers."""
    proc.terminate()
    try:
        proc.wait(timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
