// The bench console's page. It uses the JSON API only (docs/CONSOLE_API.md), as a script would.
// Nothing it is sent becomes HTML: every text goes in as text (textContent, DOM nodes), every
// colour as numbers; the page is served under a Content-Security-Policy with no inline script.
"use strict";

// Control of the arm: the secret `POST /api/control` gave this page (sent as X-Control, never
// shown), and the label the state names its holder by.
let control = null;
let holder = null;

// What a test (or a curious person) can read off the page: never the secret.
const seen = { holder: null, framesShown: 0, masksShown: 0, events: 0, lastEvent: 0, state: null, detections: null };
window.hephaestus = seen;

const $ = (id) => document.getElementById(id);

function headers(body) {
  const h = {};
  if (control) h["X-Control"] = control;
  if (body !== undefined) h["Content-Type"] = "application/json";
  return h;
}

async function api(method, path, body) {
  const r = await fetch(path, { method, headers: headers(body), body: body === undefined ? undefined : JSON.stringify(body) });
  const text = await r.text();
  let data = null;
  try { data = text ? JSON.parse(text) : null; } catch (_) { data = { error: text }; }
  if (!r.ok) throw new Error((data && data.error) || ("HTTP " + r.status));
  return data;
}

// Take control (when nobody holds it) before a command: a page gone or not reading its events
// loses it within a second.
async function takeControl() {
  if (control) return;
  const granted = await api("POST", "/api/control", { name: "page" });
  control = granted.secret;
  holder = seen.holder = granted.holder;
  reconnectEvents();
}

function lostControl() {
  control = null;
  holder = seen.holder = null;
  reconnectEvents();
}

// A command: control taken first if needed; its error said in `saidIn`.
async function act(saidIn, method, path, body) {
  try {
    await takeControl();
    return await api(method, path, body);
  } catch (e) {
    say(saidIn, e.message, true);
    return null;
  }
}

function say(id, text, bad) {
  const el = $(id);
  el.textContent = text;
  el.classList.toggle("bad", !!bad);
}

/** An element `tag` with `text` and the class `cls`, appended to `parent`. */
function node(tag, parent, text, cls) {
  const e = document.createElement(tag);
  if (text !== undefined) e.textContent = text;
  if (cls) e.className = cls;
  if (parent) parent.appendChild(e);
  return e;
}

/** A CSS colour from three numbers (anything else is gray). */
function rgb(c) {
  const ok = Array.isArray(c) && c.length === 3 && c.every((v) => Number.isInteger(v) && v >= 0 && v <= 255);
  return ok ? `rgb(${c[0]}, ${c[1]}, ${c[2]})` : "rgb(128, 128, 128)";
}

function swatch(parent, color) {
  const s = node("span", parent, undefined, "swatch");
  s.style.backgroundColor = rgb(color);
  return s;
}

// ---- the state, as it changes -------------------------------------------------------------

const f1 = (v) => v.toFixed(1);
let scene = null;

function render(s) {
  seen.state = s;
  $("link").textContent = s.link;
  ["q1", "q2", "q3"].forEach((id, i) => { $(id).textContent = f1(s.joints_deg[i]); });
  ["tx", "ty", "tz"].forEach((id, i) => { $(id).textContent = f1(s.tool_mm[i]); });
  $("gripper").textContent = s.gripper || "–";
  $("busy").textContent = s.busy ? s.busy + "…" : (s.moving ? "moving" : "");
  $("error").textContent = s.last_error || "";
  $("reconnect").hidden = !(s.last_error && s.last_error.includes("fault"));
  if (control && s.control !== holder) lostControl();
  const badge = $("control");
  const mine = holder !== null && s.control === holder;
  badge.textContent = mine ? "you control the arm" : (s.control ? "watching: " + s.control + " controls" : "nobody controls the arm");
  badge.className = "badge " + (mine ? "yours" : (s.control ? "other" : ""));
  $("take").hidden = mine;
  $("calibrated").textContent = s.calibrated ? "calibrated" : "not calibrated: a sort needs both halves";
  drawFigures(s);
  renderSort(s.sort);
}

