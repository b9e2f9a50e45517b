// The shoal console page: one WebSocket (info, then frames and reports), canvas drawing, the
// fleet table, and the operator's commands over POST /api/command. No framework, no build step.
"use strict";

const TOKEN = new URLSearchParams(location.search).get("token") || "";
const COLORS = ["#4cc9f0", "#f7b32b", "#9b5de5", "#00f5d4", "#f15bb5", "#b8f35b", "#fe7f2d",
  "#6ea8fe", "#ef476f", "#06d6a0", "#ffd166", "#a0c4ff"];
const TRAIL_POINTS = 300;     // plan-view trail per vehicle
const SERIES_POINTS = 6000;   // live depth/error history per vehicle (20 min at 5 Hz)
const WINDOW_S = 60;          // live depth and error plots: the last minute
const LIST_ITEMS = 300;

const S = {
  info: null,
  tracks: new Map(),      // vehicle -> track
  colors: new Map(),
  trails: new Map(),      // vehicle -> [[north, east]]
  series: new Map(),      // vehicle -> [[t, depth, planned depth, e_m, e_rad]]
  frame: null,
  rows: new Map(),        // vehicle -> <tr>
  shownReports: 0,        // replay: reports of the story shown so far
  lastT: null,
  seeking: false,
};

const $ = (id) => document.getElementById(id);
const fmt = (x, digits) => (x === null || x === undefined || !isFinite(x)) ? "–" : x.toFixed(digits);
const deg = (rad) => rad * 180 / Math.PI;

function colorOf(v) {
  if (!S.colors.has(v)) S.colors.set(v, COLORS[S.colors.size % COLORS.length]);
  return S.colors.get(v);
}

// ---------------------------------------------------------------------------------------------
// Connection

function connect() {
  const proto = location.protocol === "https:" ? "wss:" : "ws:";
  const ws = new WebSocket(`${proto}//${location.host}/ws?token=${encodeURIComponent(TOKEN)}`);
  ws.onopen = () => setLink("connected", false);
  ws.onmessage = (e) => handle(JSON.parse(e.data));
  ws.onclose = () => {
    setLink(TOKEN ? "disconnected — reconnecting…" : "no token in the URL: use the one the shore printed", true);
    setTimeout(connect, 1000);
  };
}

function setLink(text, down) {
  const el = $("link");
  el.textContent = text;
  el.classList.toggle("down", down);
}

function handle(m) {
  switch (m.type) {
    case "info": setup(m); break;
    case "batch": m.messages.forEach(handle); break;
    case "view": onFrame(m); break;
    case "report": addReport(m.report); break;
    case "lagged": addNote(`${m.missed} report(s) missed (the page fell behind)`); break;
    default: break;
  }
}

// ---------------------------------------------------------------------------------------------
// Info

function setup(info) {
  S.info = info;
  S.tracks = new Map(info.tracks.map((t) => [t.vehicle, t]));
  S.trails.clear();
  S.series.clear();
  S.shownReports = 0;
  $("alerts").replaceChildren();
  $("events").replaceChildren();
  const replay = info.mode === "replay";
  $("mode").textContent = replay ? "REPLAY" : "LIVE";
  $("mode").classList.toggle("replay", replay);
  $("mission").textContent = `mission ${info.mission || "?"} · fleet ${info.fleet || "?"}`;
  document.title = `shoal · ${info.mission}`;
  $("fleet-actions").hidden = !info.commands;
  $("replay-bar").hidden = !replay;
  if (replay) {
    const r = info.replay;
    $("seek").min = r.t0_s; $("seek").max = r.t1_s;
    for (const [v, points] of Object.entries(r.series)) S.series.set(v, points);
  }
  info.tracks.forEach((t) => colorOf(t.vehicle));
}

// ---------------------------------------------------------------------------------------------
// Frames

