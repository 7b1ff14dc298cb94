// tecpiv view: the page draws overlays and sends image coordinates; every number comes from
// the server, which runs the commands' own library calls.
//
// Image coordinates follow tecpiv's convention: the centre of pixel (row i, column j) is at
// x = j, y = i, so a pixel spans x - 0.5 … x + 0.5 and the overlay's view box starts at -0.5.
"use strict";

const TOKEN = new URLSearchParams(location.search).get("token") || "";
const SVG = "http://www.w3.org/2000/svg";
const $ = (id) => document.getElementById(id);

const state = {
  project: null,
  frame: 0,
  zoom: 1,
  width: 0,
  height: 0,
  tool: null,
  draft: [],       // points of the shape being drawn
  mask: null,      // {polygon: [[x, y], …], outside}
  roi: null,       // {rectangle: [x0, y0, x1, y1]} | {polygon: [[x, y], …]}
  distance: null,  // {from: [x, y], to: [x, y], mm}
  dirty: new Set(),
  grid: null,
  vectors: null,
  drag: null,
  series: null,
  figure: null,
  profile: [],
};

function url(path, params = {}) {
  const q = new URLSearchParams(params);
  q.set("token", TOKEN);
  return `${path}?${q}`;
}

function status(text, error = false) {
  const s = $("status");
  s.textContent = text;
  s.className = error ? "error" : "";
}

async function call(method, path, params = {}, body = undefined) {
  const r = await fetch(url(path, params), {
    method,
    headers: body === undefined ? {} : { "Content-Type": "application/json" },
    body: body === undefined ? undefined : JSON.stringify(body),
  });
  const data = await r.json();
  if (!r.ok) throw new Error(data.error || `${r.status}`);
  return data;
}

async function job(id, onProgress) {
  for (;;) {
    const s = await call("GET", "/api/job", { id });
    if (onProgress) onProgress(s);
    if (s.state === "done") return s.result;
    if (s.state === "failed") throw new Error(s.error);
    await new Promise((r) => setTimeout(r, 250));
  }
}

function guard(work) {
  return async (...args) => {
    try {
      await work(...args);
    } catch (e) {
      status(e.message, true);
    }
  };
}

// ---- edits: only what the page changed is sent, so the rest of the file stays as written

function edits() {
  const out = {};
  for (const key of state.dirty) {
    if (key === "window" || key === "step") {
      const n = parseInt($(key).value, 10);
      if (Number.isFinite(n)) out[key] = n;
    } else if (key === "steps") {
      const list = $("steps").value.split(",").map((s) => s.trim()).filter((s) => s);
      out.steps = list.length ? list : null;
    } else {
      out[key] = state[key];
    }
  }
  return out;
}

function changed(key) {
  state.dirty.add(key);
  draw();
}

// ---- set-up: frames, overlay, tools

function toImage(event) {
  const r = $("overlay").getBoundingClientRect();
  return [(event.clientX - r.left) / state.zoom - 0.5, (event.clientY - r.top) / state.zoom - 0.5];
}

function layout() {
  const w = state.width * state.zoom;
  const h = state.height * state.zoom;
  $("frame").style.width = `${w}px`;
  $("frame").style.height = `${h}px`;
  const svg = $("overlay");
  svg.setAttribute("width", w);
  svg.setAttribute("height", h);
  svg.setAttribute("viewBox", `-0.5 -0.5 ${state.width} ${state.height}`);
  $("zoom").textContent = `${Math.round(state.zoom * 100)} %`;
}

function el(name, attrs, parent) {
  const e = document.createElementNS(SVG, name);
  for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
  parent.appendChild(e);
  return e;
}

function handles(points, shape, parent) {
  const r = 5 / state.zoom;
  points.forEach(([x, y], i) => {
    el("circle", { cx: x, cy: y, r, class: "handle", "data-shape": shape, "data-index": i,
                   fill: "#fff", stroke: "#000", "stroke-width": 1 / state.zoom }, parent);
  });
}

function pointsAttr(points) {
  return points.map(([x, y]) => `${x},${y}`).join(" ");
}

