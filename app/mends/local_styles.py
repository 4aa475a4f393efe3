"""Local stylesheets: every stylesheet of a served page loads from the server itself,
none from Panel's CDN.

What it changes (panel 1.9.6, verified; bokeh 3.9.2):

- ``panel.io.resources.patch_stylesheet`` (and the name ``panel.reactive`` imported
  it under; ``panel.theme.base`` looks it up on ``resources`` when it calls it) is
  wrapped: a rewrite to Panel's CDN, when the CDN is not in use, rewrites to the
  server's own static route instead.
- `point_at_the_server` (per document) sets ``doc._template_variables["dist_url"]``,
  the rewrite's target Panel otherwise sets only when it renders the session's HTML
  page, from the document's start on.

Why: Panel points its components' stylesheets at its CDN and rewrites them to the
server's route when it renders a session's page (holoviz/panel#7073). Models made
before that (a session made when its websocket connects, after the page's own
session expired) or outside it (a lazily built tab, a design's modifiers) kept the
CDN address, and where Panel does not know the document it "rewrites" a local
stylesheet to the CDN: offline, the page lost those styles.

Upstream: docs/upstream/panel-stylesheets-to-the-cdn.md.
"""

from __future__ import annotations

_ORIGINAL = {}


def install() -> None:
    import panel.io.resources as resources
    import panel.reactive as reactive

    if _ORIGINAL:
        return
    original = resources.patch_stylesheet

    def patch_stylesheet(stylesheet, dist_url):
        if dist_url == resources.CDN_DIST and not resources.use_cdn():
            dist_url = resources.get_dist_path(cdn=False)  # the server's own route
        return original(stylesheet, dist_url)
    _ORIGINAL.update(resources=original, reactive=reactive.patch_stylesheet)
    resources.patch_stylesheet = reactive.patch_stylesheet = patch_stylesheet


def uninstall() -> None:
    import panel.io.resources as resources
    import panel.reactive as reactive

    if _ORIGINAL:
        resources.patch_stylesheet = _ORIGINAL.pop("resources")
        reactive.patch_stylesheet = _ORIGINAL.pop("reactive")


def installed() -> bool:
    return bool(_ORIGINAL)


def local_dist_url(doc) -> str:
    """The address of Panel's own static files as ``doc``'s page sees it."""
    from panel.io.resources import LOCAL_DIST
    from panel.io.state import set_curdoc, state

    with set_curdoc(doc):
        rel = state.rel_path
    return f"{rel}/{LOCAL_DIST}" if rel else LOCAL_DIST


def point_at_the_server(doc, again: bool = False) -> None:
    """Give ``doc`` the target of Panel's stylesheet rewrite from its start on (its
    page's, as Panel would set it when rendering); ``again``: once more, when the
    page's address changed (a page made ahead, taken by its visitor)."""
    if again:
        doc._template_variables["dist_url"] = local_dist_url(doc)
    else:
        doc._template_variables.setdefault("dist_url", local_dist_url(doc))


def dist_url(doc):
    """The target of Panel's stylesheet rewrite that ``doc`` has, or None."""
    return doc._template_variables.get("dist_url")
