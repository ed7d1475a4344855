// The pilot station's page: frames in over a WebSocket, drawn as SVG; keys and a
// gamepad out. No library, no build step. The server sends a frame only while the page
// answers the ones it has drawn (`ack`, sent from requestAnimationFrame): a hidden tab
// draws nothing, answers nothing, and is sent nothing more.
"use strict";

const SVGNS = "http://www.w3.org/2000/svg";
const params = new URLSearchParams(location.search);
const station = (window.station = {
  last: null, // the latest frame
  fp: null, // the latest footprint view
  ground: null,
  drawn: 0, // frames drawn
  drawMs: undefined, // the time a frame takes to draw (moving average)
  fps: 0,
  labels: [], // the footprint's line labels as drawn: {kind, text, value_deg}
  gamepad: null,
});
let ws = null;
let pending = null;
let scheduled = false;
let fpDirty = false;
let view = null; // the footprint panel's extents in km (kept steady between footprints)
let groundDrawn = -1e9;
const fpsTimes = [];

// ------------------------------------------------------------------ helpers
function el(tag, attrs, parent) {
  const e = document.createElementNS(SVGNS, tag);
  for (const k in attrs || {}) e.setAttribute(k, attrs[k]);
  if (parent) parent.appendChild(e);
  return e;
}
function $(id) {
  return document.getElementById(id);
}
function fmt(v, digits = 0) {
  if (Math.abs(v) < 0.5 * Math.pow(10, -digits)) v = 0; // no "-0"
  return v.toLocaleString("en-US", { minimumFractionDigits: digits, maximumFractionDigits: digits });
}
function niceStep(span, count) {
  const raw = span / Math.max(count, 1);
  const p = Math.pow(10, Math.floor(Math.log10(raw)));
  for (const m of [1, 2, 5, 10]) if (m * p >= raw) return m * p;
  return 10 * p;
}
function clear(svg) {
  while (svg.firstChild) svg.removeChild(svg.firstChild);
}
// each drawing's size, measured once (and again after a resize): measuring after a
// change to the page forces a layout, several a frame otherwise
const sizes = new Map();
function size(svg) {
  let wh = sizes.get(svg);
  if (!wh) {
    const r = svg.getBoundingClientRect();
    wh = [Math.max(r.width, 10), Math.max(r.height, 10)];
    if (r.width > 0) sizes.set(svg, wh);
  }
  return wh;
}
// text and markup set only when they change (the same text set again still costs a
// style pass)
function setText(e, text) {
  if (e.textContent !== text) e.textContent = text;
}
function setHTML(e, html) {
  if (e.__html !== html) {
    e.innerHTML = html;
    e.__html = html;
  }
}

// ------------------------------------------------------------------ the socket
function connect() {
  const q = new URLSearchParams();
  if (params.get("token")) q.set("token", params.get("token"));
  if (params.get("role")) q.set("role", params.get("role"));
  const proto = location.protocol === "https:" ? "wss:" : "ws:";
  ws = new WebSocket(`${proto}//${location.host}/ws?${q}`);
  ws.onmessage = (ev) => {
    const m = JSON.parse(ev.data);
    if (m.type === "error") return overlay(m.text);
    if (m.type !== "frame") return;
    if (m.footprint) {
      station.fp = m.footprint;
      fpDirty = true;
    }
    if (m.ground) station.ground = m.ground;
    pending = m;
    if (!scheduled) {
      scheduled = true;
      requestAnimationFrame(draw);
    }
  };
  ws.onclose = () => {
    if (!station.left) overlay("disconnected from the station: reload the page to join again");
  };
}
function send(obj) {
  if (ws && ws.readyState === WebSocket.OPEN) ws.send(JSON.stringify(obj));
}
function overlay(text) {
  const o = $("overlay");
  o.textContent = text;
  o.hidden = false;
}

function draw(now) {
  scheduled = false;
  const f = pending;
  if (!f) return;
  const t0 = performance.now();
  station.last = f;
  // each part's time (ms, moving average) in station.prof: where a slow page spends it
  const P = (station.prof = station.prof || {});
  const tm = (k, fn) => {
    const a = performance.now();
    fn();
    P[k] = 0.9 * (P[k] || 0) + 0.1 * (performance.now() - a);
  };
  tm("header", () => drawHeader(f));
  tm("inst", () => drawInstruments(f));
  tm("warn", () => drawWarnings(f));
  tm("fp", () => { if (fpDirty || f.marks) drawFootprint(f, fpDirty); });
  // the map: at each new footprint, and its vehicle once a second in between
  if (station.ground && (fpDirty || now - groundDrawn > 1000)) {
    tm("ground", () => drawGround(f));
    groundDrawn = now;
  }
  fpDirty = false;
  station.drawn += 1;
  fpsTimes.push(now);
  while (fpsTimes.length && now - fpsTimes[0] > 2000) fpsTimes.shift();
  station.fps = fpsTimes.length > 1 ? (1000 * (fpsTimes.length - 1)) / (now - fpsTimes[0]) : 0;
  const ms = performance.now() - t0;
  station.drawMs = station.drawMs === undefined ? ms : 0.9 * station.drawMs + 0.1 * ms;
  send({ t: "ack", seq: f.seq });
}