function rectPoints([x0, y0, x1, y1]) {
  return [[x0, y0], [x1, y0], [x1, y1], [x0, y1]];
}

function draw() {
  const svg = $("overlay");
  svg.replaceChildren();
  const px = 1 / state.zoom;
  if (state.grid) {
    const g = el("g", { stroke: "#ffd24d", "stroke-width": px, fill: "none", opacity: 0.7 }, svg);
    const [wx, wy] = state.grid.window;
    // Every window would hide the frame; their centres and one window's outline suffice.
    for (const y of state.grid.ys) for (const x of state.grid.xs) {
      el("circle", { cx: x, cy: y, r: 1.5 * px, fill: "#ffd24d", stroke: "none" }, g);
    }
    if (state.grid.xs.length && state.grid.ys.length) {
      const [x, y] = [state.grid.xs[0], state.grid.ys[0]];
      el("rect", { x: x - wx / 2, y: y - wy / 2, width: wx, height: wy }, g);
    }
  }
  if (state.mask) {
    el("polygon", { points: pointsAttr(state.mask.polygon), fill: "#d9534f", "fill-opacity": 0.35,
                    stroke: "#d9534f", "stroke-width": 2 * px, id: "mask-shape" }, svg);
  }
  if (state.roi) {
    const pts = state.roi.rectangle ? rectPoints(state.roi.rectangle) : state.roi.polygon;
    el("polygon", { points: pointsAttr(pts), fill: "none", stroke: "#4da3ff",
                    "stroke-width": 2 * px, id: "roi-shape" }, svg);
  }
  if (state.distance) {
    const [a, b] = [state.distance.from, state.distance.to];
    el("line", { x1: a[0], y1: a[1], x2: b[0], y2: b[1], stroke: "#7fff7f", "stroke-width": 2 * px }, svg);
  }
  if (state.vectors) {
    const v = state.vectors;
    let max = 0;
    v.u.forEach((u, i) => { if (v.usable[i]) max = Math.max(max, Math.hypot(u, v.v[i])); });
    const spacing = v.xs.length > 1 ? v.xs[1] - v.xs[0] : 16;
    const s = max > 0 ? (0.9 * spacing) / max : 1;
    const g = el("g", { "stroke-width": 1.5 * px }, svg);
    v.ys.forEach((y, iy) => v.xs.forEach((x, ix) => {
      const k = iy * v.nx + ix;
      if (!Number.isFinite(v.u[k]) || !Number.isFinite(v.v[k])) return;
      el("line", { x1: x, y1: y, x2: x + s * v.u[k], y2: y + s * v.v[k],
                   stroke: v.usable[k] ? "#00e000" : "#ff3030" }, g);
    }));
  }
  if (state.tool === "edit") {
    if (state.mask) handles(state.mask.polygon, "mask", svg);
    if (state.roi) handles(state.roi.rectangle ? rectPoints(state.roi.rectangle) : state.roi.polygon, "roi", svg);
    if (state.distance) handles([state.distance.from, state.distance.to], "distance", svg);
  }
  if (state.draft.length) {
    el("polyline", { points: pointsAttr(state.draft), fill: "none", stroke: "#fff",
                     "stroke-dasharray": `${4 * px} ${3 * px}`, "stroke-width": 1.5 * px, id: "draft" }, svg);
    handles(state.draft, "draft", svg);
  }
}

function setTool(tool) {
  state.tool = state.tool === tool ? null : tool;
  state.draft = [];
  for (const b of document.querySelectorAll("#setup .tool")) {
    b.classList.toggle("on", b.id === `tool-${state.tool}`);
  }
  draw();
}

function finish() {
  const pts = state.draft;
  if (state.tool === "mask" && pts.length >= 3) {
    state.mask = { polygon: pts, outside: $("outside").checked };
    changed("mask");
  } else if (state.tool === "roi-poly" && pts.length >= 3) {
    state.roi = { polygon: pts };
    changed("roi");
  }
  state.draft = [];
  draw();
}