function onFrame(frame) {
  S.frame = frame;
  const view = frame.view;
  const t = view.t_s;
  const replay = S.info && S.info.mode === "replay";
  if (replay && S.lastT !== null && t < S.lastT) {
    // Seeked back: trails and reports from the start again.
    S.trails.clear();
    S.shownReports = 0;
    $("alerts").replaceChildren();
    $("events").replaceChildren();
  }
  S.lastT = t;
  view.vehicles.forEach((row, i) => {
    const extra = frame.extra[i] || {};
    colorOf(row.vehicle);
    const p = position(row);
    if (p) {
      const trail = S.trails.get(row.vehicle) || [];
      const last = trail[trail.length - 1];
      if (!last || last[0] !== p[0] || last[1] !== p[1]) trail.push(p);
      if (trail.length > TRAIL_POINTS) trail.shift();
      S.trails.set(row.vehicle, trail);
    }
    if (!replay && t !== null && row.pose) {
      const series = S.series.get(row.vehicle) || [];
      const planned = extra.target ? extra.target[2] : null;
      const lastPoint = series[series.length - 1];
      if (!lastPoint || lastPoint[0] !== t) {
        series.push([t, row.pose.depth_m, planned, row.error_m, row.error_rad]);
      }
      if (series.length > SERIES_POINTS) series.shift();
      S.series.set(row.vehicle, series);
    }
    updateRow(row, extra);
  });
  if (replay) {
    replayReports(t);
    const pb = frame.playback;
    $("play").textContent = pb.playing ? "pause" : "play";
    if (!S.seeking) $("seek").value = pb.t_s;
    if (document.activeElement !== $("speed")) $("speed").value = String(pb.speed);
  }
  header(view);
  requestAnimationFrame(draw);
}

/// [north, east] of a vehicle: its pose, or the station of its path.
function position(row) {
  const pose = row.pose;
  if (pose && pose.north_m !== null && pose.east_m !== null) return [pose.north_m, pose.east_m];
  const track = S.tracks.get(row.vehicle);
  if (track && track.station_ne_m) return track.station_ne_m;
  return null;
}

function header(view) {
  $("fleet-time").textContent = fmt(view.t_s, 1);
  const mission = view.vehicles.filter((r) => r.in_mission);
  const withProgress = mission.filter((r) => r.progress !== null);
  if (view.finished) {
    $("progress-fill").style.width = "100%";
    $("progress-text").textContent = "mission finished";
    $("eta").textContent = "";
    return;
  }
  if (withProgress.length === 0) {
    $("progress-text").textContent = view.start_epoch_s === null ? "waiting for the plan" : "–";
    $("eta").textContent = "";
    return;
  }
  const mean = withProgress.reduce((a, r) => a + r.progress, 0) / withProgress.length;
  $("progress-fill").style.width = `${(100 * mean).toFixed(1)}%`;
  $("progress-text").textContent = `${(100 * mean).toFixed(0)}% of the paths`;
  const paused = mission.filter((r) => r.paused_tau_s !== null && !r.done && !r.aborted);
  let left = 0;
  for (const r of withProgress) {
    if (r.done || r.aborted) continue;
    const track = S.tracks.get(r.vehicle);
    if (track) left = Math.max(left, (1 - r.progress) * track.duration_s);
  }
  let eta = `done in ${fmt(left, 0)} s`;
  if (view.start_epoch_s !== null && view.t_s < view.start_epoch_s) {
    eta = `starts in ${fmt(view.start_epoch_s - view.t_s, 1)} s`;
  }
  if (paused.length) eta += ` + ${paused.length} paused`;
  $("eta").textContent = eta;
}

const COLUMNS = ["vehicle", "link", "mode", "failsafe", "depth", "heading", "err_m", "err_deg",
  "progress", "age", "thrust", "operator", "actions"];

function makeRow(vehicle) {
  const tr = document.createElement("tr");
  tr.dataset.vehicle = vehicle;
  for (const c of COLUMNS) {
    const td = document.createElement("td");
    td.dataset.col = c;
    tr.appendChild(td);
  }
  const name = tr.children[0];
  const sw = document.createElement("span");
  sw.className = "swatch";
  sw.style.background = colorOf(vehicle);
  name.append(sw, document.createTextNode(vehicle));
  if (S.info && S.info.commands) {
    const actions = tr.children[COLUMNS.indexOf("actions")];
    for (const a of ["hold", "resume", "surface", "abort"]) {
      const b = document.createElement("button");
      b.textContent = a;
      b.dataset.action = a;
      b.dataset.vehicle = vehicle;
      if (a === "abort") b.className = "danger";
      actions.appendChild(b);
    }
  }
  $("rows").appendChild(tr);
  S.rows.set(vehicle, tr);
  return tr;
}

function setCell(tr, col, text, cls) {
  const td = tr.children[COLUMNS.indexOf(col)];
  if (td.textContent !== text) td.textContent = text;
  td.className = cls || "";
}

