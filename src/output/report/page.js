"use strict";
// towcable's report page: draws the data inlined above it. Every plot is drawn at its
// element's pixel width (and again when the window changes), so text keeps its size.
(function () {
  const data = JSON.parse(document.getElementById("report-data").textContent);
  const SVG = "http://www.w3.org/2000/svg";
  const frames = data.frames;
  const nFrames = frames.t.length;
  let current = 0;
  let timer = null;

  function el(tag, attrs, parent) {
    const e = document.createElementNS(SVG, tag);
    for (const k in attrs) e.setAttribute(k, attrs[k]);
    if (parent) parent.appendChild(e);
    return e;
  }
  function text(parent, x, y, s, attrs) {
    const t = el("text", Object.assign({ x: x, y: y }, attrs || {}), parent);
    t.textContent = s;
    return t;
  }
  function fmt(v, digits) {
    if (v === null || v === undefined || !isFinite(v)) return "–";
    return Number(v).toFixed(digits);
  }
  function ticks(lo, hi, count) {
    const span = hi - lo;
    if (!(span > 0)) return [lo];
    const raw = span / Math.max(1, count);
    const mag = Math.pow(10, Math.floor(Math.log10(raw)));
    const step = [1, 2, 2.5, 5, 10].map((m) => m * mag).find((s) => s >= raw) || 10 * mag;
    const out = [];
    for (let v = Math.ceil(lo / step) * step; v <= hi + 1e-9 * span; v += step) out.push(Math.abs(v) < 1e-9 * step ? 0 : v);
    return out;
  }
  function tickText(v, all) {
    const step = all.length > 1 ? Math.abs(all[1] - all[0]) : 1;
    const d = step >= 1 ? 0 : Math.min(3, Math.ceil(-Math.log10(step)));
    return Number(v).toFixed(d);
  }
  function range(values, pad) {
    let lo = Infinity, hi = -Infinity;
    for (const v of values) if (isFinite(v)) { lo = Math.min(lo, v); hi = Math.max(hi, v); }
    if (!isFinite(lo)) { lo = 0; hi = 1; }
    if (hi - lo < 1e-9) { lo -= 0.5; hi += 0.5; }
    const p = (hi - lo) * (pad || 0);
    return [lo - p, hi + p];
  }

  // A plotting frame: the axes, their ticks and labels; returns the value-to-pixel maps.
  function axes(svg, width, height, xr, yr, opts) {
    const m = { left: 62, right: 12, top: 10, bottom: 38 };
    const w = width - m.left - m.right, h = height - m.top - m.bottom;
    const sx = (v) => m.left + ((v - xr[0]) / (xr[1] - xr[0])) * w;
    const sy = opts.yDown
      ? (v) => m.top + ((v - yr[0]) / (yr[1] - yr[0])) * h
      : (v) => m.top + h - ((v - yr[0]) / (yr[1] - yr[0])) * h;
    const xt = ticks(xr[0], xr[1], Math.max(2, Math.floor(w / 90)));
    const yt = ticks(yr[0], yr[1], Math.max(2, Math.floor(h / 42)));
    for (const v of xt) {
      el("line", { x1: sx(v), x2: sx(v), y1: m.top, y2: m.top + h, class: "grid" }, svg);
      text(svg, sx(v), m.top + h + 15, tickText(v, xt), { "text-anchor": "middle", class: "tick" });
    }
    for (const v of yt) {
      el("line", { x1: m.left, x2: m.left + w, y1: sy(v), y2: sy(v), class: "grid" }, svg);
      text(svg, m.left - 6, sy(v) + 4, tickText(v, yt), { "text-anchor": "end", class: "tick" });
    }
    el("rect", { x: m.left, y: m.top, width: w, height: h, fill: "none", class: "axis" }, svg);
    text(svg, m.left + w / 2, height - 6, opts.xLabel, { "text-anchor": "middle", class: "label" });
    text(svg, 0, 0, opts.yLabel, {
      "text-anchor": "middle",
      class: "label",
      transform: "translate(13," + (m.top + h / 2) + ") rotate(-90)",
    });
    return { sx: sx, sy: sy, m: m, w: w, h: h };
  }
  function points(xs, ys, sx, sy) {
    let s = "";
    for (let i = 0; i < xs.length; i++) {
      if (isFinite(xs[i]) && isFinite(ys[i])) s += sx(xs[i]).toFixed(1) + "," + sy(ys[i]).toFixed(1) + " ";
    }
    return s.trim();
  }
  function newSvg(holder, height) {
    holder.textContent = "";
    const width = Math.max(200, Math.floor(holder.clientWidth));
    const svg = el("svg", { width: width, height: height, viewBox: "0 0 " + width + " " + height }, holder);
    return { svg: svg, width: width };
  }

  // The nodes the colour scale marks: those within the highlight's distances from the tail.
  function highlighted(k) {
    const s = frames.s[k];
    const tail = s[s.length - 1];
    const h = data.highlight_from_tail_m;
    return s.map((v) => !h || (tail - v >= h[0] - 1e-6 && tail - v <= h[1] + 1e-6));
  }
  // Depth colours: shallow blue to deep red across the band (or the depths drawn), and black
  // outside the band.
  let depthScale = [0, 1];
  function setDepthScale() {
    if (data.depth_band_m) { depthScale = data.depth_band_m; return; }
    const all = [];
    for (let k = 0; k < nFrames; k++) {
      const mark = highlighted(k);
      frames.depth[k].forEach((d, j) => { if (mark[j]) all.push(d); });
    }
    depthScale = range(all, 0);
  }
  function depthColor(d) {
    const [lo, hi] = depthScale;
    if (data.depth_band_m && (d < lo || d > hi)) return "#000";
    const u = Math.min(1, Math.max(0, (d - lo) / (hi - lo)));
    const hue = 220 - 220 * u;
    return "hsl(" + hue.toFixed(0) + ",80%,45%)";
  }
  function colouredSegments(g, xs, ys, ds, mark, sx, sy) {
    for (let j = 0; j + 1 < xs.length; j++) {
      if (!(mark[j] && mark[j + 1])) continue;
      el("line", {
        x1: sx(xs[j]).toFixed(1), y1: sy(ys[j]).toFixed(1), x2: sx(xs[j + 1]).toFixed(1), y2: sy(ys[j + 1]).toFixed(1),
        stroke: depthColor(0.5 * (ds[j] + ds[j + 1])), "stroke-width": 4, "stroke-linecap": "round",
      }, g);
    }
  }

  const views = {};

  function drawPlan() {
    const holder = document.getElementById("plan-plot");
    const width = Math.max(200, Math.floor(holder.clientWidth));
    const xs = data.track.x.slice(), ys = data.track.y.slice();
    for (let k = 0; k < nFrames; k++) { xs.push(...frames.x[k]); ys.push(...frames.y[k]); }
    let xr = range(xs, 0.04), yr = range(ys, 0.04);
    // Equal scales: widen the narrower range to the plot's aspect.
    const height = Math.round(Math.min(520, Math.max(240, width * 0.7)));
    const pw = width - 74, ph = height - 48;
    const per = Math.max((xr[1] - xr[0]) / pw, (yr[1] - yr[0]) / ph);
    const cx = (xr[0] + xr[1]) / 2, cy = (yr[0] + yr[1]) / 2;
    xr = [cx - (per * pw) / 2, cx + (per * pw) / 2];
    yr = [cy - (per * ph) / 2, cy + (per * ph) / 2];
    const { svg } = newSvg(holder, height);
    const ax = axes(svg, width, height, xr, yr, { xLabel: "east (m)", yLabel: "north (m)", yDown: false });
    el("polyline", { points: points(data.track.x, data.track.y, ax.sx, ax.sy), fill: "none", stroke: "#9ab", "stroke-width": 1.5, id: "plan-track" }, svg);
    const cable = el("polyline", { fill: "none", stroke: "#777", "stroke-width": 1.5, id: "plan-cable" }, svg);
    const marks = el("g", { id: "plan-array" }, svg);
    const vessel = el("circle", { r: 5, fill: "#1f77b4", stroke: "#fff", "stroke-width": 1.5, id: "plan-vessel" }, svg);
    views.plan = { ax: ax, cable: cable, marks: marks, vessel: vessel };
  }

  function drawElevation() {
    const holder = document.getElementById("elevation-plot");
    const width = Math.max(200, Math.floor(holder.clientWidth));
    const height = Math.round(Math.min(340, Math.max(220, width * 0.45)));
    const ss = [], ds = [];
    for (let k = 0; k < nFrames; k++) { ss.push(...frames.s[k]); ds.push(...frames.depth[k]); }
    if (data.depth_band_m) ds.push(...data.depth_band_m);
    ds.push(0);
    const { svg } = newSvg(holder, height);
    const ax = axes(svg, width, height, range(ss, 0.02), range(ds, 0.05), { xLabel: "distance along the cable from the tow point (m)", yLabel: "depth (m)", yDown: true });
    if (data.depth_band_m) {
      for (const d of data.depth_band_m) el("line", { x1: ax.m.left, x2: ax.m.left + ax.w, y1: ax.sy(d), y2: ax.sy(d), class: "band" }, svg);
    }
    const cable = el("polyline", { fill: "none", stroke: "#777", "stroke-width": 1.5, id: "elevation-cable" }, svg);
    const marks = el("g", { id: "elevation-array" }, svg);
    views.elevation = { ax: ax, cable: cable, marks: marks };
  }

  function legend(id, lines) {
    const box = document.getElementById(id);
    box.textContent = "";
    for (const l of lines) {
      const s = document.createElement("span");
      const i = document.createElement("i");
      i.style.borderColor = l.color;
      if (l.dashed) i.className = "dashed";
      s.appendChild(i);
      s.appendChild(document.createTextNode(l.label));
      box.appendChild(s);
    }
  }

  function drawPanel(p) {
    const holder = document.getElementById(p.id + "-plot");
    document.getElementById(p.id + "-title").textContent = p.title;
    const width = Math.max(200, Math.floor(holder.clientWidth));
    const height = Math.round(Math.min(300, Math.max(200, width * 0.42)));
    const ts = [0], vs = [];
    for (const l of p.lines) { ts.push(...l.t); vs.push(...l.v); }
    for (const b of p.bands) vs.push(b.value);
    if (nFrames) ts.push(frames.t[nFrames - 1]);
    const { svg } = newSvg(holder, height);
    const ax = axes(svg, width, height, range(ts, 0), range(vs, 0.06), { xLabel: "time (s)", yLabel: p.y_label, yDown: p.y_down });
    const used = [];
    for (const b of p.bands) {
      const y = ax.sy(b.value);
      el("line", { x1: ax.m.left, x2: ax.m.left + ax.w, y1: y, y2: y, class: "band" }, svg);
      // Labels of bands close together go to opposite ends.
      const left = used.some((u) => Math.abs(u - y) < 14);
      used.push(y);
      text(svg, left ? ax.m.left + 4 : ax.m.left + ax.w - 4, y - 4, b.label, { "text-anchor": left ? "start" : "end", class: "band-label" });
    }
    for (const l of p.lines) {
      const a = { points: points(l.t, l.v, ax.sx, ax.sy), fill: "none", stroke: l.color, "stroke-width": 1.6 };
      if (l.dashed) a["stroke-dasharray"] = "5 4";
      el("polyline", a, svg);
    }
    if (data.worst.length) {
      const x = ax.sx(data.worst[0].t);
      el("line", { x1: x, x2: x, y1: ax.m.top, y2: ax.m.top + ax.h, stroke: "#c62828", "stroke-width": 1, "stroke-dasharray": "2 3", class: "worst-mark" }, svg);
    }
    const cursor = el("line", { y1: ax.m.top, y2: ax.m.top + ax.h, class: "cursor", id: p.id + "-cursor" }, svg);
    svg.addEventListener("click", (ev) => {
      const r = svg.getBoundingClientRect();
      const u = Math.min(1, Math.max(0, (ev.clientX - r.left - ax.m.left) / ax.w));
      const span = range(ts, 0);
      goTo(span[0] + u * (span[1] - span[0]));
    });
    legend(p.id + "-legend", p.lines);
    views[p.id] = { ax: ax, cursor: cursor };
  }

  function drawAll() {
    setDepthScale();
    drawPlan();
    drawElevation();
    for (const p of data.panels) drawPanel(p);
    const lg = document.getElementById("plan-legend");
    lg.textContent = "";
    const s = document.createElement("span");
    const ramp = document.createElement("i");
    ramp.className = "ramp";
    ramp.style.background = "linear-gradient(to right, " + [0, 0.25, 0.5, 0.75, 1].map((u) => depthColor(depthScale[0] + u * (depthScale[1] - depthScale[0]))).join(",") + ")";
    s.appendChild(document.createTextNode(data.highlight_label + " depth " + fmt(depthScale[0], 1) + " m"));
    s.appendChild(ramp);
    s.appendChild(document.createTextNode(fmt(depthScale[1], 1) + " m" + (data.depth_band_m ? " (the band; black outside it)" : "")));
    lg.appendChild(s);
    show(current);
  }

  function show(k) {
    if (!nFrames) { document.body.dataset.frame = "none"; return; }
    current = Math.max(0, Math.min(nFrames - 1, k));
    const mark = highlighted(current);
    const x = frames.x[current], y = frames.y[current], s = frames.s[current], d = frames.depth[current];
    const p = views.plan;
    p.cable.setAttribute("points", points(x, y, p.ax.sx, p.ax.sy));
    p.marks.textContent = "";
    colouredSegments(p.marks, x, y, d, mark, p.ax.sx, p.ax.sy);
    p.vessel.setAttribute("cx", p.ax.sx(x[0]).toFixed(1));
    p.vessel.setAttribute("cy", p.ax.sy(y[0]).toFixed(1));
    const e = views.elevation;
    e.cable.setAttribute("points", points(s, d, e.ax.sx, e.ax.sy));
    e.marks.textContent = "";
    colouredSegments(e.marks, s, d, d, mark, e.ax.sx, e.ax.sy);
    const t = frames.t[current];
    for (const panel of data.panels) {
      const v = views[panel.id];
      const cx = v.ax.sx(t).toFixed(1);
      v.cursor.setAttribute("x1", cx);
      v.cursor.setAttribute("x2", cx);
    }
    const slider = document.getElementById("slider");
    slider.value = current;
    document.getElementById("clock").textContent = "t = " + fmt(t, 1) + " s of " + fmt(frames.t[nFrames - 1], 1) + " s";
    document.body.dataset.frame = String(current);
  }

  function nearestFrame(t) {
    let best = 0;
    for (let k = 1; k < nFrames; k++) if (Math.abs(frames.t[k] - t) < Math.abs(frames.t[best] - t)) best = k;
    return best;
  }
  function goTo(t) { stop(); show(nearestFrame(t)); }
  function stop() {
    if (timer !== null) clearInterval(timer);
    timer = null;
    document.getElementById("play").textContent = "Play";
  }
  function play() {
    if (current >= nFrames - 1) show(0);
    document.getElementById("play").textContent = "Pause";
    timer = setInterval(() => {
      if (current >= nFrames - 1) { stop(); return; }
      show(current + 1);
    }, 1000 / 20);
  }

  function header() {
    document.getElementById("title").textContent = data.title;
    const sub = document.getElementById("subtitle");
    sub.textContent = data.subtitle;
    if (data.verdict !== null && data.verdict !== undefined) {
      const v = document.createElement("span");
      v.className = data.verdict ? "verdict-pass" : "verdict-fail";
      v.textContent = (data.verdict ? " passed" : " failed");
      sub.appendChild(v);
    }
    const facts = document.getElementById("facts");
    for (const [k, v] of data.facts) {
      const d = document.createElement("div");
      const dt = document.createElement("dt");
      const dd = document.createElement("dd");
      dt.textContent = k;
      dd.textContent = v;
      d.appendChild(dt);
      d.appendChild(dd);
      facts.appendChild(d);
    }
    const worst = document.getElementById("worst");
    data.worst.forEach((w, i) => {
      const b = document.createElement("button");
      b.type = "button";
      b.className = "worst";
      b.textContent = (i === 0 ? "worst: " : "") + w.label + " at " + fmt(w.t, 0) + " s";
      b.addEventListener("click", () => goTo(w.t));
      worst.appendChild(b);
    });
  }

  function cell(tr, s, cls) {
    const td = document.createElement("td");
    td.textContent = s;
    if (cls) td.className = cls;
    tr.appendChild(td);
  }
  function tables() {
    if (data.checks.length) {
      document.getElementById("checks-panel").hidden = false;
      const body = document.querySelector("#checks tbody");
      for (const c of data.checks) {
        const tr = document.createElement("tr");
        tr.dataset.check = c.name;
        if (!c.passed) tr.className = "fail";
        const d = c.unit === "N" ? 0 : 2;
        cell(tr, c.name.replace(/_/g, " "));
        cell(tr, fmt(c.limit, d) + " " + c.unit, "num");
        cell(tr, fmt(c.value, d) + " " + c.unit, "num");
        cell(tr, fmt(c.margin, d) + " " + c.unit, "num");
        cell(tr, c.passed ? "passed" : "missed");
        body.appendChild(tr);
      }
    }
    if (data.ensemble) {
      const e = data.ensemble;
      document.getElementById("ensemble-panel").hidden = false;
      document.getElementById("ensemble-summary").textContent =
        e.passed + " of " + e.runs + " runs held every band: " + fmt((100 * e.passed) / Math.max(1, e.runs), 1) +
        " % (95 % interval " + fmt(100 * e.interval_95[0], 1) + " to " + fmt(100 * e.interval_95[1], 1) + " %); " +
        e.straight_breaks + " run(s) break a band on their own straight tow." +
        (e.shown_run !== null ? " The cable drawn is run " + e.shown_run + "'s." : "");
      const body = document.querySelector("#worst-runs tbody");
      for (const [run, band, miss] of e.worst_runs) {
        const tr = document.createElement("tr");
        cell(tr, String(run));
        cell(tr, band.replace(/_/g, " "));
        cell(tr, fmt(miss, 2), "num");
        body.appendChild(tr);
      }
      if (!e.worst_runs.length) {
        const tr = document.createElement("tr");
        cell(tr, "every run held");
        body.appendChild(tr);
      }
    }
  }

  // Panels beyond the page's own (the winch's scope): a section each, after the tension's.
  let after = document.getElementById("tension-panel");
  for (const p of data.panels) {
    if (document.getElementById(p.id + "-plot")) continue;
    const sec = document.createElement("section");
    sec.className = "panel";
    sec.id = p.id + "-panel";
    for (const [tag, suffix, cls] of [["h2", "-title", ""], ["div", "-plot", "plot"], ["div", "-legend", "legend"]]) {
      const e = document.createElement(tag);
      e.id = p.id + suffix;
      if (cls) e.className = cls;
      sec.appendChild(e);
    }
    after.after(sec);
    after = sec;
  }
  header();
  tables();
  // Without frames there is no cable to animate: the player and the cable's views go.
  if (!nFrames) for (const id of ["controls", "plan-panel", "elevation-panel"]) document.getElementById(id).hidden = true;
  const slider = document.getElementById("slider");
  slider.max = String(Math.max(0, nFrames - 1));
  slider.addEventListener("input", () => { stop(); show(Number(slider.value)); });
  document.getElementById("play").addEventListener("click", () => (timer === null ? play() : stop()));
  drawAll();
  let pending = null;
  window.addEventListener("resize", () => {
    clearTimeout(pending);
    pending = setTimeout(drawAll, 100);
  });
})();