function click(event) {
  if (!state.tool || state.tool === "edit" || event.button !== 0) return;
  const p = toImage(event);
  state.draft.push(p);
  if (state.tool === "roi-rect" && state.draft.length === 2) {
    const [[ax, ay], [bx, by]] = state.draft;
    state.roi = { rectangle: [Math.min(ax, bx), Math.min(ay, by), Math.max(ax, bx), Math.max(ay, by)] };
    state.draft = [];
    changed("roi");
  } else if (state.tool === "distance" && state.draft.length === 2) {
    const mm = parseFloat($("distance-mm").value);
    state.distance = { from: state.draft[0], to: state.draft[1], mm: Number.isFinite(mm) ? mm : 1 };
    state.draft = [];
    changed("distance");
  }
  draw();
}

function startDrag(event) {
  const t = event.target;
  if (state.tool !== "edit" || !t.classList || !t.classList.contains("handle")) return;
  state.drag = { shape: t.dataset.shape, index: Number(t.dataset.index) };
  event.preventDefault();
}

function moveDrag(event) {
  if (!state.drag) return;
  const [x, y] = toImage(event);
  const { shape, index } = state.drag;
  if (shape === "mask") state.mask.polygon[index] = [x, y];
  if (shape === "distance") state.distance[index ? "to" : "from"] = [x, y];
  if (shape === "roi" && state.roi.polygon) state.roi.polygon[index] = [x, y];
  if (shape === "roi" && state.roi.rectangle) {
    const r = state.roi.rectangle;
    // Corner k of [x0, y0, x1, y1] in the order (x0,y0), (x1,y0), (x1,y1), (x0,y1).
    r[index === 0 || index === 3 ? 0 : 2] = x;
    r[index < 2 ? 1 : 3] = y;
  }
  changed(shape);
}

function endDrag() {
  if (!state.drag) return;
  const { shape } = state.drag;
  if (shape === "roi" && state.roi.rectangle) {
    const [x0, y0, x1, y1] = state.roi.rectangle;
    state.roi.rectangle = [Math.min(x0, x1), Math.min(y0, y1), Math.max(x0, x1), Math.max(y0, y1)];
  }
  state.drag = null;
  changed(shape);
}

function showFrame(k) {
  state.frame = k;
  const img = $("frame");
  img.onload = () => {
    state.width = img.naturalWidth;
    state.height = img.naturalHeight;
    img.dataset.frame = String(k);
    layout();
    draw();
  };
  img.src = url("/api/frame", { k, look: $("look").value });
  for (const b of $("strip").children) b.classList.toggle("on", Number(b.dataset.k) === k);
  state.vectors = null;
  refreshGrid();
}

let gridTimer = null;
function refreshGrid() {
  clearTimeout(gridTimer);
  gridTimer = setTimeout(guard(async () => {
    state.grid = await call("POST", "/api/grid", { k: state.frame }, edits());
    const g = state.grid;
    $("grid-info").textContent = `${g.nx} × ${g.ny} = ${g.nx * g.ny} vectors, windows ${g.window[0]}×${g.window[1]} every ${g.step[0]}×${g.step[1]} px`;
    draw();
  }), 150);
}

function adviceTable(advice) {
  const best = advice.recommended ? advice.recommended.args.join(" ") : null;
  const rows = advice.candidates.map((c) => {
    const args = c.args.join(" ");
    return `<tr class="${args === best ? "best" : ""}"><td>${args}</td><td>${c.rms_px.toFixed(4)}</td>` +
      `<td>${c.bias_px.toFixed(4)}</td><td>${c.step_px}</td><td>${c.seconds.toFixed(3)}</td></tr>`;
  });
  return `<table><tr><th>settings</th><th>rms px</th><th>bias px</th><th>step</th><th>s/pair</th></tr>${rows.join("")}</table>` +
    (best ? `<p>recommended: <code>tecpiv piv A B -o OUT ${best}</code></p>` : "<p>no candidate kept its vectors</p>");
}