// ------------------------------------------------------------------ header, warnings
function drawHeader(f) {
  setText($("scenario"), f.scenario || "…");
  setText($("session"), `session ${f.session}`);
  const role = $("role");
  setText(role, f.role);
  if (role.className !== "badge " + f.role) role.className = "badge " + f.role;
  setText($("me"), f.me + (f.observer ? " (observer)" : ""));
  setText($("holder"), `control: ${f.holder || "nobody"}`);
  const s = f.state;
  setText($("phase"), s ? `phase ${s.phase}` + (s.paused ? " · PAUSED" : "") : "");
  const st = f.status;
  setText($("clock"), s
    ? `T+ ${fmt(s.t_s, 1)} s` + (st ? ` · ×${fmt(st.real_time_factor, 2)} ${st.clock}` : "")
    : "");
  const sv = f.server;
  setText($("linkinfo"),
    `frames ${fmt(station.fps, 1)}/s of ${fmt(sv.frame_hz)} · held ${sv.held}` +
    (station.drawMs !== undefined ? ` · draw ${fmt(station.drawMs)} ms` : "") +
    ` · tabs ${sv.tabs}`);
}

function segs(parent, line) {
  for (const [text, style] of line) {
    const sp = document.createElement("span");
    sp.textContent = text;
    if (style) sp.className = "s-" + style;
    parent.appendChild(sp);
  }
}

let warned = "";
function drawWarnings(f) {
  const key = JSON.stringify([f.miss, f.command && [f.command.mode, f.command.reason, f.command.detail, f.command.reachable], f.warnings]);
  if (key === warned) return;
  warned = key;
  const miss = $("miss");
  miss.textContent = "";
  for (const line of f.miss) {
    const d = document.createElement("div");
    segs(d, line);
    miss.appendChild(d);
  }
  const c = f.command;
  $("guidance").textContent = c
    ? `guidance (${c.mode}): ${c.reason ? c.reason.replace(/_/g, " ") : "steering"}` +
      (c.detail ? ` — ${c.detail}` : "") +
      (c.reachable ? " · destination reachable" : "")
    : "guidance: no command yet";
  const ul = $("warnings");
  ul.textContent = "";
  for (const [level, text] of f.warnings) {
    const li = document.createElement("li");
    li.className = level;
    li.textContent = text;
    ul.appendChild(li);
  }
}

// ------------------------------------------------------------------ instruments
function tape(svg, value, step, labelEvery, span, fmtLabel, readout) {
  clear(svg);
  const [w, h] = size(svg);
  svg.setAttribute("viewBox", `0 0 ${w} ${h}`);
  const px = h / span; // px per unit
  const lo = value - span / 2;
  const first = Math.ceil(lo / step) * step;
  for (let v = first; v <= value + span / 2; v += step) {
    const y = h / 2 - (v - value) * px;
    const major = Math.abs(v / labelEvery - Math.round(v / labelEvery)) < 1e-6;
    el("line", { x1: w - (major ? 18 : 9), x2: w, y1: y, y2: y, stroke: "#8b949e" }, svg);
    if (major) {
      const t = el("text", { x: w - 22, y: y + 4, "text-anchor": "end", fill: "#c9d1d9", "font-size": 12 }, svg);
      t.textContent = fmtLabel(v);
      t.setAttribute("class", "tick");
      t.setAttribute("data-value", v);
    }
  }
  el("rect", { x: 2, y: h / 2 - 13, width: w - 4, height: 26, fill: "#000", stroke: "#e6edf3" }, svg);
  const r = el("text", { x: w / 2, y: h / 2 + 6, "text-anchor": "middle", fill: "#fff", "font-size": 16, "font-weight": "bold" }, svg);
  r.textContent = readout;
  r.setAttribute("class", "readout");
  return r;
}

const peaks = {};
function peakOf(name, value, t) {
  const p = peaks[name];
  if (!p || t < p.t) peaks[name] = { v: value, t };
  else if (value > p.v) peaks[name] = { v: value, t };
  else p.t = t;
  return peaks[name].v;
}

function meter(box, value, limit, fullScale, text, peak) {
  const svg = box.querySelector("svg");
  clear(svg);
  const [w, h] = size(svg);
  svg.setAttribute("viewBox", `0 0 ${w} ${h}`);
  el("rect", { x: 0, y: 0, width: w, height: h, fill: "#0b0e13", stroke: "#30363d" }, svg);
  // without a limit, the scale is the peak so far
  const top = limit ? Math.max(limit * fullScale, peak) : Math.max(peak * 1.25, 1e-9);
  const frac = Math.max(0, Math.min(1, value / top));
  const colour = !limit ? "#58a6ff" : value < 0.8 * limit ? "#3fb950" : value <= limit ? "#d29922" : "#f85149";
  el("rect", { x: 1, y: 1, width: Math.max(0, frac * (w - 2)), height: h - 2, fill: colour }, svg);
  if (limit) {
    const x = (limit / top) * w;
    el("line", { x1: x, x2: x, y1: -2, y2: h + 2, stroke: "#fff", "stroke-width": 2 }, svg);
    const near = (0.9 * limit / top) * w;
    el("line", { x1: near, x2: near, y1: 0, y2: h, stroke: "#fff", "stroke-dasharray": "2,2", "stroke-opacity": 0.6 }, svg);
  }
  const xp = (peak / top) * w;
  el("path", { d: `M${xp - 4},0 h8 l-4,6 z`, fill: "#e6edf3", class: "peak" }, svg);
  setHTML(box.querySelector(".m-text"), text);
}