// The events, read with fetch (an EventSource cannot send this page's control secret): each
// one read is acknowledged, which is what keeps control. Reopened when control changes.
let events = null;

function reconnectEvents() {
  if (events) events.abort();
}

async function readEvents() {
  for (;;) {
    const abort = new AbortController();
    events = abort;
    try {
      const r = await fetch("/api/events", { headers: headers(), signal: abort.signal });
      if (!r.ok) throw new Error("HTTP " + r.status);
      const reader = r.body.getReader();
      const decoder = new TextDecoder();
      let buffered = "", acked = 0;
      for (;;) {
        const { value, done } = await reader.read();
        if (done) break;
        buffered += decoder.decode(value, { stream: true });
        let end;
        while ((end = buffered.indexOf("\n\n")) >= 0) {
          const message = buffered.slice(0, end);
          buffered = buffered.slice(end + 2);
          let data = "";
          for (const line of message.split("\n")) {
            if (line.startsWith("id: ")) seen.lastEvent = Number(line.slice(4));
            else if (line.startsWith("data: ")) data += line.slice(6);
          }
          if (data) { seen.events += 1; render(JSON.parse(data)); }
        }
        if (control && performance.now() - acked > 200) {
          acked = performance.now();
          acknowledge(seen.lastEvent);
        }
      }
    } catch (_) {
      if (!abort.signal.aborted) $("error").textContent = "the console does not answer; trying again";
    }
    if (!abort.signal.aborted) await sleep(1000);
  }
}

function acknowledge(id) {
  if (!control) return;
  fetch("/api/control/ack", { method: "POST", headers: headers({}), body: JSON.stringify({ id }) })
    .then((r) => { if (r.status === 409) lostControl(); })
    .catch(() => {});
}

// ---- the stick figures --------------------------------------------------------------------

const svgNS = "http://www.w3.org/2000/svg";
function el(tag, attrs, parent) {
  const e = document.createElementNS(svgNS, tag);
  for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
  parent.appendChild(e);
  return e;
}

function drawFigures(s) {
  if (!scene || !s.chain_mm.length) return;
  // Top view: robot x up the page, y to the left; side view: horizontal reach, z up.
  const top = $("top"), side = $("side");
  top.replaceChildren(); side.replaceChildren();
  const T = (p) => [-p[1], -p[0]];
  const board = scene.board_mm.map(T);
  el("polygon", { points: board.map((p) => p.join(",")).join(" "), fill: "#eee", stroke: "#999" }, top);
  for (const b of scene.bins) {
    const [x, y] = T(b.center_mm);
    const h = b.half_size_mm;
    el("rect", { x: x - h, y: y - h, width: 2 * h, height: 2 * h, fill: rgb(b.rgb), opacity: 0.7 }, top);
  }
  // The balls the camera sees now, where the calibration puts them.
  for (const ball of (detections ? detections.balls : [])) {
    if (!ball.robot_mm) continue;
    const [x, y] = T(ball.robot_mm);
    el("circle", { cx: x, cy: y, r: 10, fill: rgb(ball.display_rgb), stroke: "#333" }, top);
  }
  const chain = s.chain_mm.map(T);
  el("polyline", { points: chain.map((p) => p.join(",")).join(" "), fill: "none", stroke: "#263238", "stroke-width": 6, "stroke-linecap": "round" }, top);
  const tool = chain[chain.length - 1];
  el("circle", { cx: tool[0], cy: tool[1], r: 7, fill: s.gripper === "closed" ? "#c62828" : "#2e7d32" }, top);
  el("text", { x: -240, y: -232, "font-size": 16 }, top).textContent = "from above (x up)";
  // Side: distance from the base axis in the arm's plane, and height.
  const S = (p) => [Math.hypot(p[0], p[1]) * Math.sign(p[0] || 1), -p[2]];
  el("line", { x1: -250, y1: -scene.floor_mm, x2: 250, y2: -scene.floor_mm, stroke: "#8d6e63", "stroke-width": 3 }, side);
  const sc = s.chain_mm.map(S);
  el("polyline", { points: sc.map((p) => p.join(",")).join(" "), fill: "none", stroke: "#263238", "stroke-width": 6, "stroke-linecap": "round" }, side);
  const st = sc[sc.length - 1];
  el("circle", { cx: st[0], cy: st[1], r: 7, fill: s.gripper === "closed" ? "#c62828" : "#2e7d32" }, side);
  el("text", { x: -240, y: -270, "font-size": 16 }, side).textContent = "from the side (table at z = " + scene.floor_mm + ")";
}