async function loadProject() {
  const p = await call("GET", "/api/project");
  state.project = p;
  state.mask = p.mask;
  state.roi = p.roi;
  state.distance = p.distance;
  state.dirty.clear();
  $("project").textContent = p.project;
  $("window").value = p.window ?? "";
  $("step").value = p.step ?? "";
  $("window").disabled = $("step").disabled = p.passes;
  $("steps").value = p.steps.join(",");
  if (p.distance) $("distance-mm").value = p.distance.mm;
  const strip = $("strip");
  strip.replaceChildren();
  p.frames.forEach((name, k) => {
    const b = document.createElement("button");
    b.dataset.k = k;
    b.title = `${k}: ${name}`;
    const img = document.createElement("img");
    img.src = url("/api/frame", { k, look: "raw" });
    img.alt = name;
    b.appendChild(img);
    b.onclick = () => showFrame(k);
    strip.appendChild(b);
  });
  showFrame(Math.min(state.frame, p.frames.length - 1));
}

async function save() {
  const saved = await call("POST", "/api/save", {}, edits());
  await loadProject();
  status(`saved ${saved.saved}`);
}

async function runBatch() {
  if (state.dirty.size) await save();
  const { job: id } = await call("POST", "/api/run");
  $("run-state").textContent = "running";
  const result = await job(id, (s) => {
    $("progress").max = Math.max(s.total, 1);
    $("progress").value = s.done;
    $("run-state").textContent = `${s.done} of ${s.total} pairs`;
  });
  $("run-state").textContent = result.partial ? "done, some pairs failed" : "done";
  $("run-state").dataset.done = "1";
  await loadSeries();
  tab("results");
}

// ---- results: the series' figures as `tecpiv render` draws them

function tab(name) {
  $("setup").hidden = name !== "setup";
  $("results").hidden = name !== "results";
  $("tab-setup").classList.toggle("on", name === "setup");
  $("tab-results").classList.toggle("on", name === "results");
}

function figureParams() {
  return { frame: $("slider").value, show: $("show").value, vectors_of: $("vectors-of").value, over: $("over").value };
}

async function loadSeries() {
  const s = await call("GET", "/api/series");
  state.series = s;
  $("slider").max = s.steps - 1;
  const show = $("show");
  const keep = show.value || "mag";
  show.replaceChildren();
  for (const q of s.quantities) {
    const o = document.createElement("option");
    o.value = o.textContent = q;
    show.appendChild(o);
  }
  show.value = s.quantities.includes(keep) ? keep : s.quantities[0];
  await showFigure();
}

let figureRequest = 0;
async function showFigure() {
  if (!state.series) return;
  const mine = ++figureRequest;
  const params = figureParams();
  const f = await call("GET", "/api/render", params);
  if (mine !== figureRequest) return;
  state.figure = f;
  const k = Number(params.frame);
  $("step-label").textContent = state.series.captions[k] || `step ${k}`;
  $("command").textContent = f.command;
  const img = $("figure");
  img.dataset.frame = "";
  img.onload = () => { img.dataset.frame = String(k); img.dataset.show = params.show; };
  img.src = url("/api/file", { path: f.file, v: Date.now() });
}

function figureToImage(event) {
  const img = $("figure");
  const r = img.getBoundingClientRect();
  const scale = img.naturalWidth / r.width;
  const fx = (event.clientX - r.left) * scale;
  const fy = (event.clientY - r.top) * scale;
  const p = state.figure.plot;
  const [w, h] = state.series.image;
  if (fx < p.x || fy < p.y || fx > p.x + p.w || fy > p.y + p.h) return null;
  return [((fx - p.x) * w) / p.w - 0.5, ((fy - p.y) * h) / p.h - 0.5];
}

let hoverBusy = false;
async function hover(event) {
  if (!state.figure || hoverBusy) return;
  const p = figureToImage(event);
  if (!p) return;
  hoverBusy = true;
  try {
    const v = await call("GET", "/api/value", { frame: $("slider").value, show: $("show").value, x: p[0], y: p[1] });
    const num = (x) => (x === null ? "—" : x.toPrecision(4));
    $("hover").textContent = `x ${p[0].toFixed(1)}, y ${p[1].toFixed(1)} px: ${v.show} ${num(v.value)} ${v.units}; u ${num(v.u)}, v ${num(v.v)} ${v.length_unit}`;
  } finally {
    hoverBusy = false;
  }
}