function bugs(box, lo, hi, flown, cmd, rec, digits, signed) {
  const svg = box.querySelector("svg");
  clear(svg);
  const [w, h] = size(svg);
  svg.setAttribute("viewBox", `0 0 ${w} ${h}`);
  const pad = 14;
  const X = (v) => pad + ((Math.max(lo, Math.min(hi, v)) - lo) / (hi - lo || 1)) * (w - 2 * pad);
  const mid = h / 2;
  el("line", { x1: pad, x2: w - pad, y1: mid, y2: mid, stroke: "#8b949e" }, svg);
  const step = niceStep(hi - lo, 6);
  for (let v = Math.ceil(lo / step) * step; v <= hi + 1e-9; v += step) {
    el("line", { x1: X(v), x2: X(v), y1: mid - 4, y2: mid + 4, stroke: "#8b949e" }, svg);
    const t = el("text", { x: X(v), y: h - 1, "text-anchor": "middle", fill: "#8b949e", "font-size": 9 }, svg);
    t.textContent = (signed && v > 0 ? "+" : "") + fmt(v) + "°";
  }
  if (rec !== null && rec !== undefined) {
    const x = X(rec);
    el("path", { d: `M${x},${mid - 6} l5,6 l-5,6 l-5,-6 z`, fill: "#3fb950", class: "bug-rec" }, svg);
  }
  if (cmd !== null && cmd !== undefined) {
    const x = X(cmd);
    el("path", { d: `M${x - 6},${mid - 13} h12 l-6,8 z`, fill: "#58a6ff", class: "bug-cmd" }, svg);
  }
  if (flown !== null && flown !== undefined) {
    const x = X(flown);
    el("path", { d: `M${x - 6},${mid + 13} h12 l-6,-8 z`, fill: "#ffffff", class: "bug-flown" }, svg);
  }
  const sg = (v) => (signed ? (v >= 0 ? "+" : "") : "") + fmt(v, digits) + "°";
  setHTML(box.querySelector(".m-text"),
    flown === null || flown === undefined
      ? ""
      : `flown <b>${sg(flown)}</b> · cmd <b class="k cmd">${sg(cmd)}</b>` +
        (rec !== null && rec !== undefined ? ` · rec <b class="k rec">${sg(rec)}</b>` : ""));
}

function drawInstruments(f) {
  const s = f.state;
  const L = f.limits;
  if (!s) return;
  const altKm = s.alt_m / 1000;
  const r = tape($("alt-tape"), altKm, 2, 10, 60, (v) => fmt(v), fmt(altKm, 1));
  r.setAttribute("id", "alt-readout");
  r.setAttribute("data-t-ns", s.t_ns);
  r.setAttribute("data-alt-m", s.alt_m);
  setText($("alt-ft"), `${fmt(s.alt_m / 0.3048)} ft`);
  tape($("speed-tape"), s.speed_mps, 100, 500, 3000, (v) => fmt(v), fmt(s.speed_mps));
  setText($("speed-mph"), `${fmt(s.speed_mps / 0.44704)} mph`);
  setText($("gamma"), `${s.fpa_deg >= 0 ? "+" : ""}${fmt(s.fpa_deg, 2)}°`);
  setText($("heading"), `${fmt(s.heading_deg, 1)}°`);
  setText($("togo"), s.range_to_go_m === null ? "no destination" : `${fmt(s.range_to_go_m / 1000)} km`);
  setText($("range"), `${fmt(s.range_m / 1000)} km flown`);
  setText($("heatload"), `${fmt(s.heat_load_jpm2 / 1e7, 2)} kJ/cm²`);
  setText($("dragbody"), L.drag_body ? (s.drag_body_attached ? "towed (j drops it)" : "dropped") : "none");
  const lt = f.load_time;
  const pl = peakOf("load", s.load_g, s.t_s);
  meter(
    $("load-meter"), s.load_g, L.load_g, 1.25,
    `<b>${fmt(s.load_g, 1)} g</b> / limit ${L.load_g} g · peak ${fmt(pl, 1)} g · near (≥90 %) ${fmt(lt.near_s, 1)} s` +
      (lt.over_s > 0 ? ` · <span class="s-alert">over ${fmt(lt.over_s, 1)} s</span>` : " · over 0.0 s"),
    pl
  );
  const q = s.heat_rate_wpm2 / 1e4;
  const pq = peakOf("heat", s.heat_rate_wpm2, s.t_s);
  meter(
    $("heat-meter"), s.heat_rate_wpm2, L.heat_wpm2, 1.25,
    `<b>${fmt(q, 1)} W/cm²</b>` + (L.heat_wpm2 ? ` / limit ${fmt(L.heat_wpm2 / 1e4)} W/cm²` : " (no limit)") +
      ` · peak ${fmt(pq / 1e4, 1)}`,
    pq
  );
  const pt = peakOf("temp", s.rad_eq_temp_k, s.t_s);
  meter(
    $("temp-meter"), s.rad_eq_temp_k, L.temp_k, 1.1,
    `<b>${fmt(s.rad_eq_temp_k)} K</b>` + (L.temp_k ? ` / ${fmt(L.temp_k)} K at the heat limit` : " (no limit)") +
      ` · peak ${fmt(pt)} · heat sink ${fmt(s.heatsink_temp_k)} K`,
    pt
  );
  const c = f.command;
  bugs($("alpha-scale"), L.alpha_range_deg[0], L.alpha_range_deg[1], s.alpha_deg, s.alpha_cmd_deg, c ? c.alpha_deg : null, 1, false);
  bugs($("bank-scale"), -L.bank_max_deg, L.bank_max_deg, s.bank_deg, s.bank_cmd_deg, c ? c.bank_deg : null, 1, true);
}

