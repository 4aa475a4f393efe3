"""The dashboard served as ``panel.serve`` serves it, in a process of its own that
answers ``GET /live?name=A&name=B`` with how many objects of each class are alive
in it, how many sessions it has and whether its next page is made ahead
(tests/ui/test_sessions.py). Test only: no installed server has the route.

Run: ``python tests/ui/counting_server.py PORT``
"""

from __future__ import annotations

import pathlib
import runpy
import sys

import panel as pn
from tornado.web import RequestHandler

from flangedyn_app.mends import pages_ahead
from flangedyn_app.serve import DASHBOARD  # the installed package's page

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))  # tests/
from helpers import objects_where  # noqa: E402

WARM = DASHBOARD.with_name("warm.py")


def live(names) -> dict:
    """How many objects of each class named are alive (tests/helpers.py:
    `objects_where` lists them while no other thread runs)."""
    counts = dict.fromkeys(names, 0)
    for o in objects_where(lambda o: type(o).__name__ in counts):
        counts[type(o).__name__] += 1
    return counts


class Live(RequestHandler):
    """{name: live objects of that class, ..., "_sessions": live sessions,
    "_spare_ready": the next visitor's page made ahead}"""

    def get(self):
        counts = live(self.get_arguments("name") + ["ServerSession"])
        counts["_sessions"] = counts.pop("ServerSession")  # Bokeh's, one a session
        counts["_spare_ready"] = bool(pages_ahead.SPARES) and all(
            build.done() and not build.cancelled() and build.exception() is None
            for _, _, build in pages_ahead.SPARES.values())
        self.write(counts)


if __name__ == "__main__":
    port = int(sys.argv[1])
    # the server's warm start, as `flangedyn serve` runs it (panel serve --setup):
    # kernels, the first document, every mend, the study workers' preload
    runpy.run_path(str(WARM), run_name="panel_setup_module")
    pn.serve({"dashboard": str(DASHBOARD)}, port=port, address="127.0.0.1", show=False,
             websocket_origin=[f"127.0.0.1:{port}"], extra_patterns=[(r"/live", Live)],
             check_unused_sessions_milliseconds=500,
             # a session unused for 15 s goes (at 0.5 s, a loaded machine lost pages
             # whose scripts took longer to connect)
             unused_session_lifetime_milliseconds=15000)
