// quadcrl dashboard: the job table (polled), one job's live curves (Server-Sent Events from
// /api/jobs/JOB/events), its evaluations, and the flight of its best policy. Every URL
// carries the run's token; the server refuses requests without it.
"use strict";

const token = new URLSearchParams(location.search).get("token") || "";
const api = (path) => `${path}${path.includes("?") ? "&" : "?"}token=${encodeURIComponent(token)}`;
const $ = (selector) => document.querySelector(selector);

// The curves: metrics.csv's columns (and progress events' fields) against env steps.
const curves = ["mean_return", "kl", "entropy", "value_loss", "steps_per_s"];
const state = { selected: null, source: null, points: new Map(), evals: new Map(), charts: {} };

function formatNumber(v, digits = 4) {
  if (v === undefined || v === null || Number.isNaN(v)) return "";
  return Math.abs(v) >= 1e5 ? v.toExponential(2) : Number(v.toPrecision(digits)).toString();
}

function formatDuration(s) {
  if (!Number.isFinite(s) || s < 0) return "";
  if (s < 60) return `${Math.round(s)} s`;
  if (s < 3600) return `${Math.floor(s / 60)} min ${Math.round(s % 60)} s`;
  return `${Math.floor(s / 3600)} h ${Math.round((s % 3600) / 60)} min`;
}

// Until the step budget at the current rate, or the time budget if that comes first.
function eta(job) {
  if (job.state !== "running" || !(job.steps_per_s > 0)) return "";
  let left = (job.max_steps - job.env_steps) / job.steps_per_s;
  if (job.max_seconds > 0) left = Math.min(left, job.max_seconds - job.wall_s);
  return formatDuration(left);
}

function cell(row, text, className) {
  const td = row.insertCell();
  td.textContent = text;
  if (className) td.className = className;
  return td;
}

function renderJobs(jobs) {
  const body = $("#jobs tbody");
  body.replaceChildren();
  $("#no-jobs").hidden = jobs.length > 0;
  for (const job of jobs) {
    const row = body.insertRow();
    row.dataset.job = job.job;
    row.classList.toggle("selected", job.job === state.selected);
    cell(row, job.job);
    cell(row, job.state, `state-${job.state}`).title = job.error || "";
    cell(row, job.task);
    cell(row, job.mode);
    cell(row, job.workers);
    const fraction = job.max_steps > 0 ? Math.min(1, job.env_steps / job.max_steps) : 0;
    const progress = cell(row, "");
    const bar = document.createElement("span");
    bar.className = "bar";
    bar.appendChild(document.createElement("span")).style.width = `${(100 * fraction).toFixed(1)}%`;
    progress.append(bar, `${(100 * fraction).toFixed(1)} %`);
    cell(row, job.env_steps.toLocaleString("en"));
    cell(row, formatNumber(job.mean_return));
    cell(row, Math.round(job.steps_per_s).toLocaleString("en"));
    cell(row, eta(job));
    row.addEventListener("click", () => selectJob(job.job));
    if (job.job === state.selected) $("#job-state").textContent = job.state;
  }
}

async function refreshJobs() {
  try {
    const reply = await fetch(api("/api/jobs"));
    if (!reply.ok) throw new Error((await reply.json()).error);
    renderJobs((await reply.json()).jobs);
    $("#connection").textContent = "connected to quadcrld";
  } catch (e) {
    $("#connection").textContent = `quadcrld: ${e.message}`;
  }
}

function makeChart(id, label, color) {
  const figure = $(`#${id}`);
  figure.querySelector("div.uplot")?.remove();
  const options = {
    width: Math.max(260, figure.clientWidth - 8), height: 170, legend: { show: false },
    scales: { x: { time: false } },
    series: [{ label: "env steps" }, { label, stroke: color, width: 1.5, points: { show: false } }],
    axes: [{ size: 30 }, { size: 60 }],
  };
  return new uPlot(options, [[], []], figure);
}

function resetCharts() {
  for (const name of curves) state.charts[name] = makeChart(`chart-${name}`, name, "#3c78d8");
  state.charts.eval_return = makeChart("chart-eval_return", "evaluation return", "#d8663c");
  state.points.clear();
  state.evals.clear();
  redraw();
}

// Points by update, so that one sent twice (history and watch overlap) counts once.
function addPoint(p) {
  if (p.updates > 0 && !state.points.has(p.updates)) state.points.set(p.updates, p);
}

function addEvaluation(columns, row) {
  const e = Object.fromEntries(columns.map((c, i) => [c, row[i]]));
  state.evals.set(e.updates, e);
}

function setChart(name, xs, ys) {
  state.charts[name].setData([xs, ys]);
  $(`#chart-${name}`).dataset.points = xs.length;
}

function redraw() {
  const points = [...state.points.values()].sort((a, b) => a.updates - b.updates);
  const steps = points.map((p) => p.env_steps);
  for (const name of curves) setChart(name, steps, points.map((p) => p[name]));
  const evals = [...state.evals.values()].sort((a, b) => a.updates - b.updates);
  setChart("eval_return", evals.map((e) => e.env_steps), evals.map((e) => e.eval_mean_return));
  const body = $("#evals tbody");
  body.replaceChildren();
  for (const e of evals.slice().reverse()) {
    const row = body.insertRow();
    for (const v of [e.updates, e.env_steps, e.eval_mean_return, e.eval_min_return, e.eval_best_half_mean, e.eval_mean_steps])
      cell(row, formatNumber(v, 6));
  }
}

