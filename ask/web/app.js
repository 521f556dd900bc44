// consim-ask page: draws the open query on the road (SVG, metres, y up), replays both cars,
// takes the answer of the configured method and shows the posterior after each answer.
"use strict";

const SVGNS = "http://www.w3.org/2000/svg";
const COLOUR_A = "#1565c0";
const COLOUR_B = "#e65100";
// One colour per segment (cycled past eight).
const SEGMENT_COLOURS = ["#2e7d32", "#c2185b", "#f9a825", "#6a1b9a", "#00838f", "#8d6e63", "#d84315", "#3949ab"];
const MARGIN = 8; // metres around the trajectories

let state = null;   // the last /api/state (or answer) response
let answers = [];   // every-segment answers being typed (codes or null)
let cursor = 0;     // every-segment row with the keyboard focus
let busy = false;   // an answer is being sent
let step = 0;       // replay step
let playing = false;
let lastFrame = 0;

window.consim = { get state() { return state; } };

function el(name, attrs, parent) {
  const e = document.createElementNS(SVGNS, name);
  for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
  if (parent) parent.appendChild(e);
  return e;
}

function points(xy) {
  return xy.map(p => p[0].toFixed(2) + "," + (-p[1]).toFixed(2)).join(" ");
}

function segColour(k) { return SEGMENT_COLOURS[k % SEGMENT_COLOURS.length]; }

function askedSegments(q) { return q.questions.map(x => x.segment); }

function drawScene() {
  const q = state.query, road = state.road;
  const svg = document.getElementById("scene");
  svg.replaceChildren();
  // The view: the trajectories and the other car with a margin, equal scale in x and y.
  const all = q.a.concat(q.b, q.npc);
  let x0 = Infinity, x1 = -Infinity, y0 = Infinity, y1 = -Infinity;
  for (const s of all) { x0 = Math.min(x0, s[0]); x1 = Math.max(x1, s[0]); y0 = Math.min(y0, s[1]); y1 = Math.max(y1, s[1]); }
  x0 -= MARGIN; x1 += MARGIN; y0 -= MARGIN; y1 += MARGIN;
  const w = x1 - x0, h = y1 - y0;
  svg.setAttribute("viewBox", `${x0} ${-y1} ${w} ${h}`);
  svg.setAttribute("preserveAspectRatio", "xMidYMid meet");
  const px = svg.clientWidth || 900;
  svg.style.height = Math.max(220, Math.min(520, px * h / w)) + "px";
  const pxh = parseFloat(svg.style.height) || 300;
  const unit = Math.max(w / px, h / pxh); // metres per screen pixel (equal scale, "meet")
  const gRoad = el("g", { id: "road" }, svg);
  el("rect", { x: x0, y: -y1, width: w, height: h, fill: "#e8efe6" }, gRoad);
  for (const l of road.lanes) el("polyline", { class: "lane-area", points: points(l), fill: "none", stroke: "#c9ccc9", "stroke-width": 2 * road.lane_half, "stroke-linejoin": "round" }, gRoad);
  for (const e of road.lane_edges) el("polyline", { class: "lane-edge", points: points(e), fill: "none", stroke: "#fff", "stroke-width": 0.2, "stroke-dasharray": "3 3" }, gRoad);
  for (const l of road.lanes) el("polyline", { class: "lane", points: points(l), fill: "none", stroke: "#b0b4b0", "stroke-width": 0.08 }, gRoad);
  for (const b of road.borders) el("polyline", { class: "border", points: points(b), fill: "none", stroke: "#333", "stroke-width": 0.35 }, gRoad);
  el("polyline", { class: "npc-route", points: points(road.npc_route), fill: "none", stroke: "#999", "stroke-width": 0.15, "stroke-dasharray": "0.6 1.2" }, gRoad);
  // Segments under the trajectories, each in its colour with its number.
  const asked = askedSegments(q);
  const gSeg = el("g", { id: "segments" }, svg);
  for (const s of q.segments) {
    const isAsked = asked.includes(s.index);
    const faint = q.ask === "segment" && !isAsked;
    const g = el("g", { class: "segment" + (isAsked ? " asked" : "") + (faint ? " faint" : ""), "data-k": s.index }, gSeg);
    const colour = faint ? "#9e9e9e" : segColour(s.index);
    const opacity = faint ? 0.25 : (q.ask === "segment" ? 0.75 : 0.45);
    for (const t of [q.a, q.b]) {
      const part = t.slice(s.start, s.end);
      if (part.length > 0) el("polyline", { points: points(part), fill: "none", stroke: colour, "stroke-width": 2.2, "stroke-linecap": "round", opacity }, g);
    }
    const mid = q.a[Math.min(q.a.length - 1, Math.floor((s.start + s.end) / 2))];
    if (mid) {
      const side = s.index % 2 === 0 ? -1 : 1; // alternate above / below the path
      const label = el("text", { x: mid[0], y: -mid[1] + side * 12 * unit + 5 * unit, "font-size": 15 * unit, fill: colour, stroke: "#fff", "stroke-width": 3 * unit, "text-anchor": "middle", class: "label" }, g);
      label.textContent = String(s.index + 1);
    }
  }
  el("polyline", { class: "npc", points: points(q.npc), fill: "none", stroke: "#555", "stroke-width": 0.3, "stroke-dasharray": "1 1" }, svg);
  el("polyline", { class: "traj traj-a", points: points(q.a), fill: "none", stroke: COLOUR_A, "stroke-width": 0.45 }, svg);
  el("polyline", { class: "traj traj-b", points: points(q.b), fill: "none", stroke: COLOUR_B, "stroke-width": 0.45 }, svg);
  const cars = el("g", { id: "cars" }, svg);
  for (const [id, colour] of [["car-npc", "#555"], ["car-a", COLOUR_A], ["car-b", COLOUR_B]]) {
    el("rect", { id, x: -2.25, y: -0.9, width: 4.5, height: 1.8, rx: 0.4, fill: colour, stroke: "#fff", "stroke-width": 0.15 }, cars);
  }
  const n = Math.max(q.a.length, q.b.length);
  const slider = document.getElementById("time");
  slider.max = Math.max(0, n - 1);
  step = Math.min(step, n - 1);
  placeCars();
}

