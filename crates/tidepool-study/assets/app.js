// Placeholder study client: welcome, scenarios on a canvas, survey, thanks.
"use strict";
const $ = (id) => document.getElementById(id);
let code = localStorage.getItem("tidepool-code");
let state = null;
let hover = null;

async function api(path, body) {
  const opts = body === undefined ? {} : {
    method: "POST", headers: { "Content-Type": "application/json" }, body: JSON.stringify(body),
  };
  const r = await fetch(path, opts);
  const j = await r.json().catch(() => ({ error: "bad answer from the server" }));
  if (!r.ok) throw new Error(j.error || r.statusText);
  $("error").textContent = "";
  return j;
}
const fail = (e) => { $("error").textContent = e.message; };

function show(s) {
  state = s;
  for (const id of ["welcome", "scenario", "survey", "done"]) $(id).hidden = true;
  if (s.stage === "scenario") { $("scenario").hidden = false; drawScenario(); }
  else if (s.stage === "survey") $("survey").hidden = false;
  else $("done").hidden = false;
}

function colour(v) { // fixed 0..20 map, low = blue, high = red
  const t = Math.max(0, Math.min(1, v / 20));
  return `hsl(${240 - 240 * t} 80% ${45 + 5 * t}%)`;
}

function geometry() {
  const sc = state.scenario, cv = $("grid");
  return { sc, cv, w: cv.width / sc.cols, h: cv.height / sc.rows };
}

function drawScenario() {
  const { sc, cv, w, h } = geometry();
  const ctx = cv.getContext("2d");
  const y = (row) => (sc.rows - 1 - row) * h; // row 0 is the south edge, drawn at the bottom
  ctx.fillStyle = "#000"; ctx.fillRect(0, 0, cv.width, cv.height);
  for (const s of sc.samples) { ctx.fillStyle = colour(s.value); ctx.fillRect(s.col * w, y(s.row), w, h); }
  ctx.strokeStyle = "#fff"; ctx.lineWidth = 2; ctx.beginPath();
  ctx.moveTo((sc.start.col + .5) * w, y(sc.start.row) + h / 2);
  for (const p of sc.waypoints) ctx.lineTo((p.col + .5) * w, y(p.row) + h / 2);
  ctx.stroke();
  ctx.strokeRect(sc.start.col * w + 2, y(sc.start.row) + 2, w - 4, h - 4);
  if (hover) { ctx.strokeStyle = "#ff0"; ctx.strokeRect(hover.col * w, y(hover.row), w, h); }
  $("title").textContent = state.practice ? "Practice map" : `Map ${state.position} of ${state.count}`;
  $("recorded").textContent = sc.samples.length;
  $("remaining").textContent = sc.budget_left;
  $("remaining").classList.toggle("low", sc.budget_left < 50);
  $("empty").hidden = !sc.done;
  document.querySelector(".ruler").style.width = `${(cv.clientWidth / sc.cols) * 10}px`;
}

function cellAt(ev) {
  const { sc, cv } = geometry();
  const r = cv.getBoundingClientRect();
  const col = Math.floor(((ev.clientX - r.left) / r.width) * sc.cols);
  const row = sc.rows - 1 - Math.floor(((ev.clientY - r.top) / r.height) * sc.rows);
  return col >= 0 && col < sc.cols && row >= 0 && row < sc.rows ? { col, row } : null;
}

let busy = false;
$("grid").addEventListener("pointermove", (ev) => { if (state && state.scenario) { hover = cellAt(ev); drawScenario(); } });
$("grid").addEventListener("pointerdown", async (ev) => {
  const sc = state && state.scenario, cell = sc && cellAt(ev);
  if (!cell || busy || sc.done) return;
  busy = true;
  const body = { scenario: sc.id, seq: sc.next_seq, col: cell.col, row: cell.row };
  try {
    const a = await api(`/api/participants/${encodeURIComponent(code)}/clicks`, body);
    sc.samples.push(...a.revealed); sc.waypoints.push(a.position);
    sc.budget_left = a.budget_left; sc.next_seq = a.seq + 1; sc.done = a.done;
    drawScenario();
  } catch (e) { fail(e); } finally { busy = false; }
});
$("finish").addEventListener("click", async () => {
  const sc = state.scenario;
  if (sc.budget_left > 0 && !confirm("You still have samples left. Finish this map?")) return;
  try { show(await api(`/api/participants/${encodeURIComponent(code)}/finish`, { scenario: sc.id })); } catch (e) { fail(e); }
});
$("join").addEventListener("submit", async (ev) => {
  ev.preventDefault();
  try {
    const s = await api("/api/participants", { code: $("code").value, name: $("name").value });
    code = s.code; localStorage.setItem("tidepool-code", code); show(s);
  } catch (e) { fail(e); }
});
$("surveyform").addEventListener("submit", async (ev) => {
  ev.preventDefault();
  const strategies = [...document.querySelectorAll("#surveyform input[type=checkbox]:checked")].map((c) => c.value);
  const body = { strategy: $("strategy").value, changed: $("changed").value, strategies, other: $("other").value };
  try { show(await api(`/api/participants/${encodeURIComponent(code)}/survey`, body)); } catch (e) { fail(e); }
});
if (code) api(`/api/participants/${encodeURIComponent(code)}`).then(show).catch(() => localStorage.removeItem("tidepool-code"));