let redrawPending = false;
function scheduleRedraw() {  // at most one redraw a frame, however fast events come
  if (redrawPending) return;
  redrawPending = true;
  requestAnimationFrame(() => { redrawPending = false; redraw(); });
}

function onHistory(history) {
  const columns = history.metrics.columns;
  for (const row of history.metrics.rows) addPoint(Object.fromEntries(columns.map((c, i) => [c, row[i]])));
  for (const row of history.evals.rows) addEvaluation(history.evals.columns, row);
  $("#job-state").textContent = history.watching.state;
  scheduleRedraw();
}

function selectJob(job) {
  if (state.selected === job) return;
  state.source?.close();
  state.selected = job;
  $("#job").hidden = false;
  $("#job-title").textContent = job;
  $("#message").textContent = "";
  $("#flight").hidden = true;
  for (const row of document.querySelectorAll("#jobs tbody tr")) row.classList.toggle("selected", row.dataset.job === job);
  resetCharts();
  const source = new EventSource(api(`/api/jobs/${job}/events`));
  state.source = source;
  const on = (name, handle) => source.addEventListener(name, (e) => { if (state.source === source) handle(JSON.parse(e.data)); });
  on("history", onHistory);
  on("progress", (p) => { addPoint(p); scheduleRedraw(); });
  on("eval", (e) => { for (const row of e.rows) addEvaluation(e.columns, row); scheduleRedraw(); });
  on("end", (e) => { $("#job-state").textContent = e.state; source.close(); refreshJobs(); });
  on("interrupted", () => { $("#message").textContent = "the daemon is stopping; the job resumes when it restarts"; source.close(); });
  on("failure", (e) => { $("#message").textContent = e.error; source.close(); });
}

async function post(action) {
  const reply = await fetch(api(`/api/jobs/${state.selected}/${action}`), { method: "POST" });
  const body = await reply.json();
  if (!reply.ok) throw new Error(body.error);
  return body;
}

function button(id, action, done) {
  $(id).addEventListener("click", async () => {
    $(id).disabled = true;
    try {
      done(await post(action));
    } catch (e) {
      $("#message").textContent = e.message;
    } finally {
      $(id).disabled = false;
    }
  });
}

function drawPath(canvas, flight) {
  const g = canvas.getContext("2d");
  const xs = flight.x_m, ys = flight.y_m;
  const half = Math.max(0.02, ...xs.map(Math.abs), ...ys.map(Math.abs)) * 1.1;
  const scale = canvas.width / (2 * half);
  const px = (x) => canvas.width / 2 + x * scale, py = (y) => canvas.height / 2 - y * scale;
  g.clearRect(0, 0, canvas.width, canvas.height);
  g.strokeStyle = "#ddd";
  g.beginPath(); g.moveTo(px(-half), py(0)); g.lineTo(px(half), py(0)); g.moveTo(px(0), py(-half)); g.lineTo(px(0), py(half)); g.stroke();
  g.fillStyle = "#555";
  g.fillText(`±${half.toFixed(2)} m`, 4, 12);
  g.strokeStyle = "#3c78d8";
  g.beginPath();
  xs.forEach((x, i) => (i === 0 ? g.moveTo(px(x), py(ys[i])) : g.lineTo(px(x), py(ys[i]))));
  g.stroke();
  g.fillStyle = "#d8663c";
  g.fillRect(px(flight.target_x_m[0]) - 3, py(flight.target_y_m[0]) - 3, 6, 6);
}

function showFlight(flight) {
  $("#flight").hidden = false;
  $("#flight-title").textContent = `flight of ${flight.checkpoint.split("/").pop()} (${flight.task}, seed ${flight.seed})`;
  drawPath($("#flight-xy canvas"), flight);
  $("#flight-xy").dataset.points = flight.x_m.length;
  const figure = $("#flight-xt");
  figure.querySelector("div.uplot")?.remove();
  new uPlot({
    width: 420, height: 320, scales: { x: { time: false } },
    series: [{ label: "t (s)" }, { label: "x", stroke: "#3c78d8" }, { label: "y", stroke: "#d8663c" }],
    axes: [{}, { size: 60 }],  // room for a minus sign and three decimals
  }, [flight.time_s, flight.x_m, flight.y_m], figure);
  figure.dataset.points = flight.time_s.length;
  const m = flight.metrics;
  $("#flight-metrics").textContent = `survived ${m.survived_s.toFixed(1)} s · absement x ${m.absement_x.toFixed(3)}, y ${m.absement_y.toFixed(3)} m·s · σ x ${m.sigma_x.toFixed(4)}, y ${m.sigma_y.toFixed(4)} m · return ${m.episode_return.toFixed(1)}`;
  $("#message").textContent = "";
}

button("#cancel", "cancel", (r) => { $("#message").textContent = `${r.job}: ${r.state}`; refreshJobs(); });
button("#checkpoint", "checkpoint", (r) => { $("#message").textContent = `checkpoint requested: ${r.checkpoint}`; });
button("#fly", "fly", showFlight);
$("#fly").addEventListener("click", () => { $("#message").textContent = "flying…"; });

refreshJobs();
setInterval(refreshJobs, 2000);
