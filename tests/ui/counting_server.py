"""The dashboard served as ``panel.serve`` serves it, in a process of its own that
answers ``GET /live?name=A&name=B`` with how many objects of each class are alive
in it (tests/ui/test_sessions.py). Test only: no installed server has the route.

Run: ``python tests/ui/counting_server.py PORT``
"""

from __future__ import annotations

import gc
import sys

import panel as pn
from tornado.web import RequestHandler

from flangedyn_app.serve import DASHBOARD  # the installed package's page


class Live(RequestHandler):
    def get(self):
        names = self.get_arguments("name")
        gc.collect()
        counts = dict.fromkeys(names, 0)
        for o in gc.get_objects():
            n = type(o).__name__
            if n in counts:
                counts[n] += 1
        self.write(counts)


if __name__ == "__main__":
    port = int(sys.argv[1])
    pn.serve({"dashboard": str(DASHBOARD)}, port=port, address="127.0.0.1", show=False,
             websocket_origin=[f"127.0.0.1:{port}"], extra_patterns=[(r"/live", Live)],
             check_unused_sessions_milliseconds=500,
             # a session unused for 5 s goes (at 0.5 s, a loaded machine lost pages
             # whose scripts took longer to connect)
             unused_session_lifetime_milliseconds=5000)