// ---- the camera ---------------------------------------------------------------------------

let detections = null;
let corners = null;
let boardFrame = null;
let cornerIndex = 0;

async function frameLoop() {
  const img = $("frame");
  for (;;) {
    try {
      const r = await fetch("/api/frame.jpg");
      if (r.ok) {
        // An old frame is said to be old, not shown as live.
        const age = Number(r.headers.get("x-frame-age-ms") || 0);
        $("stale").textContent = age > 1000 ? `camera stale: the last frame is ${(age / 1000).toFixed(1)} s old` : "";
        const blob = await r.blob();
        const old = img.src;
        img.src = URL.createObjectURL(blob);
        await img.decode().catch(() => {});
        if (old.startsWith("blob:")) URL.revokeObjectURL(old);
        seen.framesShown += 1;
        if (age > 1000) await sleep(500);
      } else {
        await sleep(500);
      }
    } catch (_) {
      await sleep(500);
    }
  }
}

const sleep = (ms) => new Promise((done) => setTimeout(done, ms));

async function detectionLoop() {
  for (;;) {
    if ($("show-detections").checked) {
      try { detections = await api("GET", "/api/detections"); seen.detections = detections; } catch (_) { detections = null; }
    } else detections = null;
    if ($("show-corners").checked) {
      try { corners = await api("GET", "/api/corners"); } catch (_) { corners = null; }
    } else corners = null;
    drawOverlay();
    await sleep(200);
  }
}

let fpsCount = 0;
setInterval(() => {
  const n = seen.framesShown - fpsCount;
  fpsCount = seen.framesShown;
  const s = seen.state;
  $("fps").textContent = n + " fps shown";
}, 1000);

function drawOverlay() {
  const c = $("overlay"), img = $("frame");
  if (img.naturalWidth && (c.width !== img.naturalWidth || c.height !== img.naturalHeight)) {
    c.width = img.naturalWidth; c.height = img.naturalHeight;
  }
  const g = c.getContext("2d");
  g.clearRect(0, 0, c.width, c.height);
  g.lineWidth = 2; g.font = "14px sans-serif";
  if (detections) {
    for (const b of detections.balls) {
      g.strokeStyle = "#fff";
      g.beginPath(); g.arc(b.pixel[0], b.pixel[1], b.radius_px, 0, 2 * Math.PI); g.stroke();
      g.fillStyle = "#000"; g.fillText(b.color, b.pixel[0] + b.radius_px + 3, b.pixel[1] + 1);
      g.fillStyle = "#fff"; g.fillText(b.color, b.pixel[0] + b.radius_px + 2, b.pixel[1]);
    }
    g.setLineDash([4, 3]); g.strokeStyle = "#bbb";
    for (const r of detections.rejected) g.strokeRect(r.bbox[0], r.bbox[1], r.bbox[2], r.bbox[3]);
    g.setLineDash([]);
  }
  if (corners && corners.board) {
    g.fillStyle = "#00e5ff";
    for (const [, p] of corners.board.corners) g.fillRect(p[0] - 2, p[1] - 2, 4, 4);
  }
  if ($("show-board").checked && boardFrame && boardFrame.origin) {
    const o = boardFrame.origin;
    const arrow = (to, color, name) => {
      if (!to) return;
      g.strokeStyle = color; g.lineWidth = 3;
      g.beginPath(); g.moveTo(o[0], o[1]); g.lineTo(to[0], to[1]); g.stroke();
      g.fillStyle = color; g.fillText(name, to[0] + 4, to[1] + 4);
    };
    arrow(boardFrame.x_axis, "#ff1744", "board x");
    arrow(boardFrame.y_axis, "#00e676", "board y");
    g.strokeStyle = "#ffea00"; g.lineWidth = 3;
    g.beginPath(); g.arc(o[0], o[1], 10, 0, 2 * Math.PI); g.stroke();
    g.fillStyle = "#ffea00"; g.fillText("(0, 0)", o[0] + 12, o[1] - 8);
    const k = boardFrame.corners[cornerIndex];
    if (k && k.pixel) {
      g.strokeStyle = "#e040fb";
      g.beginPath(); g.arc(k.pixel[0], k.pixel[1], 14, 0, 2 * Math.PI); g.stroke();
    }
  }
}

