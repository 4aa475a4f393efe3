// The Response tab's player (app/player.py): plays the computed motion in the
// browser, in slow motion.
//
// Each frame is drawn here, from the data the server has already sent (the response
// source, the energy source, the zone intervals, the mechanism's proportions): the
// cursor line of every time plot, the dot on both planes, the mechanism and the
// energy bars. Nothing goes back to the server per frame: every model is changed
// with {sync: false}, and what moves is drawn on the plots' overlay layer, so that
// a frame repaints no curve. Only a press of a control (play, speed, loop) is sent.

const ZONE_ROWS = ["I", "II", "III", "IV"]

function col(src, name) {
  const d = src.data
  return d instanceof Map ? d.get(name) : d[name]
}

function first(src, name) {
  const c = col(src, name)
  return c == null ? undefined : c[0]
}

function put(src, obj) {
  // a new data object, never sent (sync: false); check_eq off: always repaint
  const data = src.data instanceof Map ? new Map(Object.entries(obj)) : obj
  src.setv({data}, {sync: false, check_eq: false})
}

// the largest i with ts[i] <= t (0 <= i <= n - 2) and the weight of ts[i + 1]
function locate(ts, t) {
  const n = ts.length
  if (n < 2 || t <= ts[0]) return [0, 0]
  if (t >= ts[n - 1]) return [Math.max(0, n - 2), n < 2 ? 0 : 1]
  let lo = 0, hi = n - 1
  while (hi - lo > 1) {
    const mid = (lo + hi) >> 1
    if (ts[mid] <= t) lo = mid; else hi = mid
  }
  const w = (t - ts[lo]) / (ts[lo + 1] - ts[lo])
  return [lo, Number.isFinite(w) ? w : 0]
}

function lerp(a, i, w) {
  if (a == null || a.length === 0) return NaN
  const j = Math.min(i + 1, a.length - 1)
  return a[i] + (a[j] - a[i]) * w
}

// ---- the mechanism's geometry (the same as app/mechanism.py) ------------------
function rotate(x, y, phi) {
  const c = Math.cos(phi), s = Math.sin(phi)
  return [c * x - s * y, s * x + c * y]
}

function bodyOutline(u, th, L, f, g) {
  const oy = g.rest * L + f * u, phi = f * th
  const hw = g.half_w * L, hh = g.body_h * L / 2
  const xs = [], ys = []
  for (const [x, y] of [[-hw, -hh], [hw, -hh], [hw, hh], [-hw, hh]]) {
    const [rx, ry] = rotate(x, y, phi)
    xs.push(rx); ys.push(oy + ry)
  }
  return [xs, ys]
}

function springEnds(u, th, L, f, g) {
  const oy = g.rest * L + f * u, phi = f * th
  return [1, -1].map((side) => {
    const [x, y] = rotate(side * L, 0, phi)
    return [[side * L, 0], [x, oy + y]]
  })
}

function zigzag([x0, y0], [x1, y1], L, g) {
  const dx = x1 - x0, dy = y1 - y0
  const length = Math.hypot(dx, dy) || 1e-12
  const ex = dx / length, ey = dy / length, nx = -ey, ny = ex
  const a = Math.min(g.lead * L, 0.3 * length)
  const b = Math.max(a, length - g.body_h * L / 2)
  const n = 2 * g.coils
  const xs = [x0, x0 + a * ex], ys = [y0, y0 + a * ey]
  for (let k = 0; k < n; k++) {
    const s = a + (b - a) * (k + 0.5) / n
    const w = g.coil_w * L * (k % 2 === 0 ? 1 : -1)
    xs.push(x0 + s * ex + w * nx); ys.push(y0 + s * ey + w * ny)
  }
  xs.push(x0 + b * ex, x1); ys.push(y0 + b * ey, y1)
  return [xs, ys]
}

