"""The one serve command line, used by the Docker image and the browser tests.

    python app/serve.py            ->  panel serve app/app.py --address ... --port ...

Environment: FLANGEDYN_ALLOWED_ORIGIN (default ``localhost:5006``; a comma-separated
list of host[:port] allowed to open the websocket, never ``*``), FLANGEDYN_ADDRESS
(default ``0.0.0.0``), FLANGEDYN_PORT (default 5006).
"""

from __future__ import annotations

import os
import pathlib
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent


def command() -> list[str]:
    origins = os.environ.get("FLANGEDYN_ALLOWED_ORIGIN", "localhost:5006")
    origin_list = [o.strip() for o in origins.split(",") if o.strip()]
    if not origin_list or any(o == "*" or "*" in o for o in origin_list):
        sys.exit("FLANGEDYN_ALLOWED_ORIGIN must list host[:port] origins; '*' is refused")
    port = os.environ.get("FLANGEDYN_PORT", "5006")
    address = os.environ.get("FLANGEDYN_ADDRESS", "0.0.0.0")
    cmd = [sys.executable, "-m", "panel", "serve", str(ROOT / "app" / "app.py"),
           "--address", address, "--port", port, "--liveness", "--num-procs", "1",
           # closed sessions are cleaned up within seconds
           "--check-unused-sessions", "2000", "--unused-session-lifetime", "2000"]
    for o in origin_list:
        cmd.append(f"--allow-websocket-origin={o}")
    return cmd


if __name__ == "__main__":
    cmd = command()
    os.execv(cmd[0], cmd)  # the server becomes this process: it gets SIGTERM directly