// Why a region was rejected, on hover.
$("picture").addEventListener("mousemove", (ev) => {
  const tip = $("tip");
  if (!detections) { tip.hidden = true; return; }
  const c = $("overlay"), rect = c.getBoundingClientRect();
  const x = (ev.clientX - rect.left) * c.width / rect.width, y = (ev.clientY - rect.top) * c.height / rect.height;
  const hit = detections.rejected.find((r) => x >= r.bbox[0] && x <= r.bbox[0] + r.bbox[2] && y >= r.bbox[1] && y <= r.bbox[1] + r.bbox[3]);
  const ball = detections.balls.find((b) => Math.hypot(b.pixel[0] - x, b.pixel[1] - y) <= b.radius_px);
  const text = ball ? `${ball.color} ball, r ${ball.radius_px.toFixed(1)} px` : (hit ? `${hit.color}: ${hit.reason}` : "");
  tip.hidden = !text;
  tip.textContent = text;
  tip.style.left = (ev.clientX - rect.left + 12) + "px";
  tip.style.top = (ev.clientY - rect.top + 12) + "px";
});
$("picture").addEventListener("mouseleave", () => { $("tip").hidden = true; });

async function maskLoop() {
  const img = $("mask");
  for (;;) {
    const cls = $("mask-class").value;
    try {
      const r = await fetch("/api/mask.png?class=" + encodeURIComponent(cls));
      if (r.ok) {
        const old = img.src;
        img.src = URL.createObjectURL(await r.blob());
        await img.decode().catch(() => {});
        if (old.startsWith("blob:")) URL.revokeObjectURL(old);
        seen.masksShown += 1;
      }
    } catch (_) { /* the next turn tries again */ }
    await sleep(300);
  }
}

// ---- colour bands -------------------------------------------------------------------------

let classes = [];

async function loadVision() {
  const v = await api("GET", "/api/vision");
  classes = v.classes;
  const box = $("classes");
  box.replaceChildren();
  const select = $("mask-class");
  select.querySelectorAll("option:not([value=all])").forEach((o) => o.remove());
  classes.forEach((c, i) => {
    const row = node("div", box, undefined, "class-row");
    const title = node("span", row);
    swatch(title, v.display_rgb[i]);
    title.appendChild(document.createTextNode(c.name + (c.target === false ? " (not a target: rejected)" : "")));
    const slider = (key, j, max, step) => {
      const label = node("label", row);
      const value = j === undefined ? c[key] : c[key][j];
      const caption = node("span", label, (j === undefined ? key.replace("min_", "least ") : (j ? "hue to" : "hue from")) + " ");
      const shown = node("b", caption, String(value));
      const input = node("input", label);
      Object.assign(input, { type: "range", min: 0, max, step, value });
      input.dataset.cls = i; input.dataset.key = key; if (j !== undefined) input.dataset.j = j;
      input.id = `band-${c.name}-${key}${j === undefined ? "" : "-" + j}`;
      input.addEventListener("input", () => {
        const x = parseFloat(input.value);
        if (j === undefined) classes[i][key] = x; else classes[i][key][j] = x;
        shown.textContent = String(x);
        pushBands(false);
      });
    };
    slider("hue_deg", 0, 360, 0.5);
    slider("hue_deg", 1, 360, 0.5);
    slider("min_saturation", undefined, 1, 0.01);
    slider("min_value", undefined, 1, 0.01);
    const o = node("option", select, c.name);
    o.value = c.name;
  });
}