function placeCar(id, traj) {
  const car = document.getElementById(id);
  if (!car || traj.length === 0) { if (car) car.style.display = "none"; return; }
  const s = traj[Math.min(step, traj.length - 1)];
  car.setAttribute("transform", `translate(${s[0]} ${-s[1]}) rotate(${-s[2] * 180 / Math.PI})`);
}

function placeCars() {
  const q = state.query;
  placeCar("car-a", q.a); placeCar("car-b", q.b); placeCar("car-npc", q.npc);
  document.getElementById("time").value = step;
  document.getElementById("clock").textContent = `t = ${((step + 1) * q.dt).toFixed(1)} s`;
}

function frame(t) {
  if (!playing) return;
  const q = state.query, n = Math.max(q.a.length, q.b.length);
  if (t - lastFrame >= q.dt * 1000) {
    lastFrame = t;
    step = (step + 1) % n;
    placeCars();
  }
  requestAnimationFrame(frame);
}

function setPlaying(p) {
  playing = p;
  document.getElementById("play").textContent = p ? "Pause" : "Play";
  if (p) requestAnimationFrame(t => { lastFrame = t; frame(t); });
}

function button(label, cls, id, onClick, parent) {
  const b = document.createElement("button");
  b.type = "button"; b.textContent = label; b.className = cls; b.id = id;
  b.addEventListener("click", onClick);
  parent.appendChild(b);
  return b;
}

function secs(s) { return (s * state.query.dt).toFixed(1); }

function drawControls() {
  const q = state.query;
  const box = document.getElementById("controls");
  box.replaceChildren();
  const title = document.getElementById("ask-title"), help = document.getElementById("ask-help");
  const eq = q.about_equal;
  if (q.ask === "every") {
    title.textContent = `Query ${q.id}: every segment`;
    help.textContent = "For each numbered segment, which car drives better there? Then send all answers.";
    q.questions.forEach((x, i) => {
      const row = document.createElement("div");
      row.className = "qrow" + (i === cursor ? " cursor" : "");
      row.id = `q-${i}`;
      row.style.borderLeftColor = segColour(x.segment);
      const label = document.createElement("span");
      label.textContent = `Segment ${x.segment + 1} (${secs(x.start)}–${secs(x.end)} s): `;
      row.appendChild(label);
      const choices = [["A", 1, "a"], ["B", -1, "b"]].concat(eq ? [["about equal", 0, "e"]] : []);
      for (const [text, code, key] of choices) {
        const b = button(text, key + (answers[i] === code ? " chosen" : ""), `q-${i}-${key}`, () => { if (busy) return; answers[i] = code; cursor = Math.min(i + 1, q.questions.length - 1); drawControls(); }, row);
        b.disabled = busy;
      }
      box.appendChild(row);
    });
    const ready = answers.length === q.questions.length && answers.every(a => a !== null && a !== undefined);
    const send = button("Send answers (Enter)", "send", "submit", () => submit(answers.slice()), box);
    send.disabled = busy || !ready;
  } else {
    if (q.ask === "segment") {
      const s = q.questions[0];
      title.textContent = `Query ${q.id}: segment ${s.segment + 1} only`;
      help.textContent = `Which car drives better in the highlighted segment ${s.segment + 1} (${secs(s.start)}–${secs(s.end)} s)?`;
    } else {
      title.textContent = `Query ${q.id}: the whole drive`;
      help.textContent = "Which car drives better over the whole drive?";
    }
    for (const [text, code, key] of [["A is better (A)", 1, "a"], ["B is better (B)", -1, "b"]].concat(eq ? [["About equal (E)", 0, "e"]] : [])) {
      button(text, key, `ans-${key}`, () => submit([code]), box).disabled = busy;
    }
  }
}

