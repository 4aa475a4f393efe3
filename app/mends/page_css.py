"""Page CSS rewritten only when needed: Panel's rewrite of a served page's stylesheet
addresses runs only when one of them would change.

What it changes (panel 1.9.6, verified; bokeh 3.9.2):
``panel.io.server.patch_model_css(root, dist_url)``, which Panel calls for every root
when it renders a session's HTML page, is wrapped: with the server's own static
route as target and no stylesheet of the document that it would change (a CDN
address, a local one without Panel's version suffix), it returns at once.

Why: the rewrite walks the document's whole model graph, on the event loop, for
every page, a good part of the page's build. With the addresses local from the
start (app/mends/local_styles.py) it has nothing to rewrite.

Upstream (with the measurement): docs/upstream/panel-page-css-walk.md.
"""

from __future__ import annotations

_ORIGINAL = {}


def install() -> None:
    import panel.io.server as server
    from bokeh.models import ImportedStyleSheet
    from panel.io.resources import CDN_DIST, JS_VERSION, LOCAL_DIST

    if _ORIGINAL:
        return
    original = server.patch_model_css
    suffix = f"?v={JS_VERSION}"

    def unchanged(url) -> bool:
        url = str(url)
        return not url.startswith(CDN_DIST) and (
            not url.startswith(LOCAL_DIST) or url.endswith(suffix))

    def patch_model_css(root, dist_url):
        doc = root.document
        if doc is not None and dist_url == LOCAL_DIST and all(
                unchanged(m.url) for m in doc.models if isinstance(m, ImportedStyleSheet)):
            return
        return original(root, dist_url)
    _ORIGINAL["patch_model_css"] = original
    server.patch_model_css = patch_model_css


def uninstall() -> None:
    import panel.io.server as server

    if _ORIGINAL:
        server.patch_model_css = _ORIGINAL.pop("patch_model_css")


def installed() -> bool:
    return bool(_ORIGINAL)