let bandTimer = null;
function pushBands(save) {
  clearTimeout(bandTimer);
  bandTimer = setTimeout(async () => {
    const r = await act("vision-said", "PUT", "/api/vision", { classes, save });
    if (r) say("vision-said", save ? "saved into " + r.saved : "applied (not saved)");
  }, save ? 0 : 80);
}
$("vision-save").onclick = () => pushBands(true);
$("vision-reload").onclick = () => loadVision();

// ---- the arm ------------------------------------------------------------------------------

async function jog(button) {
  const sign = parseFloat(button.dataset.sign);
  const body = button.dataset.axis
    ? { axis: button.dataset.axis, step_mm: sign * parseFloat($("step-mm").value) }
    : { joint: parseInt(button.dataset.joint, 10), step_deg: sign * parseFloat($("step-deg").value) };
  const r = await act("arm-said", "POST", "/api/jog", body);
  if (r) say("arm-said", `tool at (${r.position_mm.map(f1).join(", ")}) mm`);
}
document.querySelectorAll(".jog .grid button").forEach((b) => { b.onclick = () => jog(b); });
const keys = { a: ["x", -1], d: ["x", 1], s: ["y", -1], w: ["y", 1], f: ["z", -1], r: ["z", 1],
  j: [1, -1], u: [1, 1], k: [2, -1], i: [2, 1], l: [3, -1], o: [3, 1] };
document.addEventListener("keydown", (ev) => {
  if (ev.target.tagName === "INPUT" || ev.target.tagName === "SELECT" || ev.repeat) return;
  if (ev.key === " ") { ev.preventDefault(); stop(); return; }
  const k = keys[ev.key];
  if (!k) return;
  const sel = typeof k[0] === "string" ? `[data-axis="${k[0]}"][data-sign="${k[1]}"]` : `[data-joint="${k[0]}"][data-sign="${k[1]}"]`;
  jog(document.querySelector(".jog .grid " + sel));
});

// Anyone may STOP: no control needed.
async function stop() {
  try { await api("POST", "/api/stop"); say("arm-said", "stopped"); } catch (e) { say("arm-said", e.message, true); }
}
$("stop").onclick = stop;
$("take").onclick = () => takeControl().catch((e) => say("arm-said", e.message, true));
$("reconnect").onclick = () => act("arm-said", "POST", "/api/reconnect");

$("move-form").onsubmit = async (ev) => {
  ev.preventDefault();
  const p = ["mx", "my", "mz"].map((id) => parseFloat($(id).value));
  say("arm-said", "moving…");
  const r = await act("arm-said", "POST", "/api/move", { tool_mm: p });
  if (r) say("arm-said", `arrived at (${r.position_mm.map(f1).join(", ")}) mm`);
};
$("grip-open").onclick = () => act("arm-said", "POST", "/api/gripper", { closed: false });
$("grip-close").onclick = () => act("arm-said", "POST", "/api/gripper", { closed: true });
$("teach-home").onclick = async () => {
  const r = await act("arm-said", "POST", "/api/teach", { what: "home" });
  if (r) say("arm-said", `${r.key} written to ${r.config}`);
};
$("teach-bin").onclick = async () => {
  const r = await act("arm-said", "POST", "/api/teach", { what: "bin", color: $("teach-color").value });
  if (r) say("arm-said", `${r.key} written to ${r.config}`);
};

// ---- calibration --------------------------------------------------------------------------

function renderCalibration(v) {
  const list = $("photos");
  list.replaceChildren();
  for (const p of v.photos) {
    const li = document.createElement("li");
    li.textContent = p.corners ? `${p.name}: ${p.corners} corners` : `${p.name}: no board (${p.miss})`;
    list.appendChild(li);
  }
  $("uncovered").textContent = v.photos.length
    ? (v.uncovered.length ? "not covered yet: " + v.uncovered.join(", ") : "every part of the image covered")
    : "no photos yet";
  const c = $("coverage"), g = c.getContext("2d");
  g.clearRect(0, 0, c.width, c.height);
  const size = (v.camera && v.camera.image_size) || [800, 600];
  const sx = c.width / size[0], sy = c.height / size[1];
  g.strokeStyle = "#555";
  for (let k = 1; k < 3; k++) {
    g.beginPath(); g.moveTo(k * c.width / 3, 0); g.lineTo(k * c.width / 3, c.height);
    g.moveTo(0, k * c.height / 3); g.lineTo(c.width, k * c.height / 3); g.stroke();
  }
  g.fillStyle = "rgba(0, 229, 255, 0.25)"; g.strokeStyle = "#00e5ff";
  for (const p of v.photos) {
    if (p.outline.length < 3) continue;
    g.beginPath();
    p.outline.forEach((q, i) => (i ? g.lineTo(q[0] * sx, q[1] * sy) : g.moveTo(q[0] * sx, q[1] * sy)));
    g.closePath(); g.fill(); g.stroke();
  }
  if (v.solved) $("intrinsics").textContent = v.solved;
}