function updateRow(row, extra) {
  const tr = S.rows.get(row.vehicle) || makeRow(row.vehicle);
  const pose = row.pose;
  const failsafe = row.failsafe || "nominal";
  setCell(tr, "link", row.link, row.link === "present" ? "" : "alarm");
  setCell(tr, "mode", row.mode || "–", row.mode === "failsafe" ? "warn" : "");
  setCell(tr, "failsafe", failsafe, failsafe === "nominal" ? "" : (failsafe === "thrusters_zero" ? "alarm" : "warn"));
  setCell(tr, "depth", pose ? fmt(pose.depth_m, 2) : "–");
  setCell(tr, "heading", pose ? fmt((deg(pose.yaw_rad) + 360) % 360, 0) : "–");
  setCell(tr, "err_m", fmt(row.error_m, 3));
  setCell(tr, "err_deg", row.error_rad === null ? "–" : fmt(deg(row.error_rad), 1));
  setCell(tr, "progress", row.progress === null ? "–" : `${(100 * row.progress).toFixed(0)}%`);
  const stale = row.age_s !== null && row.age_s > 2;
  setCell(tr, "age", fmt(row.age_s, 1), stale ? "warn" : "");
  let thrust = "–";
  let thrustCls = "";
  if (extra.saturation !== null && extra.saturation !== undefined) {
    thrust = `${(100 * extra.saturation).toFixed(0)}%`;
    if (extra.saturation >= 0.999) thrustCls = "alarm";
    else if (extra.saturation >= 0.9) thrustCls = "warn";
  } else if (row.thrust_n && row.thrust_n.length) {
    thrust = `${Math.max(...row.thrust_n.map(Math.abs)).toFixed(1)} N`;
  }
  setCell(tr, "thrust", thrust, thrustCls);
  let op = "";
  if (row.operator) op = row.operator_pending ? `${row.operator} (sent)` : row.operator;
  if (row.operator === "hold" && !row.operator_pending && row.paused_tau_s !== null) op = "paused";
  if (row.done) op = op ? `${op}, done` : "done";
  if (row.aborted) op = "aborted";
  setCell(tr, "operator", op);
  const alarm = row.link !== "present" || failsafe === "thrusters_zero" || row.aborted;
  tr.classList.toggle("alarm", alarm);
  tr.classList.toggle("attention", !alarm && (failsafe !== "nominal" || stale));
  tr.querySelectorAll("button").forEach((b) => { b.disabled = (row.done || row.aborted) && b.dataset.action !== "abort"; });
}

// ---------------------------------------------------------------------------------------------
// Reports

function reportText(r) {
  const who = r.vehicle || "fleet";
  return `${who} ${r.event}: ${r.detail}`;
}

function listItem(r) {
  const li = document.createElement("li");
  li.className = r.level;
  li.dataset.event = r.event;
  if (r.vehicle) li.dataset.vehicle = r.vehicle;
  const t = document.createElement("span");
  t.className = "t";
  t.textContent = fmt(r.t_s, 2);
  li.append(t, document.createTextNode(reportText(r)));
  return li;
}

function prepend(list, li) {
  list.prepend(li);
  while (list.children.length > LIST_ITEMS) list.lastChild.remove();
}

function addReport(r) {
  prepend($("events"), listItem(r));
  if (r.level !== "info") prepend($("alerts"), listItem(r));
}

function addNote(text) {
  addReport({ t_s: S.lastT, level: "warn", event: "console", detail: text });
}

function replayReports(t) {
  const reports = S.info.replay.reports;
  while (S.shownReports < reports.length && reports[S.shownReports].t_s <= t) {
    addReport(reports[S.shownReports]);
    S.shownReports += 1;
  }
}

// ---------------------------------------------------------------------------------------------
// Drawing

function canvas(id) {
  const c = $(id);
  const dpr = window.devicePixelRatio || 1;
  const w = c.clientWidth, h = c.clientHeight;
  if (c.width !== Math.round(w * dpr) || c.height !== Math.round(h * dpr)) {
    c.width = Math.round(w * dpr);
    c.height = Math.round(h * dpr);
  }
  const g = c.getContext("2d");
  g.setTransform(dpr, 0, 0, dpr, 0, 0);
  g.clearRect(0, 0, w, h);
  g.font = "11px 'DejaVu Sans', sans-serif";
  return { g, w, h };
}

function draw() {
  if (!S.frame) return;
  drawPlan();
  const t = S.frame.view.t_s;
  const replay = S.info && S.info.mode === "replay";
  let range;
  if (replay) range = [S.info.replay.t0_s, S.info.replay.t1_s];
  else range = [Math.max(0, (t || 0) - WINDOW_S), Math.max(t || 0, WINDOW_S)];
  drawSeries("depth", range, [{ index: 1 }, { index: 2, dashed: true }], true, "m", 1, t);
  drawSeries("err-m", range, [{ index: 3 }], false, "|e| m", 1, t);
  drawSeries("err-deg", range, [{ index: 4 }], false, "|e| °", 180 / Math.PI, t);
}