// ------------------------------------------------------------------ the footprint
function extentsOf(fp) {
  const xs = [], ys = [];
  const add = (p) => { if (p) { xs.push(p[0]); ys.push(p[1]); } };
  fp.points.forEach(add);
  fp.boundary.forEach(add);
  add(fp.destination);
  add(fp.current);
  if (!xs.length) return null;
  return [Math.min(...xs), Math.max(...xs), Math.min(...ys), Math.max(...ys)];
}

function steadyView(e) {
  // keep the view while the footprint sits well inside it: the picture does not jump
  // at every footprint, only when the area leaves the view or shrinks to a part of it
  if (view) {
    const [x0, x1, y0, y1] = view;
    const inside = e[0] >= x0 && e[1] <= x1 && e[2] >= y0 && e[3] <= y1;
    const big = (e[1] - e[0]) > 0.55 * (x1 - x0) && (e[3] - e[2]) > 0.55 * (y1 - y0);
    if (inside && big) return view;
  }
  const px = Math.max((e[1] - e[0]) * 0.12, 5), py = Math.max((e[3] - e[2]) * 0.15, 5);
  view = [e[0] - px, e[1] + px, e[2] - py, e[3] + py];
  return view;
}

function transformFor(svg, v) {
  const [w, h] = size(svg);
  // the legend's column on the right when the panel is wide enough for it
  const m = { l: 58, r: w > 700 ? 256 : 12, t: 26, b: 40 };
  const W = w - m.l - m.r, H = h - m.t - m.b;
  let sx = W / (v[1] - v[0]), sy = H / (v[3] - v[2]);
  let stretch = 1;
  // equal distances on both axes unless the area would be a sliver: then the
  // crossrange is stretched, and the picture says by how much
  if (sy > sx) {
    stretch = Math.min(sy / sx, Math.max(1, (0.6 * H) / ((v[3] - v[2]) * sx)));
    stretch = stretch < 1.15 ? 1 : stretch;
    sy = sx * stretch;
  } else {
    sx = sy;
  }
  const cx = (v[0] + v[1]) / 2, cy = (v[2] + v[3]) / 2;
  const ox = m.l + W / 2, oy = m.t + H / 2;
  return {
    w, h, m, sx, sy, stretch,
    X: (x) => ox + (x - cx) * sx,
    Y: (y) => oy - (y - cy) * sy,
    x0: cx - W / 2 / sx, x1: cx + W / 2 / sx, y0: cy - H / 2 / sy, y1: cy + H / 2 / sy,
  };
}

function pathOf(T, pts, close) {
  let d = "";
  for (const p of pts) if (p) d += (d ? "L" : "M") + T.X(p[0]).toFixed(1) + "," + T.Y(p[1]).toFixed(1);
  return d && close ? d + "Z" : d;
}

function axes(svg, T, unitNote) {
  const g = el("g", { class: "axes" }, svg);
  const sx = niceStep(T.x1 - T.x0, 8), sy = niceStep(T.y1 - T.y0, 6);
  for (let x = Math.ceil(T.x0 / sx) * sx; x <= T.x1; x += sx) {
    el("line", { x1: T.X(x), x2: T.X(x), y1: T.m.t, y2: T.h - T.m.b, stroke: "#21262d" }, g);
    const t = el("text", { x: T.X(x), y: T.h - T.m.b + 14, "text-anchor": "middle", fill: "#8b949e", "font-size": 11 }, g);
    t.textContent = fmt(x);
  }
  for (let y = Math.ceil(T.y0 / sy) * sy; y <= T.y1; y += sy) {
    el("line", { x1: T.m.l, x2: T.w - T.m.r, y1: T.Y(y), y2: T.Y(y), stroke: "#21262d" }, g);
    const t = el("text", { x: T.m.l - 6, y: T.Y(y) + 4, "text-anchor": "end", fill: "#8b949e", "font-size": 11 }, g);
    t.textContent = fmt(y);
  }
  const xl = el("text", { x: T.m.l + (T.w - T.m.l - T.m.r) / 2, y: T.h - 8, "text-anchor": "middle", fill: "#c9d1d9", "font-size": 12 }, g);
  xl.textContent = "downrange along the ground track (km) →";
  const yl = el("text", { x: 14, y: T.m.t + (T.h - T.m.t - T.m.b) / 2, "text-anchor": "middle", fill: "#c9d1d9", "font-size": 12,
    transform: `rotate(-90 14 ${T.m.t + (T.h - T.m.t - T.m.b) / 2})` }, g);
  yl.textContent = "crossrange, left of track + (km)" + unitNote;
}