async function refreshCalibration() {
  try { renderCalibration(await api("GET", "/api/calibration")); } catch (_) { /* shown elsewhere */ }
}

$("capture").onclick = async () => {
  const hold = !$("hold-label").hidden && $("hold").checked;
  const r = await act("arm-said", "POST", "/api/calibration/capture", { hold });
  if (r) await refreshCalibration();
};
$("solve").onclick = async () => {
  $("intrinsics").textContent = "solving…";
  const r = await act("intrinsics", "POST", "/api/calibration/solve", { model: $("model").value });
  if (!r) return;
  $("intrinsics").textContent = r.text;
  const t = $("view-errors");
  t.replaceChildren();
  const head = node("tr", t);
  for (const h of ["view", "RMS (px)", "used"]) node("th", head, h);
  for (const e of r.view_errors) {
    const row = node("tr", t);
    node("td", row, e.name);
    node("td", row, e.rms_px.toFixed(3));
    node("td", row, e.used ? "yes" : "no");
  }
};
$("extrinsics").onclick = async () => {
  const lay = !$("lay-label").hidden && $("lay").checked;
  const r = await act("arm-said", "POST", "/api/calibration/extrinsics", { lay });
  if (r) {
    $("intrinsics").textContent += `\nextrinsics: RMS ${r.rms_px.toFixed(3)} px\n`;
    await loadBoard();
  }
};
$("clear-photos").onclick = async () => { await act("arm-said", "POST", "/api/calibration/clear"); refreshCalibration(); };

async function loadBoard() {
  try { boardFrame = await api("GET", "/api/board"); } catch (_) { boardFrame = null; }
  sayCorner();
}
function sayCorner() {
  if (!boardFrame) { $("corner-said").textContent = "–"; return; }
  const k = boardFrame.corners[cornerIndex];
  $("corner-said").textContent = `corner (${k.index.join(", ")}): board (${k.board_mm.map(f1).join(", ")}) mm → robot (${k.robot_mm.map(f1).join(", ")}) mm`;
}
$("corner-prev").onclick = () => { if (boardFrame) { cornerIndex = (cornerIndex + boardFrame.corners.length - 1) % boardFrame.corners.length; sayCorner(); } };
$("corner-next").onclick = () => { if (boardFrame) { cornerIndex = (cornerIndex + 1) % boardFrame.corners.length; sayCorner(); } };
$("show-board").onchange = () => loadBoard();
$("corner-go").onclick = async () => {
  if (!boardFrame) return;
  const k = boardFrame.corners[cornerIndex];
  // Above it first: the last millimetres are the person's, by jogging.
  const above = [k.robot_mm[0], k.robot_mm[1], k.robot_mm[2] + 20];
  const r = await act("arm-said", "POST", "/api/move", { tool_mm: above });
  if (r) say("arm-said", `20 mm above corner (${k.index.join(", ")}): jog down onto it, then record`);
};
$("corner-touch").onclick = async () => {
  if (!boardFrame) return;
  const k = boardFrame.corners[cornerIndex];
  const r = await act("arm-said", "POST", "/api/board/touch", { corner: k.index });
  if (r) {
    $("board-said").textContent = `corner (${k.index.join(", ")}) at (${r.robot_mm.map(f1).join(", ")}) mm; ${r.touched} touched`;
    $("corner-next").onclick();
  }
};
async function fitBoard(save) {
  const r = await act("board-said", "POST", "/api/board/fit", { save });
  if (!r) return;
  $("board-said").textContent = r.text + (r.saved ? `written to ${r.saved}\n` : "");
  if (r.saved) await loadBoard();
}
$("board-fit").onclick = () => fitBoard(false);
$("board-save").onclick = () => fitBoard(true);
$("by-camera").onclick = async () => {
  say("board-said", "calibrating by the camera: the arm visits its poses…");
  const body = { offsets: $("by-camera-offsets").checked, held: $("by-camera-held").checked };
  const r = await act("board-said", "POST", "/api/board/camera", body);
  if (!r) return;
  const f = r.fit;
  const left = r.poses.filter((p) => p.left_out !== null).map((p) => `pose ${p.pose}: ${p.left_out}`);
  let text = `the board moved (${f.board_moved_mm.map(f1).join(", ")}) mm and turned ${f1(f.board_turned_deg)}°;`
    + ` rms ${f.rms_mm.toFixed(2)} mm, condition ${f1(f.condition)}`;
  if (f.offsets_deg) text += `\nthe joints' zero: ${f.offsets_deg.map(f1).join("°, ")}°`;
  if (left.length) text += `\nleft out: ${left.join("; ")}`;
  text += r.written ? `\nwritten to ${r.written}` : "\nnothing written: a sighting is off by more than the bound";
  $("board-said").textContent = text;
  if (r.written) await loadBoard();
};
$("board-clear").onclick = async () => { await act("arm-said", "POST", "/api/board/clear"); $("board-said").textContent = ""; };