function fmtLength(m) {
  const mm = m * 1e3
  const s = Math.abs(mm) >= 100 ? mm.toFixed(0) : Math.abs(mm) >= 1 ? mm.toFixed(2) : mm.toPrecision(3)
  // the sign says tension (+) or compression (−), as on the plots' axes; at rest, none
  if (Number(s) === 0) return s.replace("-", "") + " mm"
  return (mm >= 0 ? "+" : "\u2212") + s.replace("-", "") + " mm"
}

// ---- the models the player drives, looked up by name ----------------------------
function lookup(doc) {
  const by = (n) => doc.get_model_by_name(n)
  const spans = []  // {span, plot}: each cursor line and the plot it is in
  for (const m of doc.all_models) {
    if (m.type === "Figure") {
      for (const r of m.center) {
        if (r.type === "Span" && typeof r.name === "string" && r.name.startsWith("fd-cursor-")) {
          spans.push({span: r, plot: m})
        }
      }
    }
  }
  return {
    time: by("fd-src-time"), zones: by("fd-src-zones"), energy: by("fd-src-energy"),
    info: by("fd-src-mech-info"), zoneTable: by("fd-src-mech-zones"),
    body: by("fd-src-mech-body"), springs: by("fd-src-mech-springs"),
    text: by("fd-src-mech-text"), impact: by("fd-src-mech-impact"), spans,
    // each plane's dot and the columns it shows
    planes: [[by("fd-u-theta-fig"), by("fd-cursor-dot-u-theta"), "theta", "u"],
             [by("fd-delta-fig"), by("fd-cursor-dot-delta"), "delta1", "delta2"]],
    mechanism: by("fd-mechanism-fig"), barPlot: by("fd-energy-bars"),
    bars: ["T", "V1", "V2", "E"].map((c) => by(`fd-energy-bar-${c}`)),
  }
}

// each plot's view, found once (a search walks every view of the page) and again
// when the one found has left the page
const VIEWS = new WeakMap()
function viewOf(plot) {
  if (plot == null) return null
  let v = VIEWS.get(plot)
  if (v == null || v.el == null || !v.el.isConnected) {
    v = window.Bokeh.index.find_one_by_id(plot.id)
    if (v != null) VIEWS.set(plot, v)
  }
  return v
}

// How far (in pixels of the plot's frame) the values a -> b move along "x" or "y";
// Infinity when the plot is not on the page (nothing to save, draw it)
function pixels(plot, axis, a, b) {
  const v = viewOf(plot)
  if (v == null || v.frame == null) return Infinity
  const sc = axis === "x" ? v.frame.x_scale : v.frame.y_scale
  let most = 0
  for (let k = 0; k < a.length; k++) {
    most = Math.max(most, Math.abs(sc.compute(a[k]) - sc.compute(b[k])))
  }
  return Number.isFinite(most) ? most : Infinity
}

// a change smaller than this is not drawn (at 1/50 speed the cursor moves a third of
// a pixel a frame: most frames would repaint every plot for nothing)
const MIN_PX = 0.5
const UI_MS = 66  // the readout and the time bar: at most 15 updates a second
const BARS_MS = 50  // the energy bars: at most 20 (each repaint of a plot measures its axes)

const SPEED_LABELS = {0.01: "1/100", 0.02: "1/50", 0.05: "1/20", 0.1: "1/10", 0.2: "1/5",
                      0.5: "1/2", 1: "1 (real time)"}

