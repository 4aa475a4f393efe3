// Loaded after BokehJS, before any document is rendered (app/mends/paint.py lists it:
// Panel serves it from the installed package and puts it in every page).
//
// BokehJS 3.9 reads every visual property (line colour, fill, text colour...) of
// every glyph, axis and annotation first from the CSS cascade (`--bk-line-color`
// and so on, getComputedStyle) and only then from the model: bokeh/bokeh#15286.
// Each such read after a DOM change forces the browser to recompute the page's
// styles, and this page changes its DOM between the paints of its eight plots:
// measured, a fifth of the browser's main-thread time per slider step. The
// dashboard defines no `--bk-*` variable (nor do Panel's or Bokeh's stylesheets),
// so the lookup always falls through to the model: it is skipped here.
(() => {
  const Bokeh = window.Bokeh;
  if (Bokeh == null || typeof Bokeh.require !== "function") {
    return;
  }
  let visual;
  try {
    visual = Bokeh.require("core/visuals/visual");
  } catch (e) {
    return; // another BokehJS layout: leave it as it is
  }
  const proto = visual && visual.VisualProperties && visual.VisualProperties.prototype;
  if (proto == null || typeof proto._get_css_value !== "function") {
    return;
  }
  proto._get_css_value = function () {
    return "";
  };
  window.__fdCssVisualsOff = true; // for the tests
})();