async function figureClick(event) {
  if (!$("profile-tool").classList.contains("on") || !state.figure) return;
  const p = figureToImage(event);
  if (!p) return;
  state.profile.push(p);
  if (state.profile.length < 2) {
    status("profile: click its end");
    return;
  }
  const [a, b] = state.profile;
  state.profile = [];
  const r = await call("GET", "/api/profile", {
    frame: $("slider").value, show: $("show").value, from: `${a[0]},${a[1]}`, to: `${b[0]},${b[1]}`,
  });
  $("profile-img").hidden = false;
  $("profile-img").src = url("/api/file", { path: r.png, v: Date.now() });
  $("profile-link").hidden = false;
  $("profile-link").href = url("/api/file", { path: r.csv });
  $("profile-link").download = "profile.csv";
  $("profile-csv").textContent = r.text;
  $("command").textContent = r.command;
  status("profile drawn");
}

async function exportFigures() {
  status("exporting …");
  const r = await call("POST", "/api/export", figureParams());
  $("exported").innerHTML = "";
  for (const f of r.files) {
    const a = document.createElement("a");
    a.href = url("/api/file", { path: f });
    a.textContent = f;
    a.target = "_blank";
    $("exported").appendChild(a);
    $("exported").appendChild(document.createElement("br"));
  }
  status(`exported ${r.files.length} files`);
}

// ---- wiring

function init() {
  $("tab-setup").onclick = () => tab("setup");
  $("tab-results").onclick = guard(async () => { await loadSeries(); tab("results"); });
  $("look").onchange = () => showFrame(state.frame);
  $("zoom-in").onclick = () => { state.zoom = Math.min(8, state.zoom * 2); layout(); draw(); };
  $("zoom-out").onclick = () => { state.zoom = Math.max(0.125, state.zoom / 2); layout(); draw(); };
  for (const t of ["mask", "roi-rect", "roi-poly", "distance", "edit"]) $(`tool-${t}`).onclick = () => setTool(t);
  $("finish").onclick = finish;
  $("delete-mask").onclick = () => { state.mask = null; changed("mask"); };
  $("delete-roi").onclick = () => { state.roi = null; changed("roi"); };
  $("delete-distance").onclick = () => { state.distance = null; state.dirty.delete("distance"); draw(); };
  $("distance-mm").onchange = () => {
    const mm = parseFloat($("distance-mm").value);
    if (state.distance && Number.isFinite(mm)) { state.distance.mm = mm; changed("distance"); }
  };
  $("outside").onchange = () => { if (state.mask) { state.mask.outside = $("outside").checked; changed("mask"); } };
  for (const key of ["window", "step", "steps"]) {
    $(key).onchange = () => { state.dirty.add(key); refreshGrid(); };
  }
  const svg = $("overlay");
  svg.addEventListener("click", click);
  svg.addEventListener("dblclick", (e) => { e.preventDefault(); state.draft.pop(); finish(); });
  svg.addEventListener("mousedown", startDrag);
  window.addEventListener("mousemove", moveDrag);
  window.addEventListener("mouseup", endDrag);
  $("save").onclick = guard(save);
  $("run").onclick = guard(runBatch);
  $("try").onclick = guard(async () => {
    status("correlating the pair …");
    const { job: id } = await call("POST", "/api/try", { k: state.frame }, edits());
    state.vectors = await job(id);
    status(`pair ${state.vectors.pair.join("–")}: ${state.vectors.valid} valid of ${state.vectors.u.length} vectors`);
    draw();
  });
  $("advise").onclick = guard(async () => {
    status("advising …");
    const { job: id } = await call("POST", "/api/advise", { k: state.frame, max_displacement: $("max-shift").value }, edits());
    $("advice").innerHTML = adviceTable(await job(id));
    status("advice ready");
  });
  $("slider").oninput = guard(showFigure);
  $("show").onchange = guard(showFigure);
  $("vectors-of").onchange = guard(showFigure);
  $("over").onchange = guard(showFigure);
  $("profile-tool").onclick = () => { $("profile-tool").classList.toggle("on"); state.profile = []; };
  $("figure").addEventListener("mousemove", guard(hover));
  $("figure").addEventListener("click", guard(figureClick));
  $("export").onclick = guard(exportFigures);
  guard(loadProject)();
}

init();