export function render({model, el, view}) {
  const doc = view.model.document
  const self = view.model  // persists while the component does: the instant shown
  if (self._fd_t == null) self._fd_t = 0
  let M = lookup(doc)
  let raf = null, last = null, frames = 0, restart = false
  let drawn = {}, lastUi = -Infinity  // what is on the page now
  let redrawn = 0  // frames in which something moved by half a pixel or more

  const bar = document.createElement("div")
  bar.className = "fd-player-bar"
  const play = document.createElement("button")
  play.className = "fd-play"
  play.type = "button"
  const readout = document.createElement("span")
  readout.className = "fd-time-readout"
  const scrub = document.createElement("input")
  scrub.type = "range"
  scrub.className = "fd-time-cursor"
  scrub.setAttribute("aria-label", "time shown [s]")
  const speedLabel = document.createElement("label")
  speedLabel.className = "fd-speed-label"
  speedLabel.textContent = "speed "
  const speed = document.createElement("select")
  speed.className = "fd-speed"
  speed.setAttribute("aria-label", "speed, as a fraction of real time")
  for (const v of model.speeds) {
    const o = document.createElement("option")
    o.value = String(v)
    o.textContent = (SPEED_LABELS[v] || String(v)) + (v === 1 ? "" : " of real time")
    speed.append(o)
  }
  speedLabel.append(speed)
  const loopLabel = document.createElement("label")
  loopLabel.className = "fd-loop-label"
  const loop = document.createElement("input")
  loop.type = "checkbox"
  loop.className = "fd-loop"
  loopLabel.append(loop, " loop")
  bar.append(play, readout, scrub, speedLabel, loopLabel)

  function range() {
    const ts = M.time ? col(M.time, "t") : null
    if (!ts || ts.length === 0) return [0, 0]
    return [ts[0], ts[ts.length - 1]]
  }

  function fresh() {
    // the models change when the tab is rebuilt: look them up again
    if (!M.time || M.time.document == null || M.spans.some((s) => s.span.document == null)) {
      M = lookup(doc)
    }
  }

  function syncControls() {
    play.textContent = model.playing ? "\u275a\u275a Pause" : "\u25b6 Play"
    play.setAttribute("aria-pressed", model.playing ? "true" : "false")
    speed.value = String(model.speed)
    loop.checked = model.loop
  }

  function setScrubRange() {
    const [t0, t1] = range()
    const ts = M.time ? col(M.time, "t") : null
    scrub.min = String(t0)
    scrub.max = String(t1)
    // one arrow-key press: one output instant (frame by frame)
    scrub.step = ts && ts.length > 1 ? String((t1 - t0) / (ts.length - 1)) : "any"
  }

  // draw the instant self._fd_t; with force, everything (else only what moved by
  // half a pixel or more since it was last drawn)
  function draw(force = true) {
    fresh()
    if (!M.time) return
    const ts = col(M.time, "t")
    if (!ts || ts.length === 0) return
    const [t0, t1] = range()
    const t = Math.min(Math.max(self._fd_t, t0), t1)
    self._fd_t = t
    if (force) drawn = {}
    const before = {...drawn, spans: new Map(drawn.spans || []), dots: new Map(drawn.dots || [])}
    const [i, w] = locate(ts, t)
    const at = (c) => lerp(col(M.time, c), i, w)
    const now = {t, u: at("u"), theta: at("theta"), delta1: at("delta1"), delta2: at("delta2")}
    drawn.dots ||= new Map()
    for (const [plot, dot, x, y] of M.planes) {
      if (dot == null) continue
      const was = drawn.dots.get(dot)
      if (was == null || pixels(plot, "x", [was[0]], [now[x]]) >= MIN_PX ||
          pixels(plot, "y", [was[1]], [now[y]]) >= MIN_PX) {
        dot.setv({x: now[x], y: now[y]}, {sync: false})
        drawn.dots.set(dot, [now[x], now[y]])
      }
    }
    drawn.spans ||= new Map()
    for (const {span, plot} of M.spans) {
      const was = drawn.spans.get(span)
      if (was == null || pixels(plot, "x", [was], [t]) >= MIN_PX) {
        span.setv({location: t}, {sync: false})
        drawn.spans.set(span, t)
      }
    }
    if (force || !model.playing || performance.now() - (drawn.barsAt || -Infinity) >= BARS_MS) {
      drawEnergy(t)
    }
    drawMechanism(t, now.u, now.theta, now.delta1, now.delta2, t0, t1)
    const clock = performance.now()
    if (force || !model.playing || clock - lastUi >= UI_MS) {
      scrub.value = String(t)
      readout.textContent = `t = ${t.toFixed(4)} s of ${t1.toFixed(3)} s`
      lastUi = clock
    }
    frames += 1
    if (drawn.bars !== before.bars || drawn.body !== before.body ||
        M.planes.some(([, dot]) => drawn.dots.get(dot) !== before.dots.get(dot)) ||
        M.spans.some(({span}) => drawn.spans.get(span) !== before.spans.get(span))) redrawn += 1
  }

  function drawEnergy(t) {
    if (!M.energy || M.bars.every((b) => b == null)) return
    const ts = col(M.energy, "t")
    if (!ts || ts.length === 0) return
    const [i, w] = locate(ts, t)
    const top = ["T", "V1", "V2", "E"].map((c) => lerp(col(M.energy, c), i, w))
    if (drawn.bars != null && pixels(M.barPlot, "y", drawn.bars, top) < MIN_PX) return
    M.bars.forEach((box, k) => { if (box != null) box.setv({top: top[k]}, {sync: false}) })
    drawn.bars = top
    drawn.barsAt = performance.now()
  }

  function zoneAt(t) {
    if (!M.zones) return null
    const left = col(M.zones, "left"), zone = col(M.zones, "zone")
    if (!left || left.length === 0) return null
    // the last interval starting at or before t (a binary search: a chaotic run has
    // thousands of switches)
    let lo = 0, hi = left.length
    while (hi - lo > 1) {
      const mid = (lo + hi) >> 1
      if (left[mid] <= t) lo = mid; else hi = mid
    }
    return zone[lo]
  }

  function drawMechanism(t, u, th, d1, d2, t0, t1) {
    if (!M.info || !M.body || !M.springs) return
    const g = {}
    for (const k of ["rest", "half_w", "body_h", "coils", "coil_w", "lead"]) g[k] = first(M.info, k)
    const L = first(M.info, "L"), f = first(M.info, "factor")
    if (!(L > 0) || !(f > 0)) return
    const [bx, by] = bodyOutline(u, th, L, f, g)
    const name = zoneAt(t)
    const showing = t <= t0 + 0.02 * (t1 - t0)
    const was = drawn.body
    if (was != null && was.name === name && was.showing === showing &&
        pixels(M.mechanism, "x", was.x, bx) < MIN_PX &&
        pixels(M.mechanism, "y", was.y, by) < MIN_PX) return
    drawn.body = {x: bx, y: by, name, showing, t}
    put(M.body, {x: bx, y: by})
    const row = M.zoneTable ? Array.from(col(M.zoneTable, "zone")).indexOf(name) : -1
    const tension = row >= 0
      ? [col(M.zoneTable, "s1")[row], col(M.zoneTable, "s2")[row]]
      : [d1 >= 0, d2 >= 0]
    const colors = tension.map((x) => x ? first(M.info, "tension") : first(M.info, "compression"))
    const ends = springEnds(u, th, L, f, g)
    const lines = ends.map(([a, b]) => zigzag(a, b, L, g))
    put(M.springs, {xs: lines.map((l) => l[0]), ys: lines.map((l) => l[1]), color: colors})
    const zcolor = row >= 0 ? col(M.zoneTable, "color")[row] : "#333333"
    const text = {
      x: [0, L, -L], y: [(g.rest + 0.8) * L, -0.2 * L, -0.2 * L],
      text: [name ? `zone ${name}` : "", `δ1 ${fmtLength(d1)}`, `δ2 ${fmtLength(d2)}`],
      color: ["#222222", colors[0], colors[1]], bg: [zcolor, "#ffffff", "#ffffff"],
      align: ["center", "center", "center"],
    }
    // the impact: arrows of the body ends' initial velocity, at the start only
    const impact = {x0: [], y0: [], x1: [], y1: []}
    const v1 = first(M.info, "v1"), v2 = first(M.info, "v2")
    if (showing && (v1 || v2)) {
      const ud = (v1 + v2) / 2, thd = (v1 - v2) / (2 * L)
      const ends = [1, -1].map((s) => ud + s * g.half_w * L * thd)
      const big = Math.max(...ends.map(Math.abs)) || 1
      const oy = g.rest * L + f * u
      ends.forEach((v, k) => {
        if (Math.abs(v) < 1e-9 * big) return
        const x = (k === 0 ? 1 : -1) * (g.half_w - 0.08) * L
        const [rx, ry] = rotate(x, 0, f * th)
        impact.x0.push(rx); impact.y0.push(oy + ry)
        impact.x1.push(rx); impact.y1.push(oy + ry + 0.5 * L * v / big)
      })
      text.x.push(0); text.y.push((g.rest + 0.55) * L); text.text.push(first(M.info, "impact"))
      text.color.push("#222222"); text.bg.push("#ffffff"); text.align.push("center")
    }
    put(M.text, text)
    if (M.impact) put(M.impact, impact)
  }

  function tick(now) {
    raf = requestAnimationFrame(tick)
    const [t0, t1] = range()
    if (last != null) {
      let t = self._fd_t + (now - last) / 1000 * model.speed
      if (t > t1) {
        if (model.loop && t1 > t0) {
          t = t0 + ((t - t0) % (t1 - t0))
        } else {
          t = t1
          self._fd_t = t
          draw()
          model.playing = false
          return
        }
      }
      self._fd_t = t
    }
    last = now
    draw(false)
  }

  function start() {
    if (raf != null) return
    const [t0, t1] = range()
    if (self._fd_t >= t1) self._fd_t = t0  // at the end: play again from the start
    last = null
    raf = requestAnimationFrame(tick)
  }

  function stop() {
    if (raf != null) cancelAnimationFrame(raf)
    raf = null
    last = null
  }

  function follow() {
    syncControls()
    if (model.playing) start(); else { stop(); draw() }
  }

  play.addEventListener("click", () => { model.playing = !model.playing })
  speed.addEventListener("change", () => { model.speed = Number(speed.value) })
  loop.addEventListener("change", () => { model.loop = loop.checked })
  scrub.addEventListener("input", () => {
    self._fd_t = Number(scrub.value)
    last = null
    draw()
  })
  model.on("playing", follow)
  model.on("speed", syncControls)
  model.on("loop", syncControls)

  // a click in the u–θ plane (app/dashboard.py) asks to play the new motion from its start
  // (only the next response within a few seconds: a click the server refused asks nothing)
  const onRestart = () => { restart = performance.now() }
  document.addEventListener("fd-restart", onRestart)

  function dataChanged() {
    // a new response: the instant stays (clamped), unless a click asked to restart
    fresh()
    setScrubRange()
    if (restart && performance.now() - restart < 5000) {
      restart = false
      self._fd_t = range()[0]
      if (!model.playing) model.playing = true
    }
    draw()
  }
  const watched = []
  function watch() {
    for (const name of ["time", "info", "energy", "zones"]) {
      const m = M[name]
      if (m != null && !watched.includes(m)) {
        watched.push(m)
        view.connect(m.properties.data.change, () => requestAnimationFrame(dataChanged))
      }
    }
  }
  watch()

  // a small hook for the tests and the benchmark (reading the page, never driving it)
  window.fdPlayer = {
    get t() { return self._fd_t },
    // the instant the mechanism shows (it is redrawn only when it moves by half a pixel)
    get mechanismT() { return drawn.body ? drawn.body.t : null },
    get frames() { return frames },
    get redrawn() { return redrawn },
    get playing() { return model.playing },
  }

  model.on("remove", () => {
    stop()
    document.removeEventListener("fd-restart", onRestart)
  })
  model.on("after_render", () => {
    setScrubRange()
    follow()
  })
  setScrubRange()
  syncControls()
  return bar
}