function planBounds() {
  const area = S.info && S.info.area;
  if (area) return { n: area.north_m, e: area.east_m, fenced: true };
  let n = [Infinity, -Infinity], e = [Infinity, -Infinity];
  const add = (p) => {
    if (!p || p[0] === null || p[1] === null) return;
    n = [Math.min(n[0], p[0]), Math.max(n[1], p[0])];
    e = [Math.min(e[0], p[1]), Math.max(e[1], p[1])];
  };
  for (const t of S.tracks.values()) t.points.forEach((p) => add([p[1], p[2]]));
  for (const trail of S.trails.values()) trail.forEach(add);
  if (!isFinite(n[0])) { n = [-5, 5]; e = [-5, 5]; }
  const pad = Math.max(1, 0.15 * Math.max(n[1] - n[0], e[1] - e[0]));
  return { n: [n[0] - pad, n[1] + pad], e: [e[0] - pad, e[1] + pad], fenced: false };
}

function drawPlan() {
  const { g, w, h } = canvas("plan");
  const b = planBounds();
  const m = 24;
  const scale = Math.min((w - 2 * m) / (b.e[1] - b.e[0]), (h - 2 * m) / (b.n[1] - b.n[0]));
  const cx = w / 2, cy = h / 2;
  const en = [(b.e[0] + b.e[1]) / 2, (b.n[0] + b.n[1]) / 2];
  const X = (east) => cx + (east - en[0]) * scale;
  const Y = (north) => cy - (north - en[1]) * scale;
  // Grid every metre (every 5 m past 40 m).
  const step = (b.e[1] - b.e[0]) > 40 ? 5 : 1;
  g.strokeStyle = "#1f2a35";
  g.lineWidth = 1;
  for (let e = Math.ceil(b.e[0] / step) * step; e <= b.e[1]; e += step) {
    g.beginPath(); g.moveTo(X(e), Y(b.n[0])); g.lineTo(X(e), Y(b.n[1])); g.stroke();
  }
  for (let n = Math.ceil(b.n[0] / step) * step; n <= b.n[1]; n += step) {
    g.beginPath(); g.moveTo(X(b.e[0]), Y(n)); g.lineTo(X(b.e[1]), Y(n)); g.stroke();
  }
  if (b.fenced) {
    g.strokeStyle = "#52677c";
    g.lineWidth = 2;
    g.strokeRect(X(b.e[0]), Y(b.n[1]), (b.e[1] - b.e[0]) * scale, (b.n[1] - b.n[0]) * scale);
  }
  g.fillStyle = "#8496a8";
  g.fillText(`${step} m grid`, 6, h - 6);
  g.fillText("N ↑", w - 30, 14);
  // Planned paths.
  for (const t of S.tracks.values()) {
    const pts = t.points.filter((p) => p[1] !== null && p[2] !== null);
    g.strokeStyle = colorOf(t.vehicle);
    g.globalAlpha = 0.5;
    g.setLineDash([4, 4]);
    g.beginPath();
    pts.forEach((p, i) => (i ? g.lineTo(X(p[2]), Y(p[1])) : g.moveTo(X(p[2]), Y(p[1]))));
    g.stroke();
    g.setLineDash([]);
    if (pts.length && pts.every((p) => p[1] === pts[0][1] && p[2] === pts[0][2])) {
      g.beginPath(); g.arc(X(pts[0][2]), Y(pts[0][1]), 9, 0, 2 * Math.PI); g.stroke();
    }
    g.globalAlpha = 1;
  }
  // Trails.
  for (const [v, trail] of S.trails) {
    g.strokeStyle = colorOf(v);
    g.lineWidth = 1.5;
    g.beginPath();
    trail.forEach((p, i) => (i ? g.lineTo(X(p[1]), Y(p[0])) : g.moveTo(X(p[1]), Y(p[0]))));
    g.stroke();
  }
  // Vehicles: a triangle along the heading ψ (from north, clockwise).
  S.frame.view.vehicles.forEach((row, i) => {
    const p = position(row);
    if (!p) return;
    const x = X(p[1]), y = Y(p[0]);
    const extra = S.frame.extra[i] || {};
    if (extra.target && extra.target[0] !== null && extra.target[1] !== null) {
      const tx = X(extra.target[1]), ty = Y(extra.target[0]);
      g.strokeStyle = colorOf(row.vehicle);
      g.beginPath(); g.moveTo(tx - 4, ty - 4); g.lineTo(tx + 4, ty + 4); g.moveTo(tx + 4, ty - 4); g.lineTo(tx - 4, ty + 4); g.stroke();
    }
    const psi = row.pose ? row.pose.yaw_rad : 0;
    g.save();
    g.translate(x, y);
    g.rotate(psi);
    g.fillStyle = colorOf(row.vehicle);
    g.beginPath(); g.moveTo(0, -11); g.lineTo(6, 7); g.lineTo(0, 4); g.lineTo(-6, 7); g.closePath(); g.fill();
    g.restore();
    if (row.failsafe !== "nominal" || row.link !== "present") {
      g.strokeStyle = row.link !== "present" || row.failsafe === "thrusters_zero" ? "#e5534b" : "#e0a526";
      g.lineWidth = 2;
      g.beginPath(); g.arc(x, y, 14, 0, 2 * Math.PI); g.stroke();
      g.lineWidth = 1;
    }
    g.fillStyle = "#d8e1ea";
    const depth = row.pose ? ` ${row.pose.depth_m.toFixed(1)} m` : "";
    g.fillText(`${row.vehicle}${depth}`, x + 12, y - 8);
  });
}