function drawPosterior() {
  const p = state.posterior;
  document.getElementById("count").textContent = String(p.answers);
  document.getElementById("info").textContent = state.query.information.toFixed(3);
  const box = document.getElementById("bars");
  box.replaceChildren();
  const pct = v => (50 + 50 * Math.max(-1, Math.min(1, v))) + "%";
  p.mean.forEach((m, i) => {
    const sd = p.sd[i];
    const row = document.createElement("div");
    row.className = "bar";
    row.innerHTML = `<span>${p.features[i]}</span><span class="track"><span class="zero"></span><span class="fill"></span><span class="spread"></span></span><span class="value"></span>`;
    const fill = row.querySelector(".fill"), spread = row.querySelector(".spread");
    fill.style.left = pct(Math.min(0, m)); fill.style.width = (50 * Math.min(1, Math.abs(m))) + "%";
    spread.style.left = pct(m - sd); spread.style.width = (50 * Math.min(2, 2 * sd)) + "%";
    row.querySelector(".value").textContent = `${m.toFixed(2)} ± ${sd.toFixed(2)}`;
    box.appendChild(row);
  });
}

function render() {
  const s = state.settings;
  document.getElementById("settings").textContent = `${s.scenario}, method ${s.method}, seed ${s.seed}; journal ${state.journal}`;
  drawScene();
  drawControls();
  drawPosterior();
  document.body.dataset.query = String(state.query.id);
  document.body.dataset.answers = String(state.posterior.answers);
}

function show(msg, error) {
  const st = document.getElementById("status");
  st.textContent = msg;
  st.className = error ? "error" : "";
}

function adopt(next) {
  const newQuery = !state || next.query.id !== state.query.id;
  state = next;
  if (newQuery) { answers = new Array(next.query.questions.length).fill(null); cursor = 0; step = 0; }
  render();
}

async function submit(codes) {
  if (busy) return;
  busy = true; drawControls();
  const id = state.query.id;
  try {
    const r = await fetch("/api/answer", { method: "POST", headers: { "Content-Type": "application/json" }, body: JSON.stringify({ query: id, answers: codes }) });
    const body = await r.json();
    if (!r.ok) {
      show(`Not accepted: ${body.error}`, true);
      // Another tab or a restart may have moved on: show the query the tool asks now.
      if (r.status === 409) { const s = await fetch("/api/state"); if (s.ok) { busy = false; adopt(await s.json()); } }
      return;
    }
    show(body.duplicate ? `Query ${id} was already answered (not applied twice).` : `Answer to query ${id} saved.`, false);
    busy = false;
    adopt(body);
  } catch (e) {
    show(`The tool did not answer (${e}); your answer may not be saved: reload the page.`, true);
  } finally {
    busy = false;
    if (state) drawControls();
  }
}

document.addEventListener("keydown", ev => {
  if (!state || ev.ctrlKey || ev.metaKey || ev.altKey) return;
  const q = state.query, k = ev.key.toLowerCase();
  const n = Math.max(q.a.length, q.b.length);
  if (k === " ") { setPlaying(!playing); ev.preventDefault(); return; }
  if (k === "arrowleft") { step = Math.max(0, step - 1); placeCars(); ev.preventDefault(); return; }
  if (k === "arrowright") { step = Math.min(n - 1, step + 1); placeCars(); ev.preventDefault(); return; }
  const code = { a: 1, b: -1, e: 0 }[k];
  if (q.ask === "every") {
    if (code !== undefined && (code !== 0 || q.about_equal) && !busy) {
      answers[cursor] = code; cursor = Math.min(cursor + 1, q.questions.length - 1); drawControls();
    } else if (k === "arrowdown") { cursor = Math.min(cursor + 1, q.questions.length - 1); drawControls(); ev.preventDefault(); }
    else if (k === "arrowup") { cursor = Math.max(cursor - 1, 0); drawControls(); ev.preventDefault(); }
    else if (/^[1-9]$/.test(k) && Number(k) <= q.questions.length) { cursor = Number(k) - 1; drawControls(); }
    else if (k === "enter") {
      if (answers.every(a => a !== null)) submit(answers.slice());
      else show("Answer every segment first.", true);
      ev.preventDefault();
    }
  } else if (code !== undefined && (code !== 0 || q.about_equal)) {
    submit([code]);
  }
});

document.getElementById("play").addEventListener("click", () => setPlaying(!playing));
document.getElementById("time").addEventListener("input", ev => { step = Number(ev.target.value); placeCars(); });
window.addEventListener("resize", () => { if (state) drawScene(); });

fetch("/api/state").then(r => r.json()).then(adopt).catch(e => show(`Cannot load the query: ${e}`, true));