function scaleBar(svg, T, x, y) {
  const km = niceStep((T.x1 - T.x0) / 3, 1);
  const g = el("g", { class: "scalebar" }, svg);
  const len = km * T.sx;
  el("path", { d: `M${x},${y - 5} v5 h${len} v-5`, stroke: "#e6edf3", fill: "none", "stroke-width": 2 }, g);
  const t = el("text", { x: x + len / 2, y: y - 8, "text-anchor": "middle", fill: "#e6edf3", "font-size": 11 }, g);
  t.textContent = `${fmt(km)} km`;
  if (T.stretch !== 1) {
    const kmy = niceStep((T.y1 - T.y0) / 6, 1);
    const ly = kmy * T.sy;
    el("path", { d: `M${x + len + 28},${y} h5 v${-ly} h-5`, stroke: "#d29922", fill: "none", "stroke-width": 2 }, g);
    const ty = el("text", { x: x + len + 38, y: y - ly / 2 + 4, fill: "#d29922", "font-size": 11 }, g);
    ty.textContent = `${fmt(kmy)} km across`;
  }
}

// a label's box from the font's metrics (a canvas measures text without laying out
// the page; getBBox on each try would force a layout per try)
const measure = document.createElement("canvas").getContext("2d");
function textBox(text, x, y, fs, bold) {
  measure.font = `${bold ? "bold " : ""}${fs}px "DejaVu Sans", Arial, sans-serif`;
  const w = measure.measureText(text).width;
  return { x0: x - w / 2 - 2, y0: y - fs * 0.8 - 1, x1: x + w / 2 + 2, y1: y + fs * 0.25 + 1 };
}
function overlaps(a, b) {
  return a.x0 < b.x1 && b.x0 < a.x1 && a.y0 < b.y1 && b.y0 < a.y1;
}

function placeLabels(svg, T, fp, taken) {
  // each line's label on its longest run, where its box overlaps no other label nor
  // marker and stays inside the plot: the middle first, then along the line, then
  // beside it; with no such place, at its first place in a smaller type
  const g = el("g", { class: "labels" }, svg);
  const boxes = taken.slice();
  const area = { x0: T.m.l, y0: T.m.t, x1: T.w - T.m.r, y1: T.h - T.m.b };
  const fractions = [0.5, 0.35, 0.65, 0.2, 0.8, 0.1, 0.9, 0.0, 1.0];
  // a rung between the two signs of σ: at its ends first, at the area's edge (Fig. 22)
  const atEnds = [0.0, 1.0, 0.08, 0.92, 0.16, 0.84, 0.5];
  const offsets = [[0, 0], [0, -9], [0, 9], [10, 0], [-10, 0], [0, -18], [0, 18]];
  station.labels = [];
  for (const line of fp.lines) {
    const run = line.runs.reduce((a, b) => (b.length > a.length ? b : a));
    const pts = run.map((i) => [T.X(fp.points[i][0]), T.Y(fp.points[i][1])]);
    const cum = [0];
    for (let k = 1; k < pts.length; k++) cum.push(cum[k - 1] + Math.hypot(pts[k][0] - pts[k - 1][0], pts[k][1] - pts[k - 1][1]));
    const at = (f) => {
      const s = f * cum[cum.length - 1];
      let k = 1;
      while (k < cum.length - 1 && cum[k] < s) k++;
      const seg = cum[k] - cum[k - 1] || 1, u = Math.max(0, Math.min(1, (s - cum[k - 1]) / seg));
      return [pts[k - 1][0] + u * (pts[k][0] - pts[k - 1][0]), pts[k - 1][1] + u * (pts[k][1] - pts[k - 1][1])];
    };
    const colour = line.kind === "alpha" ? "#58a6ff" : "#f0883e";
    let placed = null;
    for (const fs of [12, 11, 10]) {
      for (const f of line.label_at === "ends" ? atEnds : fractions) {
        const [x, y] = pts.length > 1 ? at(f) : pts[0];
        for (const [dx, dy] of offsets) {
          const b = textBox(line.label, x + dx, y + dy + 4, fs, true);
          const inside = b.x0 >= area.x0 && b.x1 <= area.x1 && b.y0 >= area.y0 && b.y1 <= area.y1;
          if (inside && !boxes.some((o) => overlaps(b, o))) {
            const t = el("text", { x: x + dx, y: y + dy + 4, "text-anchor": "middle", fill: colour, "font-size": fs, "font-weight": "bold",
              stroke: "#161b22", "stroke-width": 3, "paint-order": "stroke" }, g);
            t.textContent = line.label;
            placed = [t, b];
            break;
          }
        }
        if (placed) break;
      }
      if (placed) break;
    }
    if (!placed) {
      const [x, y] = pts.length > 1 ? at(0.5) : pts[0];
      const t = el("text", { x, y: y + 4, "text-anchor": "middle", fill: colour, "font-size": 9, stroke: "#161b22", "stroke-width": 3, "paint-order": "stroke" }, g);
      t.textContent = line.label;
      placed = [t, textBox(line.label, x, y + 4, 9, false)];
    }
    placed[0].setAttribute("class", "line-label " + line.kind);
    placed[0].setAttribute("data-value-deg", line.value_deg);
    boxes.push(placed[1]);
    station.labels.push({ kind: line.kind, text: line.label, value_deg: line.value_deg });
  }
}