/// Time series of every vehicle: `lines` pick columns of the series (x `scale`), `down`: the
/// value axis grows downwards (depth). A vertical line at `now`. In a replay the series are the
/// whole recording and do not change: they are drawn once into an offscreen canvas (again when
/// the size or the info changes) and each frame copies it and draws the cursor (docs/console.md,
/// "Rate with 32 vehicles").
const seriesCache = new Map();  // canvas id -> { key, info, image, X }

function drawSeries(id, range, lines, down, unit, scale, now) {
  const replay = S.info && S.info.mode === "replay";
  if (!replay) {
    const { g, w, h } = canvas(id);
    const X = plotSeries(g, w, h, range, lines, down, unit, scale);
    cursor(g, X, h, range, now);
    return;
  }
  const c = $(id);
  const dpr = window.devicePixelRatio || 1;
  const key = `${c.clientWidth}x${c.clientHeight}@${dpr} ${range[0]} ${range[1]}`;
  let cached = seriesCache.get(id);
  if (!cached || cached.key !== key || cached.info !== S.info) {
    const image = document.createElement("canvas");
    image.width = Math.round(c.clientWidth * dpr);
    image.height = Math.round(c.clientHeight * dpr);
    const g = image.getContext("2d");
    g.setTransform(dpr, 0, 0, dpr, 0, 0);
    g.font = "11px 'DejaVu Sans', sans-serif";
    const X = plotSeries(g, c.clientWidth, c.clientHeight, range, lines, down, unit, scale);
    cached = { key, info: S.info, image, X };
    seriesCache.set(id, cached);
  }
  const { g, w, h } = canvas(id);
  g.drawImage(cached.image, 0, 0, w, h);
  cursor(g, cached.X, h, range, now);
}

const SERIES_MARGIN = { l: 44, r: 8, t: 8, b: 18 };

