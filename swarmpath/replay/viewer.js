// swarmpath replay viewer: the map (axes, metre scale, zoom and pan), the paths, the team at
// the slider's time with its ids, and the pair-distance panel. Everything it draws comes from
// the page's JSON (swarmpath.replay.html): positions, localization edges, closest pairs,
// clearances and violations as the checker and the metrics found them; it decides nothing.
"use strict";
(function () {
  const TRACK_STYLE = {
    plan: { dash: [6, 4], alpha: 0.9, width: 1.5, label: "planned" },
    flight: { dash: [], alpha: 0.5, width: 2.6, label: "flown" },
  };
  const PAD = { left: 46, right: 10, top: 10, bottom: 28 };  // room for the map's axes, px
  const PLOT = { L: 40, R: 8, T: 14, B: 28 };  // and for the distance panel's, px
  const SOURCES = { waypoints: "waypoint path", trajectory: "timed trajectory", flight: "flight" };
  const NEAR_S = 0.25;  // a mark is lit while the slider is this near its time span, s
  const ZOOM_MIN = 0.5, ZOOM_MAX = 400;

  function el(tag, attrs, parent) {
    const e = document.createElement(tag);
    for (const [k, v] of Object.entries(attrs || {})) {
      if (k === "text") e.textContent = v; else e.setAttribute(k, v);
    }
    if (parent) parent.appendChild(e);
    return e;
  }

  // Index of the last frame at or before time t (frames ascend from 0).
  function frameAt(times, t) {
    let lo = 0, hi = times.length - 1;
    if (t >= times[hi]) return hi;
    while (lo < hi) {
      const mid = (lo + hi + 1) >> 1;
      if (times[mid] <= t + 1e-9) lo = mid; else hi = mid - 1;
    }
    return lo;
  }

  // A round step (1, 2 or 5 times a power of ten) at least `least` long.
  function niceStep(least) {
    const p = Math.pow(10, Math.floor(Math.log10(least)));
    for (const k of [1, 2, 5, 10]) if (k * p >= least) return k * p;
    return 10 * p;
  }

  function fmt(v, digits) {
    return (Math.abs(v) < 1e-12 ? 0 : v).toFixed(digits);
  }

  class Viewer {
    constructor(root, data, index) {
      this.root = root;
      this.data = data;
      this.n = data.n;
      this.tracks = data.tracks;
      this.marks = data.marks || [];
      this.hashKey = index === 0 ? "t" : "t" + index;
      this.end = Math.max(...this.tracks.map((tr) => tr.t[tr.t.length - 1]));
      this.dt = this.tracks[0].t.length > 1 ? this.tracks[0].t[1] - this.tracks[0].t[0] : 0.05;
      this.time = 0;
      this.playing = false;
      this.speed = 1;
      this.zoom = 1;
      this.center = this.homeCenter();
      this.selected = new Set();
      this.showIds = true;
      this.labelsShown = 0;
      for (const tr of this.tracks) this.indexEdges(tr);
      this.build();
      this.resize();
      this.readHash();
      window.addEventListener("resize", () => this.resize());
      window.addEventListener("hashchange", () => this.readHash());
    }

    homeCenter() {
      const [xmin, ymin, xmax, ymax] = this.data.bounds;
      return [(xmin + xmax) / 2, (ymin + ymax) / 2];
    }

    // Per frame, the list of pairs whose edge is on: from the runs [pair, first, stop).
    indexEdges(tr) {
      const m = tr.t.length;
      tr.frameEdges = Array.from({ length: m }, () => []);
      for (const [p, a, b] of tr.edges) for (let k = a; k < b && k < m; k++) tr.frameEdges[k].push(p);
    }

    // ------------------------------------------------------------------ page

    build() {
      const d = this.data;
      const head = el("div", { class: "sp-head" }, this.root);
      el("h2", { text: d.title }, head);
      el("div", { class: "sp-sub", text: d.subtitle }, head);
      const counts = {};
      for (const m of this.marks) counts[m.source] = (counts[m.source] || 0) + 1;
      if (this.marks.length) {
        const plan = (counts.waypoints || 0) + (counts.trajectory || 0);
        const parts = Object.entries(counts).map(([s, c]) => c + " in the " + SOURCES[s]);
        const shown = d.marks_total > this.marks.length ? " (the first " + this.marks.length + " of " + d.marks_total + " marked)" : "";
        el("div", { class: "sp-banner", role: "alert",
                    text: (plan ? "INFEASIBLE PLAN: " : "FLIGHT BROKE THE RULES: ") + "the checker found " +
                          parts.join(", ") + shown + "; marked \u2715 on the map where and \u25b2 in the panel when." }, head);
      }
      const controls = el("div", { class: "sp-controls" }, this.root);
      this.playButton = el("button", { type: "button", class: "sp-play", text: "\u25b6 Play" }, controls);
      this.slider = el("input", { type: "range", class: "sp-slider", min: "0", max: String(this.end),
                                  step: String(this.dt), value: "0", "aria-label": "time" }, controls);
      this.clock = el("span", { class: "sp-clock" }, controls);
      const speed = el("select", { class: "sp-speed", "aria-label": "speed" }, controls);
      for (const s of [0.5, 1, 2, 5, 10]) {
        const o = el("option", { value: String(s), text: s + "\u00d7" }, speed);
        if (s === 1) o.selected = true;
      }
      const zoom = el("span", { class: "sp-zoom" }, controls);
      this.zoomOut = el("button", { type: "button", title: "zoom out", "aria-label": "zoom out", text: "\u2212" }, zoom);
      this.zoomIn = el("button", { type: "button", title: "zoom in (or the mouse wheel; drag to pan)", "aria-label": "zoom in", text: "+" }, zoom);
      this.resetButton = el("button", { type: "button", title: "the whole map", text: "reset view" }, zoom);
      const ids = el("label", { class: "sp-ids" }, controls);
      this.idsBox = el("input", { type: "checkbox" }, ids);
      this.idsBox.checked = true;
      ids.appendChild(document.createTextNode(" MAV ids"));

      this.playButton.addEventListener("click", () => this.toggle());
      this.slider.addEventListener("input", () => this.setTime(parseFloat(this.slider.value)));
      speed.addEventListener("change", () => { this.speed = parseFloat(speed.value); });
      this.zoomIn.addEventListener("click", () => this.zoomBy(1.6));
      this.zoomOut.addEventListener("click", () => this.zoomBy(1 / 1.6));
      this.resetButton.addEventListener("click", () => this.resetView());
      this.idsBox.addEventListener("change", () => { this.showIds = this.idsBox.checked; this.draw(); });

      const panels = el("div", { class: "sp-panels" }, this.root);
      const left = el("div", { class: "sp-mapcol" }, panels);
      this.mapCanvas = el("canvas", { class: "sp-map" }, left);
      this.mapLegend = el("div", { class: "sp-maplegend" }, left);
      this.pointer = el("span", { class: "sp-pointer" }, this.mapLegend);
      this.fillMapLegend();
      this.bindMap();

      const side = el("div", { class: "sp-side" }, panels);
      el("h3", { text: "At the slider's time" }, side);
      this.readoutTable = el("table", { class: "sp-readout" }, side);
      this.nowMarks = el("div", { class: "sp-now" }, side);
      if ((this.data.events || []).length || (this.data.switches || []).length)
        this.status = el("div", { class: "sp-status" }, side);
      el("h3", { text: "Pair distances" }, side);
      this.plotCanvas = el("canvas", { class: "sp-plot", title: "click to go to a time" }, side);
      this.legend = el("div", { class: "sp-legend" }, side);
      this.fillLegend();
      this.bindPlot();
      el("h3", { text: "MAVs (click to pick out)" }, side);
      this.key = el("div", { class: "sp-key" }, side);
      this.fillKey();
      if (this.marks.length) {
        el("h3", { text: "Violations (click to go there)" }, side);
        this.markList = el("div", { class: "sp-marks" }, side);
        this.fillMarks();
      }
    }

    fillMapLegend() {
      const swatch = (style, row) => el("span", { class: "sp-swatch", style }, row);
      const items = [
        ["border-top: 1.5px dashed #333", "planned path"],
        ["border-top: 3px solid rgba(51,51,51,0.5)", "flown path", this.tracks.length > 1],
        ["width: 10px; height: 10px; border-radius: 50%; background: #777; border: 1px solid #000", "planned position"],
        ["width: 10px; height: 10px; border-radius: 50%; border: 2px solid #777", "flown position", this.tracks.length > 1],
        ["border-top: 2px solid rgba(255,140,0,0.8)", "localization edge"],
        ["border-top: 3px solid #111", "closest pair"],
        ["border-top: 2px dotted #6a1b9a", "least clearance"],
        ["border-top: 0; font-weight: bold", "MAV id", true, "7"],
        ["border-top: 0; color: #1565c0; font-weight: bold", "flown MAV's id (where it strayed)", this.tracks.length > 1, "7"],
        ["border-top: 0; color: crimson; font-weight: bold", "violation", this.marks.length > 0, "\u2715"],
        ["width: 12px; height: 8px; background: rgba(127,201,127,0.45); border: 1.5px solid #2e7d32", "goal areas in force",
         this.hasGoalEvents()],
        ["width: 12px; height: 8px; border: 1px dashed rgba(46,125,50,0.5)", "goal areas replaced", this.hasGoalEvents()],
      ];
      for (const [style, text, show, glyph] of items) {
        if (show === false) continue;
        const row = el("span", { class: "sp-item" }, this.mapLegend);
        const s = swatch(style, row);
        if (glyph) { s.textContent = glyph; s.style.width = "auto"; s.style.height = "auto"; }
        el("span", { text }, row);
      }
      this.mapLegend.appendChild(this.pointer);
    }

    fillLegend() {
      const c = this.data.constraints;
      const items = [
        ["#111", "solid", "closest pair (planned)"],
        ["#555", "dotted", "farthest nearest neighbour (planned)"],
        ["crimson", "dashed", "min_separation " + c.min_separation + " m"],
        ["darkorange", "dashed", "max_range " + c.max_range + " m"],
      ];
      if (this.tracks.length > 1) items.splice(1, 0, ["#1565c0", "solid", "closest pair (flown)"]);
      if (this.data.pair_distances) items.push(["#9e9e9e", "solid", "every pair (planned)"]);
      if (this.data.events) {
        items.push(["#6a1b9a", "solid", "event: O obstacle, L lost MAV, G goal, W wind"]);
        items.push(["#000", "dashed", "switch k: a new plan takes over"]);
      }
      for (const [color, style, text] of items) {
        const row = el("div", {}, this.legend);
        el("span", { class: "sp-swatch", style: "border-top: 3px " + style + " " + color }, row);
        el("span", { text }, row);
      }
    }

    fillKey() {
      this.keyItems = [];
      for (let i = 0; i < this.n; i++) {
        const b = el("button", { type: "button", class: "sp-keyitem", "data-mav": String(i), title: "MAV " + i }, this.key);
        el("span", { class: "sp-dot", style: "background:" + this.data.colors[i] }, b);
        b.appendChild(document.createTextNode(String(i)));
        b.addEventListener("click", () => this.pick(i));
        this.keyItems.push(b);
      }
    }

    // The list, by source (waypoint path, timed trajectory, flight), each in order of time.
    fillMarks() {
      this.markItems = new Array(this.marks.length);
      for (const source of Object.keys(SOURCES)) {
        const mine = this.marks.map((m, j) => j).filter((j) => this.marks[j].source === source);
        if (!mine.length) continue;
        el("div", { class: "sp-marksrc", text: SOURCES[source] + " (" + mine.length + ")" }, this.markList);
        for (const j of mine) this.markItems[j] = this.markItem(this.marks[j]);
      }
      if (this.data.marks_total > this.marks.length) {
        el("div", { class: "sp-marksrc", text: "\u2026 and " + (this.data.marks_total - this.marks.length) + " more" }, this.markList);
      }
    }

    markItem(m) {
      const who = m.mavs.length === 1 ? "MAV " + m.mavs[0] : "MAVs " + m.mavs.join(", ");
      const when = m.until > m.t ? m.t.toFixed(2) + "\u2013" + m.until.toFixed(2) : m.t.toFixed(2);
      const b = el("button", { type: "button", class: "sp-mark", title: m.text,
                             text: "t = " + when + " s \u00b7 " + m.rule + " \u00b7 " + who }, this.markList);
      b.addEventListener("click", () => this.setTime(m.t));
      return b;
    }

    pick(i) {
      if (this.selected.has(i)) this.selected.delete(i); else this.selected.add(i);
      this.keyItems[i].classList.toggle("sp-picked", this.selected.has(i));
      this.draw();
    }

    // ------------------------------------------------------------------ map geometry

    resize() {
      const [xmin, ymin, xmax, ymax] = this.data.bounds;
      // The whole map in view at zoom 1: as wide as the page allows, no taller than the window.
      const across = Math.max(320, Math.min(this.root.clientWidth - 380, 1000)) - PAD.left - PAD.right;
      const down = Math.max(300, window.innerHeight - 190) - PAD.top - PAD.bottom;
      const fit = Math.min(across / (xmax - xmin + 1), down / (ymax - ymin + 1));
      this.plotW = Math.round(fit * (xmax - xmin + 1));
      this.plotH = Math.round(fit * (ymax - ymin + 1));
      this.fit = fit;
      this.setup(this.mapCanvas, this.plotW + PAD.left + PAD.right, this.plotH + PAD.top + PAD.bottom);
      this.mapLegend.style.maxWidth = this.mapCanvas.style.width;  // wraps under the map, never widens its column
      this.setup(this.plotCanvas, 358, 220);
      this.background = null;
      this.draw();
    }

    setup(canvas, w, h) {
      const r = window.devicePixelRatio || 1;
      canvas.width = Math.round(w * r);
      canvas.height = Math.round(h * r);
      canvas.style.width = w + "px";
      canvas.style.height = h + "px";
      canvas.getContext("2d").setTransform(r, 0, 0, r, 0, 0);
      canvas.cssWidth = w;
      canvas.cssHeight = h;
    }

    get scale() { return this.fit * this.zoom; }  // px per metre

    // World (m) to CSS pixels of the map canvas, y up; the view's centre in the plot's middle.
    toPixel(x, y) {
      const s = this.scale;
      return [PAD.left + this.plotW / 2 + (x - this.center[0]) * s, PAD.top + this.plotH / 2 - (y - this.center[1]) * s];
    }

    toWorld(px, py) {
      const s = this.scale;
      return [this.center[0] + (px - PAD.left - this.plotW / 2) / s, this.center[1] - (py - PAD.top - this.plotH / 2) / s];
    }

    // Zoom by `factor` keeping the world point under (px, py) in place (default: the plot's middle).
    zoomBy(factor, px, py) {
      if (px === undefined) { px = PAD.left + this.plotW / 2; py = PAD.top + this.plotH / 2; }
      const [wx, wy] = this.toWorld(px, py);
      this.zoom = Math.min(ZOOM_MAX, Math.max(ZOOM_MIN, this.zoom * factor));
      const s = this.scale;
      this.center = [wx - (px - PAD.left - this.plotW / 2) / s, wy + (py - PAD.top - this.plotH / 2) / s];
      this.draw();
    }

    panBy(dx, dy) {
      this.center = [this.center[0] - dx / this.scale, this.center[1] + dy / this.scale];
      this.draw();
    }

    resetView() {
      this.zoom = 1;
      this.center = this.homeCenter();
      this.draw();
    }

    bindMap() {
      const c = this.mapCanvas;
      const local = (e) => { const b = c.getBoundingClientRect(); return [e.clientX - b.left, e.clientY - b.top]; };
      c.addEventListener("wheel", (e) => {
        e.preventDefault();
        const [px, py] = local(e);
        const lines = e.deltaMode === 1 ? 16 : e.deltaMode === 2 ? 400 : 1;
        this.zoomBy(Math.exp(-e.deltaY * lines * 0.0015), px, py);
      }, { passive: false });
      let drag = null;
      c.addEventListener("pointerdown", (e) => {
        if (e.button !== 0) return;
        drag = local(e);
        c.setPointerCapture(e.pointerId);
        c.classList.add("sp-dragging");
      });
      c.addEventListener("pointermove", (e) => {
        const [px, py] = local(e);
        const [wx, wy] = this.toWorld(px, py);
        this.pointer.textContent = "x " + wx.toFixed(2) + " m, y " + wy.toFixed(2) + " m";
        if (!drag) return;
        this.panBy(px - drag[0], py - drag[1]);
        drag = [px, py];
      });
      const stop = (e) => {
        if (!drag) return;
        drag = null;
        if (c.hasPointerCapture(e.pointerId)) c.releasePointerCapture(e.pointerId);
        c.classList.remove("sp-dragging");
      };
      c.addEventListener("pointerup", stop);
      c.addEventListener("pointercancel", stop);
      c.addEventListener("dblclick", (e) => { const [px, py] = local(e); this.zoomBy(2, px, py); });
    }

    bindPlot() {
      const c = this.plotCanvas;
      const go = (e) => {
        const b = c.getBoundingClientRect();
        const f = (e.clientX - b.left - PLOT.L) / (c.cssWidth - PLOT.L - PLOT.R);
        this.setTime(Math.max(0, Math.min(1, f)) * this.end);
      };
      c.addEventListener("pointerdown", (e) => { go(e); c.setPointerCapture(e.pointerId); });
      c.addEventListener("pointermove", (e) => { if (c.hasPointerCapture(e.pointerId)) go(e); });
    }

    // ------------------------------------------------------------------ time

    // Positions of MAV i in track tr at frame k.
    pos(tr, k, i) {
      const o = (k * this.n + i) * 2;
      return [tr.P[o], tr.P[o + 1]];
    }

    positionsAt(label, t) {
      const tr = this.tracks.find((x) => x.label === label);
      const k = frameAt(tr.t, t);
      return Array.from({ length: this.n }, (_, i) => this.pos(tr, k, i));
    }

    toggle() {
      this.playing = !this.playing;
      this.playButton.textContent = this.playing ? "\u275a\u275a Pause" : "\u25b6 Play";
      if (this.playing) {
        if (this.time >= this.end) this.setTime(0);
        this.last = null;
        requestAnimationFrame((ts) => this.tick(ts));
      }
    }

    tick(ts) {
      if (!this.playing) return;
      if (this.last !== null) {
        const t = this.time + ((ts - this.last) / 1000) * this.speed;
        this.setTime(Math.min(t, this.end));
        if (t >= this.end) { this.toggle(); return; }
      }
      this.last = ts;
      requestAnimationFrame((x) => this.tick(x));
    }

    setTime(t, { hash = true } = {}) {
      this.time = Math.max(0, Math.min(t, this.end));
      this.slider.value = String(this.time);
      this.draw();
      if (hash) this.writeHash();
    }

    // The time lives in the URL (#t=12.3; t1, t2, ... for further replays on one page).
    readHash() {
      const v = parseFloat(new URLSearchParams(location.hash.slice(1)).get(this.hashKey));
      if (Number.isFinite(v)) this.setTime(v, { hash: false });
    }

    // At most four writes a second (browsers throttle a page that rewrites its URL faster).
    writeHash() {
      if (this.hashTimer) return;
      this.hashTimer = setTimeout(() => {
        this.hashTimer = null;
        const p = new URLSearchParams(location.hash.slice(1));
        p.set(this.hashKey, this.time.toFixed(2));
        history.replaceState(null, "", "#" + p.toString());
      }, 250);
    }

    activeMarks() {
      return this.marks.filter((m) => this.time >= m.t - NEAR_S && this.time <= m.until + NEAR_S);
    }

    // What the readout says at the slider's time, per track (from the page's data).
    readout() {
      const [I, J] = this.data.pairs;
      const out = {};
      for (const tr of this.tracks) {
        const k = frameAt(tr.t, this.time);
        out[tr.label] = {
          frame: k, pair: [I[tr.pair[k]], J[tr.pair[k]]], distance: tr.closest[k],
          clearanceMav: tr.clear_mav[k], clearance: tr.clear[k], edges: tr.frameEdges[k].length,
          localized: !!tr.localized[k],
        };
      }
      return out;
    }

    // ------------------------------------------------------------------ drawing

    draw() {
      this.drawMap();
      this.drawPlot();
      this.clock.textContent = "t = " + this.time.toFixed(2) + " s / " + this.end.toFixed(2) + " s";
      this.fillReadout();
      this.fillMissionLine();
      this.root.dataset.frame = String(frameAt(this.tracks[0].t, this.time));
    }

    // A mission's last event and switch by the slider's time (and how many so far, for tests).
    fillMissionLine() {
      if (!this.status) return;
      const past = (list) => (list || []).filter((e) => e.t <= this.time + 1e-9);
      const happened = past(this.data.events), switched = past(this.data.switches);
      const parts = [];
      if (happened.length) parts.push("event: " + happened[happened.length - 1].label);
      if (switched.length) parts.push("switch " + switched.length + ": " + switched[switched.length - 1].label);
      this.status.textContent = parts.length ? parts.join(" \u2014 ") : "no event yet";
      this.root.dataset.events = String(happened.length);
      this.root.dataset.switches = String(switched.length);
    }

    fillReadout() {
      const c = this.data.constraints, r = this.readout();
      const t = this.readoutTable;
      t.textContent = "";
      const head = el("tr", {}, t);
      el("th", { text: "" }, head);
      for (const tr of this.tracks) el("th", { text: TRACK_STYLE[tr.label].label }, head);
      const rows = [
        ["closest pair", "sp-pair", (v) => "MAVs " + v.pair[0] + ", " + v.pair[1] + ": " + fmt(v.distance, 3) + " m",
         (v) => v.distance < c.min_separation],
        ["least clearance", "sp-clear", (v) => "MAV " + v.clearanceMav + ": " + fmt(v.clearance, 3) + " m", (v) => v.clearance < 0],
        ["localization", "sp-loc", (v) => v.edges + " edges" + (v.localized ? "" : ", NOT localized"), (v) => !v.localized],
      ];
      for (const [name, cls, text, bad] of rows) {
        const row = el("tr", {}, t);
        el("th", { text: name }, row);
        for (const tr of this.tracks) {
          const v = r[tr.label];
          el("td", { class: cls + (bad(v) ? " sp-bad" : ""), "data-track": tr.label, text: text(v) }, row);
        }
      }
      const lit = this.activeMarks();
      this.nowMarks.textContent = lit.length ? "now: " + lit.slice(0, 6).map((m) => m.rule + " (" +
        (m.mavs.length === 1 ? "MAV " : "MAVs ") + m.mavs.join(", ") + ")").join("; ") + (lit.length > 6 ? "; \u2026" : "") : "";
      if (this.markItems) this.markItems.forEach((b, j) => b.classList.toggle("sp-lit", lit.includes(this.marks[j])));
    }

    polygon(ctx, poly) {
      ctx.beginPath();
      poly.forEach(([x, y], j) => {
        const [px, py] = this.toPixel(x, y);
        if (j === 0) ctx.moveTo(px, py); else ctx.lineTo(px, py);
      });
      ctx.closePath();
    }

    clipToPlot(ctx) {
      ctx.beginPath();
      ctx.rect(PAD.left, PAD.top, this.plotW, this.plotH);
      ctx.clip();
    }

    drawMap() {
      const ctx = this.mapCanvas.getContext("2d");
      const key = [this.zoom, this.center[0], this.center[1], this.plotW, this.plotH, [...this.selected].join(",")].join(" ");
      if (!this.background || this.backgroundKey !== key) {
        this.background = this.drawBackground();
        this.backgroundKey = key;
      }
      ctx.save();
      ctx.setTransform(1, 0, 0, 1, 0, 0);
      ctx.drawImage(this.background, 0, 0);
      ctx.restore();
      ctx.save();
      this.clipToPlot(ctx);
      this.drawEvents(ctx);
      const plan = this.tracks[0];
      const k = frameAt(plan.t, this.time);
      this.drawEdges(ctx, plan, k);
      this.drawFootprints(ctx, plan, k);
      const lit = this.activeMarks();
      this.drawMarks(ctx, lit, true);
      for (const tr of this.tracks) this.drawClosest(ctx, tr, frameAt(tr.t, this.time));
      for (const tr of this.tracks.slice(1)) this.drawTeam(ctx, tr, frameAt(tr.t, this.time), true, lit);
      this.drawTeam(ctx, plan, k, false, lit);
      this.drawIds(ctx);
      ctx.restore();
    }

    // The goal areas in force at the slider's time: the scenario's, or the last goal event's by
    // then (0, or that event's place among the goal events), and those they replaced.
    goalsAt() {
      let areas = this.data.goal_areas, index = 0;
      const replaced = [];
      (this.data.events || []).filter((e) => e.kind === "goal").forEach((e, j) => {
        if (e.t > this.time + 1e-9) return;
        replaced.push(...areas);
        areas = e.goal_areas;
        index = j + 1;
      });
      return { areas, index, replaced };
    }

    hasGoalEvents() {
      return (this.data.events || []).some((e) => e.kind === "goal");
    }

    // A mission's events from when the team knows them: an obstacle outlined, filled once solid;
    // the goal areas in force filled, those replaced faded (drawn each frame: they change with time).
    drawEvents(ctx) {
      if (this.hasGoalEvents()) {
        const goals = this.goalsAt();
        for (const g of goals.replaced) {
          this.polygon(ctx, g);
          ctx.strokeStyle = "rgba(46, 125, 50, 0.35)"; ctx.lineWidth = 1; ctx.setLineDash([3, 3]); ctx.stroke(); ctx.setLineDash([]);
        }
        for (const g of goals.areas) {
          this.polygon(ctx, g);
          ctx.fillStyle = "rgba(127, 201, 127, 0.45)"; ctx.fill();
          ctx.strokeStyle = "#2e7d32"; ctx.lineWidth = goals.index ? 2.5 : 1.2; ctx.stroke();
        }
        this.root.dataset.goal = String(goals.index);
      }
      for (const e of this.data.events || []) {
        if (e.t > this.time + 1e-9 || e.kind !== "obstacle") continue;
        this.polygon(ctx, e.polygon);
        if (e.solid_from <= this.time + 1e-9) { ctx.fillStyle = "#6a1b9a"; ctx.fill(); }
        ctx.strokeStyle = "#6a1b9a"; ctx.lineWidth = 2; ctx.setLineDash([4, 3]); ctx.stroke(); ctx.setLineDash([]);
      }
    }

    // The map, the paths, the axes and every mark: redrawn only when the view changes.
    drawBackground() {
      const canvas = document.createElement("canvas");
      canvas.width = this.mapCanvas.width;
      canvas.height = this.mapCanvas.height;
      const r = window.devicePixelRatio || 1;
      const ctx = canvas.getContext("2d");
      ctx.setTransform(r, 0, 0, r, 0, 0);
      const d = this.data, W = this.mapCanvas.cssWidth, H = this.mapCanvas.cssHeight;
      ctx.fillStyle = "#fff";
      ctx.fillRect(0, 0, W, H);
      ctx.save();
      this.clipToPlot(ctx);
      const [xmin, ymin, xmax, ymax] = d.bounds;
      this.polygon(ctx, [[xmin, ymin], [xmax, ymin], [xmax, ymax], [xmin, ymax]]);
      ctx.strokeStyle = "#000"; ctx.lineWidth = 1.5; ctx.stroke();
      for (const g of this.hasGoalEvents() ? [] : d.goal_areas) {  // a mission's goals change: drawn per frame
        this.polygon(ctx, g);
        ctx.fillStyle = "rgba(127, 201, 127, 0.45)"; ctx.fill();
        ctx.strokeStyle = "#2e7d32"; ctx.lineWidth = 1.2; ctx.stroke();
      }
      for (const o of d.obstacles) {
        this.polygon(ctx, o);
        ctx.fillStyle = "#616161"; ctx.fill();
        ctx.strokeStyle = "#212121"; ctx.lineWidth = 0.8; ctx.stroke();
      }
      for (const tr of this.tracks.slice(1)) this.drawPaths(ctx, tr);  // flown under planned
      this.drawPaths(ctx, this.tracks[0]);
      this.drawMarks(ctx, this.marks, false);
      this.drawScaleBar(ctx);
      ctx.restore();
      this.drawAxes(ctx);
      return canvas;
    }

    drawAxes(ctx) {
      const s = this.scale, L = PAD.left, T = PAD.top, W = this.plotW, H = this.plotH;
      const step = niceStep(60 / s);
      const digits = step >= 1 ? 0 : Math.ceil(-Math.log10(step));
      const [x0, y1] = this.toWorld(L, T), [x1, y0] = this.toWorld(L + W, T + H);
      ctx.save();
      ctx.strokeStyle = "#888"; ctx.lineWidth = 1; ctx.strokeRect(L, T, W, H);
      ctx.fillStyle = "#333"; ctx.font = "11px sans-serif"; ctx.textAlign = "center"; ctx.textBaseline = "top";
      ctx.beginPath();
      for (let x = Math.ceil(x0 / step) * step; x <= x1 + 1e-9; x += step) {
        const [px] = this.toPixel(x, 0);
        ctx.moveTo(px, T + H); ctx.lineTo(px, T + H + 4);
        ctx.fillText(fmt(x, digits), px, T + H + 6);
      }
      ctx.textAlign = "right"; ctx.textBaseline = "middle";
      for (let y = Math.ceil(y0 / step) * step; y <= y1 + 1e-9; y += step) {
        const [, py] = this.toPixel(0, y);
        ctx.moveTo(L - 4, py); ctx.lineTo(L, py);
        ctx.fillText(fmt(y, digits), L - 6, py);
      }
      ctx.stroke();
      ctx.textAlign = "left"; ctx.textBaseline = "top";
      ctx.fillText("m", 4, T + H + 6);
      ctx.restore();
    }

    drawScaleBar(ctx) {
      const s = this.scale;
      const len = niceStep(70 / s);
      const px = len * s, x = PAD.left + this.plotW - px - 14, y = PAD.top + this.plotH - 14;
      ctx.save();
      ctx.fillStyle = "rgba(255,255,255,0.85)";
      ctx.fillRect(x - 6, y - 18, px + 12, 26);
      ctx.strokeStyle = "#000"; ctx.lineWidth = 2;
      ctx.beginPath();
      ctx.moveTo(x, y - 4); ctx.lineTo(x, y); ctx.lineTo(x + px, y); ctx.lineTo(x + px, y - 4);
      ctx.stroke();
      ctx.fillStyle = "#000"; ctx.font = "11px sans-serif"; ctx.textAlign = "center"; ctx.textBaseline = "bottom";
      ctx.fillText((len >= 1 ? fmt(len, 0) : String(len)) + " m", x + px / 2, y - 4);
      ctx.restore();
    }

    drawPaths(ctx, tr) {
      const style = TRACK_STYLE[tr.label];
      ctx.save();
      ctx.setLineDash(style.dash);
      ctx.lineWidth = style.width;
      const m = tr.t.length;
      for (let i = 0; i < this.n; i++) {
        const faded = this.selected.size > 0 && !this.selected.has(i);
        ctx.globalAlpha = faded ? 0.12 : style.alpha;
        ctx.lineWidth = this.selected.has(i) ? style.width * 2 : style.width;
        ctx.strokeStyle = this.data.colors[i];
        ctx.beginPath();
        for (let k = 0; k < m; k++) {
          const [px, py] = this.toPixel(...this.pos(tr, k, i));
          if (k === 0) ctx.moveTo(px, py); else ctx.lineTo(px, py);
        }
        ctx.stroke();
      }
      ctx.restore();
    }

    // Every mark as a small cross where the checker placed it; lit ones also ringed.
    drawMarks(ctx, marks, lit) {
      ctx.save();
      ctx.strokeStyle = "crimson";
      for (const m of marks) {
        const [px, py] = this.toPixel(m.place[0], m.place[1]);
        const a = lit ? 7 : 4;
        ctx.lineWidth = lit ? 3 : 1.5;
        ctx.beginPath();
        ctx.moveTo(px - a, py - a); ctx.lineTo(px + a, py + a);
        ctx.moveTo(px - a, py + a); ctx.lineTo(px + a, py - a);
        ctx.stroke();
        if (lit) {
          ctx.lineWidth = 2;
          ctx.beginPath(); ctx.arc(px, py, 13, 0, 2 * Math.PI); ctx.stroke();
        }
      }
      ctx.restore();
    }

    drawEdges(ctx, tr, k) {
      const [I, J] = this.data.pairs;
      ctx.save();
      ctx.strokeStyle = tr.localized[k] ? "rgba(255, 140, 0, 0.75)" : "rgba(220, 20, 20, 0.9)";
      ctx.lineWidth = 1;
      ctx.beginPath();
      for (const p of tr.frameEdges[k]) {
        const [ax, ay] = this.toPixel(...this.pos(tr, k, I[p]));
        const [bx, by] = this.toPixel(...this.pos(tr, k, J[p]));
        ctx.moveTo(ax, ay); ctx.lineTo(bx, by);
      }
      ctx.stroke();
      ctx.restore();
    }

    drawFootprints(ctx, tr, k) {
      const [w, h] = this.data.footprint;
      const s = this.scale;
      ctx.save();
      ctx.globalAlpha = 0.3;
      for (let i = 0; i < this.n; i++) {
        const [x, y] = this.pos(tr, k, i);
        const [px, py] = this.toPixel(x - w / 2, y + h / 2);
        ctx.fillStyle = this.data.colors[i];
        ctx.fillRect(px, py, w * s, h * s);
      }
      ctx.restore();
    }

    // The closest pair (a bar between the two) and the least clearance (dotted, to the point
    // of the bounds or obstacle it is measured to), as the page's data give them.
    drawClosest(ctx, tr, k) {
      const [I, J] = this.data.pairs;
      const p = tr.pair[k];
      const [ax, ay] = this.toPixel(...this.pos(tr, k, I[p]));
      const [bx, by] = this.toPixel(...this.pos(tr, k, J[p]));
      const flown = tr.label !== "plan";
      ctx.save();
      ctx.strokeStyle = flown ? "#1565c0" : "#111";
      ctx.lineWidth = 3;
      ctx.beginPath(); ctx.moveTo(ax, ay); ctx.lineTo(bx, by); ctx.stroke();
      const i = tr.clear_mav[k];
      const [cx, cy] = this.toPixel(...this.pos(tr, k, i));
      const [qx, qy] = this.toPixel(tr.clear_to[2 * k], tr.clear_to[2 * k + 1]);
      ctx.strokeStyle = flown ? "#1565c0" : "#6a1b9a";
      ctx.setLineDash([2, 3]); ctx.lineWidth = 2;
      ctx.beginPath(); ctx.moveTo(cx, cy); ctx.lineTo(qx, qy); ctx.stroke();
      ctx.restore();
    }

    drawTeam(ctx, tr, k, hollow, lit) {
      const r = Math.max(this.data.mav_radius * this.scale, this.n > 20 ? 3.5 : 5);
      const broken = new Set();  // MAVs of the lit marks: the flight's on the flown team, the plan's on the planned
      for (const m of lit) if ((m.source === "flight") === hollow) for (const i of m.mavs) broken.add(i);
      for (let i = 0; i < this.n; i++) {
        const [px, py] = this.toPixel(...this.pos(tr, k, i));
        ctx.beginPath();
        ctx.arc(px, py, r, 0, 2 * Math.PI);
        if (hollow) {
          ctx.strokeStyle = this.data.colors[i]; ctx.lineWidth = 2; ctx.stroke();
        } else {
          ctx.fillStyle = this.data.colors[i]; ctx.fill();
          ctx.strokeStyle = "#000"; ctx.lineWidth = 1; ctx.stroke();
        }
        if (this.selected.has(i) || broken.has(i)) {
          ctx.beginPath();
          ctx.arc(px, py, r + 4, 0, 2 * Math.PI);
          ctx.strokeStyle = broken.has(i) ? "crimson" : "#000"; ctx.lineWidth = 2.5; ctx.stroke();
        }
      }
    }

    // Each MAV's id beside it, skipping a label that would cover one already drawn (picked
    // MAVs first, then the planned team, then the flown one, in blue, where it has strayed
    // from its plan): zoom in and every id shows.
    drawIds(ctx) {
      this.labelsShown = 0;
      this.flownLabelsShown = 0;
      this.labelBoxes = [];
      if (!this.showIds) return;
      const r = Math.max(this.data.mav_radius * this.scale, this.n > 20 ? 3.5 : 5);
      ctx.save();
      ctx.font = "bold 12px sans-serif"; ctx.textBaseline = "alphabetic"; ctx.textAlign = "left";
      ctx.lineJoin = "round";
      const order = [...this.selected, ...Array.from({ length: this.n }, (_, i) => i).filter((i) => !this.selected.has(i))];
      const boxes = [];
      for (const tr of this.tracks) {
        const k = frameAt(tr.t, this.time), flown = tr.label !== "plan";
        for (const i of order) {
          const [px, py] = this.toPixel(...this.pos(tr, k, i));
          const text = String(i), w = ctx.measureText(text).width;
          const box = [px + r + 1, py - r - 12, w + 2, 12];
          if (box[0] > PAD.left + this.plotW || box[0] + box[2] < PAD.left || box[1] > PAD.top + this.plotH || box[1] + box[3] < PAD.top) continue;
          if (boxes.some((b) => box[0] < b[0] + b[2] && b[0] < box[0] + box[2] && box[1] < b[1] + b[3] && b[1] < box[1] + box[3])) continue;
          boxes.push(box);
          ctx.strokeStyle = "rgba(255,255,255,0.9)"; ctx.lineWidth = 3;
          ctx.strokeText(text, box[0] + 1, box[1] + 11);
          ctx.fillStyle = flown ? "#1565c0" : "#000";
          ctx.fillText(text, box[0] + 1, box[1] + 11);
          if (flown) this.flownLabelsShown++;
          else { this.labelsShown++; this.labelBoxes.push([i, ...box]); }
        }
      }
      ctx.restore();
    }

    drawPlot() {
      const d = this.data, c = d.constraints, ctx = this.plotCanvas.getContext("2d");
      const W = this.plotCanvas.cssWidth, H = this.plotCanvas.cssHeight;
      const { L, R, T, B } = PLOT;
      const ymax = Math.max(c.max_range * 1.6, 1);
      const X = (t) => L + (t / (this.end || 1)) * (W - L - R);
      const Y = (v) => T + (1 - Math.min(v, ymax) / ymax) * (H - T - B);
      ctx.clearRect(0, 0, W, H);
      ctx.fillStyle = "#fff"; ctx.fillRect(0, 0, W, H);
      ctx.strokeStyle = "#ccc"; ctx.lineWidth = 1; ctx.strokeRect(L, T, W - L - R, H - T - B);
      ctx.fillStyle = "#333"; ctx.font = "11px sans-serif";
      for (let j = 0; j <= 4; j++) {
        const v = (ymax * j) / 4;
        ctx.fillText(v.toFixed(1), 4, Y(v) + 4);
      }
      ctx.fillText("0 s", L, H - 10);
      ctx.fillText(this.end.toFixed(1) + " s", W - R - 40, H - 10);
      ctx.fillText("m", L - 12, T - 3);
      const curve = (t, v, color, dash, width) => {
        ctx.save();
        ctx.strokeStyle = color; ctx.setLineDash(dash); ctx.lineWidth = width;
        ctx.beginPath();
        for (let k = 0; k < t.length; k++) {
          if (k === 0) ctx.moveTo(X(t[k]), Y(v[k])); else ctx.lineTo(X(t[k]), Y(v[k]));
        }
        ctx.stroke();
        ctx.restore();
      };
      const plan = this.tracks[0];
      if (d.pair_distances) for (const v of d.pair_distances) curve(plan.t, v, "rgba(158,158,158,0.6)", [], 0.8);
      curve(plan.t, plan.farthest, "#555", [2, 2], 1.2);
      for (const tr of this.tracks.slice(1)) curve(tr.t, tr.closest, "#1565c0", [], 1.2);
      curve(plan.t, plan.closest, "#111", [], 1.6);
      const hline = (v, color) => curve([0, this.end], [v, v], color, [6, 4], 1.5);
      hline(c.min_separation, "crimson");
      hline(c.max_range, "darkorange");
      // Violations on the time axis: a triangle at each start, a bar over an episode.
      ctx.save();
      ctx.fillStyle = "crimson"; ctx.strokeStyle = "crimson"; ctx.lineWidth = 3;
      const base = H - B;
      for (const m of this.marks) {
        const x = X(m.t);
        ctx.beginPath(); ctx.moveTo(x, base - 7); ctx.lineTo(x - 4, base); ctx.lineTo(x + 4, base); ctx.closePath(); ctx.fill();
        if (m.until > m.t) { ctx.beginPath(); ctx.moveTo(x, base - 1.5); ctx.lineTo(X(m.until), base - 1.5); ctx.stroke(); }
      }
      ctx.restore();
      const KIND = { obstacle: "#6a1b9a", lose: "#c62828", goal: "#2e7d32", wind: "#1565c0" };
      const mark = (t, color, dash, text) => {
        ctx.save();
        ctx.strokeStyle = color; ctx.setLineDash(dash); ctx.lineWidth = 1.5;
        ctx.beginPath(); ctx.moveTo(X(t), T); ctx.lineTo(X(t), H - B); ctx.stroke();
        ctx.fillStyle = color; ctx.font = "10px sans-serif"; ctx.fillText(text, X(t) + 2, T + 9);
        ctx.restore();
      };
      for (const e of d.events || []) mark(e.t, KIND[e.kind] || "#333", [], e.kind[0].toUpperCase());
      (d.switches || []).forEach((sw, j) => mark(sw.t, "#000", [3, 3], String(j + 1)));
      ctx.save();
      ctx.strokeStyle = "#1e88e5"; ctx.lineWidth = 2;
      ctx.beginPath(); ctx.moveTo(X(this.time), T); ctx.lineTo(X(this.time), H - B); ctx.stroke();
      ctx.restore();
    }
  }

  function start() {
    const viewers = [];
    document.querySelectorAll(".sp-viewer").forEach((root, index) => {
      const data = JSON.parse(document.getElementById(root.dataset.replay).textContent);
      viewers.push(new Viewer(root, data, index));
    });
    window.swarmpath = { viewers, frameAt };
    document.body.dataset.ready = "1";
  }

  if (document.readyState === "loading") document.addEventListener("DOMContentLoaded", start);
  else start();
})();