function marker(svg, kind, p, T) {
  if (!p) return null;
  const x = T.X(p[0]), y = T.Y(p[1]);
  if (kind === "dest") {
    let d = "";
    for (let k = 0; k < 10; k++) {
      const r = k % 2 ? 5 : 12, a = (Math.PI / 5) * k - Math.PI / 2;
      d += (k ? "L" : "M") + (x + r * Math.cos(a)).toFixed(1) + "," + (y + r * Math.sin(a)).toFixed(1);
    }
    el("path", { d: d + "Z", fill: "#ff5c5c", stroke: "#000", "stroke-width": 1, class: "mark-dest" }, svg);
  } else if (kind === "current") {
    el("path", { d: `M${x - 9},${y} h18 M${x},${y - 9} v18`, stroke: "#000", "stroke-width": 6, class: "mark-current-halo" }, svg);
    el("path", { d: `M${x - 9},${y} h18 M${x},${y - 9} v18`, stroke: "#fff", "stroke-width": 3, class: "mark-current" }, svg);
  } else if (kind === "rec") {
    el("circle", { cx: x, cy: y, r: 10, fill: "none", stroke: "#3fb950", "stroke-width": 3, class: "mark-rec" }, svg);
  }
  return { x0: x - 12, y0: y - 12, x1: x + 12, y1: y + 12 };
}

function drawFootprint(f, fresh) {
  const svg = $("footprint");
  const fp = station.fp;
  if (!fp) return;
  const marks = f.marks || {};
  if (fresh || !station.fpT) {
    clear(svg);
    const e = extentsOf(fp);
    if (!e) return;
    const T = (station.fpT = transformFor(svg, steadyView(e)));
    svg.setAttribute("viewBox", `0 0 ${T.w} ${T.h}`);
    const clip = el("clipPath", { id: "plot" }, el("defs", {}, svg));
    el("rect", { x: T.m.l, y: T.m.t, width: T.w - T.m.l - T.m.r, height: T.h - T.m.t - T.m.b }, clip);
    const defs = svg.querySelector("defs");
    const pat = el("pattern", { id: "hatch", width: 6, height: 6, patternUnits: "userSpaceOnUse", patternTransform: "rotate(45)" }, defs);
    el("rect", { width: 6, height: 6, fill: "#6e7681", "fill-opacity": 0.35 }, pat);
    el("line", { x1: 0, y1: 0, x2: 0, y2: 6, stroke: "#c9d1d9", "stroke-width": 1.5, "stroke-opacity": 0.6 }, pat);
    axes(svg, T, T.stretch !== 1 ? ` — stretched ×${fmt(T.stretch, 1)}` : "");
    const g = el("g", { "clip-path": "url(#plot)" }, svg);
    fp.history.forEach((b, k) => {
      const op = (0.12 + 0.5 * (k + 1) / (fp.history.length + 1)).toFixed(2);
      el("path", { d: pathOf(T, b, true), fill: "none", stroke: "#9ecbff", "stroke-opacity": op, "stroke-width": 1, "stroke-dasharray": "4,3", class: "history" }, g);
    });
    if (fp.boundary.length) el("path", { d: pathOf(T, fp.boundary, true), fill: "#1f3b5c", "fill-opacity": 0.85, stroke: "none", class: "area" }, g);
    drawOver(g, T, fp);
    for (const line of fp.lines) {
      for (const run of line.runs) {
        const d = pathOf(T, run.map((i) => fp.points[i]), false);
        if (line.kind === "alpha") el("path", { d, fill: "none", stroke: "#58a6ff", "stroke-width": 1.6, class: "line-alpha" }, g);
        else el("path", { d, fill: "none", stroke: "#f0883e", "stroke-width": 1.3, "stroke-dasharray": "6,4", class: "line-bank" }, g);
      }
    }
    if (fp.boundary.length) el("path", { d: pathOf(T, fp.boundary, true), fill: "none", stroke: "#9ecbff", "stroke-width": 2, class: "outline" }, g);
    const taken = [marker(g, "dest", fp.destination, T), marker(g, "current", fp.current, T)].filter(Boolean);
    placeLabels(g, T, fp, taken);
    station.fpMarks = el("g", { class: "moving" }, g);
    scaleBar(svg, T, T.m.l + 14, T.h - T.m.b - 12);
    setText($("fp-note"), T.stretch !== 1 ? `NOT equal distances: crossrange stretched ×${fmt(T.stretch, 1)}` : "equal distances on both axes");
    setText($("fp-title"),
      `Footprint at T+${fmt(fp.t_s, 1)} s: where the vehicle can land (${fp.alphas_deg.length}×${fp.banks_deg.length} constant trims; ` +
      `density ×${fmt(fp.density_factor, 2)}; lecture Fig. 22)`);
    drawLegend(fp);
  }
  const T = station.fpT;
  const mg = station.fpMarks;
  clear(mg);
  marker(mg, "rec", marks.recommended, T);
  if (marks.vehicle) vehicle(mg, T, marks.vehicle);
}

