// swarmpath replay viewer: the map, the paths, the team at the slider's time, and the
// pair-distance panel. Everything it draws comes from the page's JSON (swarmpath.replay.html):
// positions, localization edges (as the checker judged them) and distances; it decides nothing.
"use strict";
(function () {
  const TRACK_STYLE = {
    plan: { dash: [], alpha: 0.45, width: 2.2, label: "planned" },
    flight: { dash: [4, 3], alpha: 0.9, width: 1, label: "flown" },
  };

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

  class Viewer {
    constructor(root, data) {
      this.root = root;
      this.data = data;
      this.n = data.n;
      this.tracks = data.tracks;
      this.end = Math.max(...this.tracks.map((tr) => tr.t[tr.t.length - 1]));
      this.dt = this.tracks[0].t.length > 1 ? this.tracks[0].t[1] - this.tracks[0].t[0] : 0.05;
      this.time = 0;
      this.playing = false;
      this.speed = 1;
      for (const tr of this.tracks) this.indexEdges(tr);
      this.build();
      this.resize();
      window.addEventListener("resize", () => this.resize());
    }

    // Per frame, the list of pairs whose edge is on: from the runs [pair, first, stop).
    indexEdges(tr) {
      const m = tr.t.length;
      tr.frameEdges = Array.from({ length: m }, () => []);
      for (const [p, a, b] of tr.edges) for (let k = a; k < b && k < m; k++) tr.frameEdges[k].push(p);
    }

    build() {
      const d = this.data;
      const head = el("div", { class: "sp-head" }, this.root);
      el("h2", { text: d.title }, head);
      el("div", { class: "sp-sub", text: d.subtitle }, head);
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
      this.playButton.addEventListener("click", () => this.toggle());
      this.slider.addEventListener("input", () => this.setTime(parseFloat(this.slider.value)));
      speed.addEventListener("change", () => { this.speed = parseFloat(speed.value); });
      const panels = el("div", { class: "sp-panels" }, this.root);
      this.mapCanvas = el("canvas", { class: "sp-map" }, panels);
      const side = el("div", { class: "sp-side" }, panels);
      el("h3", { text: "Pair distances" }, side);
      this.plotCanvas = el("canvas", { class: "sp-plot" }, side);
      this.legend = el("div", { class: "sp-legend" }, side);
      this.status = el("div", { class: "sp-status" }, side);
      this.fillLegend();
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
      for (const [color, style, text] of items) {
        const row = el("div", {}, this.legend);
        el("span", { class: "sp-swatch", style: "border-top: 3px " + style + " " + color }, row);
        el("span", { text }, row);
      }
    }

    resize() {
      const [xmin, ymin, xmax, ymax] = this.data.bounds;
      // The whole map in view: as wide as the page allows, no taller than the window.
      const across = Math.max(320, Math.min(this.mapCanvas.parentElement.clientWidth - 340, 1000));
      const down = Math.max(300, window.innerHeight - 150);
      const scale = Math.min(across / (xmax - xmin + 1), down / (ymax - ymin + 1));
      const width = Math.round(scale * (xmax - xmin + 1));
      const height = Math.round(scale * (ymax - ymin + 1));
      this.setup(this.mapCanvas, width, height);
      this.setup(this.plotCanvas, 320, 240);
      this.scale = scale;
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

    // World (m) to CSS pixels of the map canvas, y up; half a metre of margin.
    toPixel(x, y) {
      const [xmin, , , ymax] = this.data.bounds;
      return [(x - xmin + 0.5) * this.scale, (ymax - y + 0.5) * this.scale];
    }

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

    setTime(t) {
      this.time = Math.max(0, Math.min(t, this.end));
      this.slider.value = String(this.time);
      this.draw();
    }

    draw() {
      this.drawMap();
      this.drawPlot();
      const plan = this.tracks[0];
      const k = frameAt(plan.t, this.time);
      this.clock.textContent = "t = " + this.time.toFixed(2) + " s / " + this.end.toFixed(2) + " s";
      const parts = this.tracks.map((tr) => {
        const j = frameAt(tr.t, this.time);
        return TRACK_STYLE[tr.label].label + ": closest " + tr.closest[j].toFixed(3) + " m, " +
          tr.frameEdges[j].length + " edges" + (tr.localized[j] ? "" : ", NOT localized");
      });
      this.status.textContent = parts.join(" \u2014 ");
      this.root.dataset.frame = String(k);
    }

    polygon(ctx, poly) {
      ctx.beginPath();
      poly.forEach(([x, y], j) => {
        const [px, py] = this.toPixel(x, y);
        if (j === 0) ctx.moveTo(px, py); else ctx.lineTo(px, py);
      });
      ctx.closePath();
    }

    drawMap() {
      const d = this.data, ctx = this.mapCanvas.getContext("2d");
      ctx.clearRect(0, 0, this.mapCanvas.cssWidth, this.mapCanvas.cssHeight);
      ctx.fillStyle = "#fff";
      ctx.fillRect(0, 0, this.mapCanvas.cssWidth, this.mapCanvas.cssHeight);
      const [xmin, ymin, xmax, ymax] = d.bounds;
      this.polygon(ctx, [[xmin, ymin], [xmax, ymin], [xmax, ymax], [xmin, ymax]]);
      ctx.strokeStyle = "#000"; ctx.lineWidth = 1.5; ctx.stroke();
      for (const g of d.goal_areas) {
        this.polygon(ctx, g);
        ctx.fillStyle = "rgba(127, 201, 127, 0.45)"; ctx.fill();
        ctx.strokeStyle = "#2e7d32"; ctx.lineWidth = 1.2; ctx.stroke();
      }
      for (const o of d.obstacles) {
        this.polygon(ctx, o);
        ctx.fillStyle = "#616161"; ctx.fill();
        ctx.strokeStyle = "#212121"; ctx.lineWidth = 0.8; ctx.stroke();
      }
      for (const tr of this.tracks) this.drawPaths(ctx, tr);
      const plan = this.tracks[0];
      const k = frameAt(plan.t, this.time);
      this.drawEdges(ctx, plan, k);
      this.drawFootprints(ctx, plan, k);
      for (const tr of this.tracks.slice(1)) this.drawTeam(ctx, tr, frameAt(tr.t, this.time), true);
      this.drawTeam(ctx, plan, k, false);
    }

    drawPaths(ctx, tr) {
      const style = TRACK_STYLE[tr.label];
      ctx.save();
      ctx.globalAlpha = style.alpha;
      ctx.setLineDash(style.dash);
      ctx.lineWidth = style.width;
      const m = tr.t.length;
      for (let i = 0; i < this.n; i++) {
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
      ctx.save();
      ctx.globalAlpha = 0.3;
      for (let i = 0; i < this.n; i++) {
        const [x, y] = this.pos(tr, k, i);
        const [px, py] = this.toPixel(x - w / 2, y + h / 2);
        ctx.fillStyle = this.data.colors[i];
        ctx.fillRect(px, py, w * this.scale, h * this.scale);
      }
      ctx.restore();
    }

    drawTeam(ctx, tr, k, hollow) {
      const r = Math.max(this.data.mav_radius * this.scale, this.n > 20 ? 3 : 5);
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
      }
    }

    drawPlot() {
      const d = this.data, c = d.constraints, ctx = this.plotCanvas.getContext("2d");
      const W = this.plotCanvas.cssWidth, H = this.plotCanvas.cssHeight;
      const L = 40, R = 8, T = 14, B = 28;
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
      ctx.save();
      ctx.strokeStyle = "#1e88e5"; ctx.lineWidth = 2;
      ctx.beginPath(); ctx.moveTo(X(this.time), T); ctx.lineTo(X(this.time), H - B); ctx.stroke();
      ctx.restore();
    }
  }

  function start() {
    const viewers = [];
    for (const root of document.querySelectorAll(".sp-viewer")) {
      const data = JSON.parse(document.getElementById(root.dataset.replay).textContent);
      viewers.push(new Viewer(root, data));
    }
    window.swarmpath = { viewers, frameAt };
    document.body.dataset.ready = "1";
  }

  if (document.readyState === "loading") document.addEventListener("DOMContentLoaded", start);
  else start();
})();