/// The frame, the value axis and every vehicle's lines; the time → x mapping.
function plotSeries(g, w, h, range, lines, down, unit, scale) {
  const m = SERIES_MARGIN;
  let lo = Infinity, hi = -Infinity;
  for (const points of S.series.values()) {
    for (let i = firstAt(points, range[0]); i < points.length && points[i][0] <= range[1]; i++) {
      const p = points[i];
      for (const l of lines) {
        const v = p[l.index];
        if (v === null || v === undefined) continue;
        lo = Math.min(lo, v * scale); hi = Math.max(hi, v * scale);
      }
    }
  }
  if (!isFinite(lo)) { lo = 0; hi = 1; }
  if (!down) lo = 0;
  if (hi - lo < 1e-3) hi = lo + 1e-3;
  const pad = 0.08 * (hi - lo);
  lo = down ? lo - pad : lo; hi += pad;
  const X = (t) => m.l + (t - range[0]) / Math.max(1e-9, range[1] - range[0]) * (w - m.l - m.r);
  const Y = (v) => down ? m.t + (v - lo) / (hi - lo) * (h - m.t - m.b) : h - m.b - (v - lo) / (hi - lo) * (h - m.t - m.b);
  g.strokeStyle = "#2a3744";
  g.strokeRect(m.l, m.t, w - m.l - m.r, h - m.t - m.b);
  g.fillStyle = "#8496a8";
  for (let k = 0; k <= 4; k++) {
    const v = lo + (hi - lo) * k / 4;
    g.fillText(v.toFixed(Math.abs(hi - lo) < 0.5 ? 3 : 2), 2, Y(v) + 4);
  }
  g.fillText(`${unit} · t ${range[0].toFixed(0)}–${range[1].toFixed(0)} s`, m.l + 4, h - 4);
  for (const [v, points] of S.series) {
    for (const l of lines) {
      g.strokeStyle = colorOf(v);
      g.globalAlpha = l.dashed ? 0.6 : 1;
      g.setLineDash(l.dashed ? [4, 3] : []);
      g.beginPath();
      let pen = false;
      for (let i = firstAt(points, range[0]); i < points.length && points[i][0] <= range[1]; i++) {
        const p = points[i];
        const val = p[l.index];
        if (val === null || val === undefined) { pen = false; continue; }
        const x = X(p[0]), y = Y(val * scale);
        if (pen) g.lineTo(x, y); else g.moveTo(x, y);
        pen = true;
      }
      g.stroke();
    }
  }
  g.setLineDash([]);
  g.globalAlpha = 1;
  return X;
}

/// The index of the first point at or after `t`: a series is in time order, and the live
/// ones keep 6000 points per vehicle for a one-minute window (scanning them all made a draw
/// 4 times longer after 12 minutes with 32 vehicles).
function firstAt(points, t) {
  let lo = 0, hi = points.length;
  while (lo < hi) {
    const mid = (lo + hi) >> 1;
    if (points[mid][0] < t) lo = mid + 1; else hi = mid;
  }
  return lo;
}

/// The vertical line at `now`.
function cursor(g, X, h, range, now) {
  if (now === null || now < range[0] || now > range[1]) return;
  g.strokeStyle = "#d8e1ea";
  g.beginPath(); g.moveTo(X(now), SERIES_MARGIN.t); g.lineTo(X(now), h - SERIES_MARGIN.b); g.stroke();
}

// ---------------------------------------------------------------------------------------------
// Commands

async function post(path, body) {
  const r = await fetch(path, {
    method: "POST",
    headers: { "content-type": "application/json", "x-shoal-token": TOKEN },
    body: JSON.stringify(body),
  });
  const text = await r.text();
  let answer = {};
  try { answer = JSON.parse(text); } catch (_) { answer = { error: text }; }
  if (!r.ok) throw new Error(answer.error || `HTTP ${r.status}`);
  return answer;
}

let toastTimer = null;
function toast(text, isError) {
  const el = $("toast");
  el.textContent = text;
  el.className = isError ? "show error" : "show";
  clearTimeout(toastTimer);
  toastTimer = setTimeout(() => { el.className = ""; }, 3000);
}

function confirmAbort(target) {
  return new Promise((resolve) => {
    const d = $("confirm");
    $("confirm-text").textContent = target === "all" ? "Abort every vehicle of the fleet?" : `Abort ${target}?`;
    d.onclose = () => resolve(d.returnValue === "ok");
    d.returnValue = "";
    d.showModal();
  });
}

async function command(action, target) {
  if (action === "abort" && !(await confirmAbort(target))) return;
  try {
    await post("/api/command", { target, command: action });
    toast(`${action} ${target === "all" ? "the fleet" : target}: sent to the shore`);
  } catch (e) {
    toast(`${action} ${target}: ${e.message}`, true);
  }
}

document.addEventListener("click", (e) => {
  const b = e.target.closest("button[data-action]");
  if (!b || b.disabled) return;
  command(b.dataset.action, b.dataset.vehicle);
});

// Replay controls.
$("play").addEventListener("click", () => {
  const playing = S.frame && S.frame.playback && S.frame.playback.playing;
  post("/api/replay", { action: playing ? "pause" : "play" }).catch((e) => toast(e.message, true));
});
$("seek").addEventListener("input", () => {
  S.seeking = true;
  post("/api/replay", { action: "seek", t_s: Number($("seek").value) }).catch((e) => toast(e.message, true));
});
$("seek").addEventListener("change", () => { S.seeking = false; });
$("speed").addEventListener("change", () => {
  post("/api/replay", { action: "speed", speed: Number($("speed").value) }).catch((e) => toast(e.message, true));
});
window.addEventListener("resize", () => requestAnimationFrame(draw));

connect();