function drawOver(g, T, fp) {
  // the trims that land over a limit: the grid's cells with such a corner, hatched
  // (one α: a hatched disc at each such landing)
  const na = fp.alphas_deg.length, nb = fp.banks_deg.length, P = fp.points, O = fp.over;
  if (na > 1) {
    for (let ia = 0; ia < na - 1; ia++) {
      for (let ib = 0; ib < nb - 1; ib++) {
        const q = [ia * nb + ib, ia * nb + ib + 1, (ia + 1) * nb + ib + 1, (ia + 1) * nb + ib];
        if (q.some((i) => !P[i]) || !q.some((i) => O[i])) continue;
        el("path", { d: pathOf(T, q.map((i) => P[i]), true), fill: "url(#hatch)", stroke: "none", class: "over" }, g);
      }
    }
  }
  P.forEach((p, i) => {
    if (p && O[i]) el("circle", { cx: T.X(p[0]), cy: T.Y(p[1]), r: na > 1 ? 2.5 : 6, fill: "url(#hatch)", stroke: "#8b949e", class: "over-point" }, g);
  });
}

function vehicle(g, T, p) {
  const x = T.X(p[0]), y = T.Y(p[1]);
  const inside = x >= T.m.l && x <= T.w - T.m.r && y >= T.m.t && y <= T.h - T.m.b;
  if (inside) {
    el("path", { d: `M${x + 12},${y} L${x - 8},${y - 7} L${x - 4},${y} L${x - 8},${y + 7} Z`, fill: "#e6edf3", stroke: "#000", class: "mark-vehicle" }, g);
  } else {
    // out of the view: said in its top corner on the vehicle's side, clear of the lines
    const left = x < T.m.l;
    const t = el("text", { x: left ? T.m.l + 6 : T.w - T.m.r - 6, y: T.m.t + 14, "text-anchor": left ? "start" : "end",
      fill: "#e6edf3", "font-size": 11, class: "mark-vehicle" }, g);
    const km = left ? T.x0 - p[0] : p[0] - T.x1;
    t.textContent = left ? `◀ vehicle ${fmt(km)} km back` : `vehicle ${fmt(km)} km on ▶`;
  }
}

function legendRow(box, svgInner, text) {
  const d = document.createElement("div");
  d.innerHTML = `<svg viewBox="0 0 26 12">${svgInner}</svg><span>${text}</span>`;
  box.appendChild(d);
}

function drawLegend(fp) {
  const box = $("fp-legend");
  box.textContent = "";
  legendRow(box, '<rect x="1" y="1" width="24" height="10" fill="#1f3b5c" stroke="#9ecbff"/>', "reachable area");
  legendRow(box, '<line x1="1" y1="6" x2="25" y2="6" stroke="#58a6ff" stroke-width="2"/>',
    fp.bank_only ? "constant α (the trim), σ from left to right" : "constant angle of attack α");
  legendRow(box, '<line x1="1" y1="6" x2="25" y2="6" stroke="#f0883e" stroke-width="2" stroke-dasharray="5,3"/>',
    fp.bank_only ? "constant |σ|: where the reversals land" : "constant roll angle σ");
  legendRow(box, '<rect x="1" y="1" width="24" height="10" fill="url(#hatch)" stroke="#8b949e"/>', "trims over the load or heat limit");
  legendRow(box, '<path d="M1,6 h24" stroke="#9ecbff" stroke-dasharray="4,3"/>', "earlier footprints (fading)");
  legendRow(box, '<path d="M13,0 L15,4 L19,4 L16,7 L17,11 L13,9 L9,11 L10,7 L7,4 L11,4 Z" fill="#ff5c5c"/>',
    "destination" + (fp.destination_inside === false ? " (OUT OF REACH)" : ""));
  legendRow(box, '<path d="M7,6 h12 M13,0 v12" stroke="#fff" stroke-width="3"/>', "where the trim flown lands");
  legendRow(box, '<circle cx="13" cy="6" r="5" fill="none" stroke="#3fb950" stroke-width="2.5"/>', "where the recommended trim lands");
  legendRow(box, '<path d="M21,6 L7,1 L10,6 L7,11 Z" fill="#e6edf3"/>', "vehicle, heading →");
  // the hatch pattern lives in the footprint's svg: the legend's swatch borrows it
}