// ---- the sort -----------------------------------------------------------------------------

function renderSort(sort) {
  const body = $("balls").querySelector("tbody");
  body.replaceChildren();
  for (const b of sort.balls) {
    const tr = node("tr", body);
    const name = node("td", tr);
    swatch(name, b.rgb);
    name.appendChild(document.createTextNode(b.color));
    node("td", tr, `(${b.at_mm.map(f1).join(", ")})`);
    node("td", tr, b.state, "state-" + b.state.replace(/[^a-z]+/g, "-"));
  }
  $("sort-counts").textContent = `${sort.sorted} sorted of ${sort.decided} decided` + (sort.running ? " — running" : (sort.summary ? " — " + sort.summary : ""));
  const plots = $("plots");
  const shown = [...plots.children].map((i) => i.dataset.name).join(",");
  if (!sort.running && shown !== sort.plots.join(",")) {
    plots.replaceChildren();
    for (const name of sort.plots) {
      const img = document.createElement("img");
      img.dataset.name = name;
      img.alt = name;
      img.src = "/api/plots/" + encodeURIComponent(name) + "?at=" + Date.now();
      plots.appendChild(img);
    }
  }
  const n = $("narrative");
  const text = sort.narrative.join("\n");
  if (n.textContent !== text) { n.textContent = text; n.scrollTop = n.scrollHeight; }
}
$("sort-start").onclick = () => act("arm-said", "POST", "/api/sort/start");
// Anyone may stop a sort, as anyone may STOP.
$("sort-stop").onclick = () => api("POST", "/api/sort/stop").catch((e) => say("arm-said", e.message, true));
$("put-balls").onclick = () => act("arm-said", "POST", "/api/balls", { n: 4, seed: Math.floor(Math.random() * 1000) });

// ---- start --------------------------------------------------------------------------------

(async function start() {
  try {
    scene = await api("GET", "/api/scene");
    const menu = $("teach-color");
    for (const c of scene.classes) {
      const o = document.createElement("option"); o.value = c; o.textContent = c; menu.appendChild(o);
    }
    const s = await api("GET", "/api/state");
    $("hold-label").hidden = $("lay-label").hidden = $("balls-form").hidden = !s.hands;
    render(s);
  } catch (e) { $("error").textContent = e.message; }
  readEvents();
  if (seen.state && seen.state.camera) {
    loadVision().catch((e) => say("vision-said", e.message, true));
    frameLoop(); detectionLoop(); maskLoop();
  }
  refreshCalibration();
  loadBoard();
})();