// ------------------------------------------------------------------ the ground track
function drawGround(f) {
  const svg = $("groundmap");
  const gr = station.ground;
  clear(svg);
  const [w, h] = size(svg);
  svg.setAttribute("viewBox", `0 0 ${w} ${h}`);
  const pts = gr.track.concat(gr.boundary).concat([gr.destination, f.marks && f.marks.ground_vehicle]).filter(Boolean);
  if (!pts.length) return;
  let x0 = Math.min(...pts.map((p) => p[0])), x1 = Math.max(...pts.map((p) => p[0]));
  let y0 = Math.min(...pts.map((p) => p[1])), y1 = Math.max(...pts.map((p) => p[1]));
  const m = { l: 44, r: 10, t: 22, b: 22 };
  const W = w - m.l - m.r, H = h - m.t - m.b;
  const span = Math.max((x1 - x0) / W, (y1 - y0) / H, 1e-3) * 1.1; // km per px, equal
  const cx = (x0 + x1) / 2, cy = (y0 + y1) / 2;
  const T = {
    w, h, m, sx: 1 / span, sy: 1 / span, stretch: 1,
    X: (x) => m.l + W / 2 + (x - cx) / span,
    Y: (y) => m.t + H / 2 - (y - cy) / span,
    x0: cx - (W / 2) * span, x1: cx + (W / 2) * span, y0: cy - (H / 2) * span, y1: cy + (H / 2) * span,
  };
  const step = niceStep(T.x1 - T.x0, 6);
  for (let x = Math.ceil(T.x0 / step) * step; x <= T.x1; x += step) {
    el("line", { x1: T.X(x), x2: T.X(x), y1: m.t, y2: h - m.b, stroke: "#21262d" }, svg);
    const t = el("text", { x: T.X(x), y: h - 8, "text-anchor": "middle", fill: "#8b949e", "font-size": 10 }, svg);
    t.textContent = fmt(x);
  }
  for (let y = Math.ceil(T.y0 / step) * step; y <= T.y1; y += step) {
    el("line", { x1: m.l, x2: w - m.r, y1: T.Y(y), y2: T.Y(y), stroke: "#21262d" }, svg);
    const t = el("text", { x: m.l - 4, y: T.Y(y) + 3, "text-anchor": "end", fill: "#8b949e", "font-size": 10 }, svg);
    t.textContent = fmt(y);
  }
  if (gr.boundary.length) el("path", { d: pathOf(T, gr.boundary, true), fill: "#1f3b5c", stroke: "#9ecbff", "stroke-width": 1 }, svg);
  el("path", { d: pathOf(T, gr.track, false), fill: "none", stroke: "#e6edf3", "stroke-width": 2, class: "track" }, svg);
  marker(svg, "dest", gr.destination, T);
  if (f.marks && f.marks.ground_vehicle) {
    const p = f.marks.ground_vehicle;
    el("circle", { cx: T.X(p[0]), cy: T.Y(p[1]), r: 4, fill: "#ffd33d", stroke: "#000" }, svg);
  }
  const t = el("text", { x: w - m.r - 4, y: h - m.b - 6, "text-anchor": "end", fill: "#8b949e", "font-size": 10 }, svg);
  t.textContent = `equal distances · grid ${fmt(step)} km · ● vehicle`;
}

// ------------------------------------------------------------------ keys and gamepad
const KEYS = {
  ArrowUp: (e) => ({ action: "alpha", steps: e.shiftKey ? 5 : 1 }),
  ArrowDown: (e) => ({ action: "alpha", steps: e.shiftKey ? -5 : -1 }),
  ArrowRight: (e) => ({ action: "bank", steps: e.shiftKey ? 5 : 1 }),
  ArrowLeft: (e) => ({ action: "bank", steps: e.shiftKey ? -5 : -1 }),
  r: () => ({ action: "reverse" }),
  j: () => ({ action: "jettison" }),
  a: () => ({ action: "autopilot" }),
  p: () => ({ action: "pause" }),
  " ": () => ({ action: "pause" }),
  R: () => ({ action: "reset" }),
  t: () => ({ action: "take" }),
  h: () => ({ action: "hand_over" }),
};
document.addEventListener("keydown", (e) => {
  if (e.ctrlKey || e.altKey || e.metaKey) return;
  if (e.key === "q") {
    station.left = true;
    send({ t: "leave" });
    overlay("you left the session (q): reload the page to join again");
    return;
  }
  const k = KEYS[e.key];
  if (!k) return;
  e.preventDefault();
  send({ t: "key", ...k(e) });
});

const PAD = { deadband: 0.15, alphaRateDps: 4.0, bankRateDps: 20.0, reverse: 0, jettison: 1 };
let padPrev = [];
let padT = null;
function shaped(v) {
  const a = Math.abs(v);
  return a < PAD.deadband ? 0 : (Math.sign(v) * (a - PAD.deadband)) / (1 - PAD.deadband);
}
function pollGamepad() {
  const pads = navigator.getGamepads ? Array.from(navigator.getGamepads()).filter(Boolean) : [];
  const now = performance.now();
  const dt = padT === null ? 0 : Math.min((now - padT) / 1000, 0.25);
  padT = now;
  const gp = pads[0];
  const box = $("gamepad");
  if (!gp) {
    station.gamepad = null;
    setText(box, "no gamepad (any: stick α/σ rate, A reverse, B jettison)");
    return;
  }
  const x = shaped(gp.axes[0] || 0), y = shaped(gp.axes[1] || 0);
  station.gamepad = gp.id;
  box.textContent = `gamepad: ${gp.id.slice(0, 40)} · stick σ ${x >= 0 ? "+" : ""}${x.toFixed(2)} α ${(-y) >= 0 ? "+" : ""}${(-y).toFixed(2)} · A reverse · B jettison`;
  box.className = "";
  // stick back (y > 0) raises α, as a pilot pulls the nose up; right banks right
  const da = y * PAD.alphaRateDps * dt, db = x * PAD.bankRateDps * dt;
  if (da || db) send({ t: "move", dalpha_deg: da, dbank_deg: db });
  const pressed = gp.buttons.map((b) => (typeof b === "object" ? b.pressed : b === 1));
  if (pressed[PAD.reverse] && !padPrev[PAD.reverse]) send({ t: "key", action: "reverse" });
  if (pressed[PAD.jettison] && !padPrev[PAD.jettison]) send({ t: "key", action: "jettison" });
  padPrev = pressed;
}
setInterval(pollGamepad, 50);
window.addEventListener("resize", () => { sizes.clear(); station.fpT = null; view = null; fpDirty = true; });
connect();
