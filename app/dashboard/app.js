// The dispatch console: sign in with an API key, pick a line, plan it, upload and start it on a vehicle,
// and follow the flight. Everything goes through the service's REST API with the key in X-API-Key.

import { LineMap, SORTIE_COLOURS } from "/dashboard/map.js";

const ROLES = ["viewer", "planner", "dispatcher", "admin"];
const KEY = "towerpatrol-key";
const $ = (id) => document.getElementById(id);

const state = {
  key: sessionStorage.getItem(KEY), role: null, lines: [], line: null, profiles: [], vehicles: [],
  plan: null, nodes: {}, streamAbort: null, live: false, dispatch: null,
};
const map = new LineMap($("map-svg"), $("scale-bar"), $("scale-text"));

class ApiError extends Error {}

async function api(path, { method = "GET", body, raw = false } = {}) {
  const headers = { "X-API-Key": state.key };
  if (body !== undefined) headers["Content-Type"] = "application/json";
  const r = await fetch(path, { method, headers, body: body === undefined ? undefined : JSON.stringify(body) });
  if (!r.ok) {
    let detail = `${r.status} ${r.statusText}`;
    try { detail = (await r.json()).detail || detail; } catch { /* not problem+json */ }
    throw new ApiError(typeof detail === "string" ? detail : JSON.stringify(detail));
  }
  return raw ? r : r.status === 204 ? null : r.json();
}

function toast(message, error = false) {
  const t = $("toast");
  t.textContent = message;
  t.className = `toast show${error ? " error" : ""}`;
  clearTimeout(toast.timer);
  toast.timer = setTimeout(() => { t.className = "toast"; }, 5000);
}

const can = (role) => state.role !== null && ROLES.indexOf(state.role) >= ROLES.indexOf(role);
const km = (m) => `${(m / 1000).toFixed(2)} km`;
const minutes = (s) => `${(s / 60).toFixed(1)} min`;
const pct = (f) => `${Math.round(f * 100)} %`;
function text(tag, content, cls) {
  const e = document.createElement(tag);
  e.textContent = content;
  if (cls) e.className = cls;
  return e;
}

// --- sign in -------------------------------------------------------------------------------------

async function signIn(key) {
  state.key = key;
  const me = await api("/me");
  sessionStorage.setItem(KEY, key);
  state.role = me.role;
  $("key-name").textContent = me.name;
  $("role").textContent = me.role;
  $("login").hidden = true;
  $("console").hidden = false;
  $("who").hidden = false;
  applyRole();
  await loadReference();
}

function applyRole() {
  $("plan-btn").title = can("planner") ? "" : "planning needs the planner role";
  $("schedule-form").hidden = !can("planner");
  $("upload-btn").hidden = !can("dispatcher");
  $("upload-note").textContent = can("dispatcher") ? "" : "Uploading needs the dispatcher role.";
  updateButtons();
}

function updateButtons() {
  $("plan-btn").disabled = !(can("planner") && state.line && $("profile").value);
  const plan = state.plan;
  const flyable = plan && plan.status === "done" && plan.result && plan.result.feasible;
  $("upload-btn").disabled = !(can("dispatcher") && flyable && $("vehicle").value && !state.streamAbort);
}

$("login-form").addEventListener("submit", async (ev) => {
  ev.preventDefault();
  $("login-error").textContent = "";
  try { await signIn($("key-input").value.trim()); } catch (e) {
    state.key = null;
    $("login-error").textContent = e.message;
  }
});

$("logout-btn").addEventListener("click", () => {
  sessionStorage.removeItem(KEY);
  location.reload();
});

// --- reference data: lines, profiles, vehicles ----------------------------------------------------

async function loadReference() {
  const [lines, profiles, vehicles] = await Promise.all([
    api("/lines?limit=1000"), api("/uav-profiles?limit=1000"), api("/vehicles?limit=1000")]);
  state.lines = lines.data;
  state.profiles = profiles.data;
  state.vehicles = vehicles.data;
  const ul = $("lines");
  ul.replaceChildren();
  for (const line of state.lines) {
    const li = document.createElement("li");
    li.className = "line-item";
    li.dataset.id = line.id;
    li.append(text("span", line.name, "name"), text("span", `${line.tower_count} towers`, "meta"));
    li.addEventListener("click", () => selectLine(line.id));
    ul.append(li);
  }
  if (!state.lines.length) ul.append(text("li", "No lines yet.", "note"));
  fillSelect($("profile"), state.profiles, (p) => `${p.name} · ${p.cruise_speed_mps} m/s · ${minutes(p.endurance_s)}`);
  fillSelect($("vehicle"), state.vehicles, (v) => v.name);
  updateButtons();
}

function fillSelect(select, rows, label) {
  select.replaceChildren(...rows.map((r) => {
    const o = text("option", label(r));
    o.value = r.id;
    return o;
  }));
}

// --- a line: map, latest plan, schedules ----------------------------------------------------------

async function selectLine(id) {
  stopStream();
  state.line = state.lines.find((l) => l.id === id);
  for (const li of document.querySelectorAll(".line-item")) li.classList.toggle("active", Number(li.dataset.id) === id);
  const doc = await api(`/lines/${id}/geojson`);
  const towers = [], hangars = [];
  for (const f of doc.features) {
    const [lon, lat] = f.geometry.coordinates;
    if (f.properties.kind === "tower") towers.push({ ...f.properties, lat, lon });
    if (f.properties.kind === "hangar") hangars.push({ ...f.properties, lat, lon });
  }
  $("map-empty").hidden = true;
  $("attribution").textContent = doc.attribution || "";
  $("attribution").hidden = !doc.attribution;
  map.setLine({ towers, hangars });
  const vehicleProfile = state.vehicles[0] && state.vehicles[0].uav_profile_id;
  if (vehicleProfile) $("profile").value = vehicleProfile;
  const done = await api(`/plans?line_id=${id}&status=done&limit=1000`);
  const latest = done.data.sort((a, b) => b.id - a.id)[0];
  if (latest) await showPlan(await api(`/plans/${latest.id}`)); else clearPlan();
  await loadSchedules();
  updateButtons();
  if (latest) {
    const flown = (await api(`/dispatches?plan_id=${latest.id}&limit=1`)).data[0];
    if (flown) follow(flown.id);  // the plan's newest dispatch: replayed, and followed if still flying
  }
}

function clearPlan() {
  state.plan = null;
  $("plan-title").textContent = "No plan for this line yet";
  $("compare").replaceChildren();
  $("downloads").replaceChildren();
  $("sorties").tBodies[0].replaceChildren();
  map.setSorties([]);
}

// --- planning -------------------------------------------------------------------------------------

function weights() {
  const s = Number($("weight").value) / 100;
  return { alpha: Number((1 - s).toFixed(2)), beta: Number(s.toFixed(2)) };
}

$("weight").addEventListener("input", () => {
  const w = weights();
  $("weight-out").textContent = `α ${w.alpha.toFixed(2)} · β ${w.beta.toFixed(2)}`;
});

$("plan-btn").addEventListener("click", async () => {
  const body = { line_id: state.line.id, uav_profile_id: Number($("profile").value), ...weights(),
    time_limit_s: Number($("time-limit").value) };
  $("plan-btn").disabled = true;
  $("plan-note").textContent = "";
  setProgress(0, "queued");
  try {
    const accepted = await api("/plans", { method: "POST", body });
    let plan = await api(`/plans/${accepted.id}`);
    while (plan.status === "queued" || plan.status === "running") {
      setProgress(plan.progress, plan.status === "queued" ? "queued" : `${pct(plan.progress)}`
        + (plan.best_objective !== null ? ` · best ${plan.best_objective.toFixed(4)}` : ""));
      await new Promise((r) => setTimeout(r, 300));
      plan = await api(`/plans/${accepted.id}`);
    }
    if (plan.status !== "done") throw new ApiError(`plan ${plan.id} ${plan.status}: ${plan.status_reason || ""}`);
    setProgress(1, "done");
    await showPlan(plan);
  } catch (e) {
    $("plan-progress").hidden = true;
    $("plan-note").textContent = e.message;
    toast(e.message, true);
  } finally {
    updateButtons();
  }
});

function setProgress(fraction, label) {
  $("plan-progress").hidden = false;
  $("plan-bar").style.width = pct(fraction).replace(" ", "");
  $("plan-progress-text").textContent = label;
}

async function showPlan(plan) {
  state.plan = plan;
  const result = plan.result;
  const doc = await api(`/plans/${plan.id}/geojson`);
  state.nodes = {};
  const sorties = [];
  for (const f of doc.features) {
    if (f.properties.kind === "sortie") sorties.push({ seq: f.properties.seq, coords: f.geometry.coordinates });
    else state.nodes[f.properties.id] = { lon: f.geometry.coordinates[0], lat: f.geometry.coordinates[1], kind: f.properties.kind };
  }
  map.setSorties(sorties);
  const profile = state.profiles.find((p) => p.id === plan.uav_profile_id);
  const tbody = $("sorties").tBodies[0];
  tbody.replaceChildren(...result.sorties.map((s, k) => {
    const tr = document.createElement("tr");
    const sw = text("span", "", "swatch");
    sw.style.background = SORTIE_COLOURS[k % SORTIE_COLOURS.length];
    const first = document.createElement("td");
    first.append(sw, ` ${k + 1}`);
    const used = profile ? ` (${pct(s.energy_s / profile.endurance_s)})` : "";
    const left = profile ? ` (${pct(s.reserve_left_s / profile.endurance_s)})` : "";
    tr.append(first, text("td", `${s.from} → ${s.to}`), text("td", s.towers.join(" · ")), text("td", km(s.distance_m)),
      text("td", minutes(s.energy_s) + used), text("td", minutes(s.reserve_left_s) + left));
    return tr;
  }));
  const links = $("downloads");
  links.replaceChildren(text("span", "Mission files:", "meta"));
  result.sorties.forEach((_, k) => {
    for (const [fmt, label] of [["plan", ".plan"], ["wpl", "WPL"]]) {
      const a = text("a", `${k + 1} ${label}`, "download");
      a.href = "#";
      a.addEventListener("click", (ev) => { ev.preventDefault(); download(plan.id, k + 1, fmt); });
      links.append(a);
    }
  });
  await showComparison(plan);
  // the title last: once it names the plan, everything of the plan is shown
  $("plan-title").textContent = `Plan #${plan.id} · ${result.sorties.length} sorties · ${km(result.distance_m)}`
    + ` · α ${plan.alpha} β ${plan.beta}` + (result.feasible ? "" : " · NOT FEASIBLE");
  updateButtons();
}

async function download(planId, sortie, fmt) {
  try {
    const r = await api(`/plans/${planId}/missions/${sortie}?format=${fmt}`, { raw: true });
    const name = /filename="([^"]+)"/.exec(r.headers.get("Content-Disposition") || "")?.[1] || `sortie-${sortie}`;
    const a = document.createElement("a");
    a.href = URL.createObjectURL(await r.blob());
    a.download = name;
    a.click();
    URL.revokeObjectURL(a.href);
  } catch (e) { toast(e.message, true); }
}

async function showComparison(plan) {
  const box = $("compare");
  box.replaceChildren();
  const done = await api(`/plans?line_id=${plan.line_id}&status=done&limit=1000`);
  const previous = done.data.filter((p) => p.id < plan.id).sort((a, b) => b.id - a.id)[0];
  const now = plan.result;
  const rows = [["Distance", now.distance_m, previous?.metrics?.distance_m, km],
    ["Risk ratio sum", now.risk_ratio_sum, previous?.metrics?.risk_ratio_sum, (v) => v.toFixed(3)],
    ["Objective", now.objective, previous?.metrics?.objective, (v) => v.toFixed(4)],
    ["Sorties", now.sorties.length, previous?.metrics?.sorties, (v) => String(v)]];
  // how far from optimal the plan can at most be: its distance against a lower bound for any plan
  if (now.gap !== undefined && now.gap !== null) {
    rows.push(["Gap to bound", 100 * now.gap, previous?.metrics?.gap == null ? null : 100 * previous.metrics.gap,
      (v) => `${v.toFixed(1)} %`]);
  }
  box.append(text("span", previous ? `vs. previous plan #${previous.id} (α ${previous.alpha} β ${previous.beta})`
    : "no previous plan of this line to compare with", "meta"));
  for (const [label, value, before, fmt] of rows) {
    const cell = document.createElement("div");
    cell.className = "metric";
    cell.append(text("span", label, "label"), text("strong", fmt(value)));
    if (label === "Gap to bound") {
      cell.title = `no plan can be shorter than ${km(now.lower_bound_m)}; this one is at most ${fmt(value)} longer`;
    }
    if (before !== undefined && before !== null) {
      const delta = value - before;
      const d = text("span", `${delta > 0 ? "+" : delta < 0 ? "−" : "±"}${fmt(Math.abs(delta))}`,
        delta > 0 ? "delta up" : delta < 0 ? "delta down" : "delta");
      d.title = `previous: ${fmt(before)}`;
      cell.append(d);
    }
    box.append(cell);
  }
}

// --- dispatch -------------------------------------------------------------------------------------

$("vehicle").addEventListener("change", updateButtons);
$("profile").addEventListener("change", updateButtons);

$("upload-btn").addEventListener("click", () => {
  const vehicle = state.vehicles.find((v) => v.id === Number($("vehicle").value));
  const plan = state.plan;
  $("confirm-text").textContent = `Upload plan #${plan.id} (${plan.result.sorties.length} sorties, `
    + `${km(plan.result.distance_m)}, line “${state.line.name}”) to vehicle “${vehicle.name}” and start it?`;
  $("confirm").returnValue = "";
  $("confirm").showModal();
});

$("confirm").addEventListener("close", async () => {
  if ($("confirm").returnValue !== "ok") return;
  try {
    const dispatch = await api("/dispatches", { method: "POST",
      body: { plan_id: state.plan.id, vehicle_id: Number($("vehicle").value) } });
    follow(dispatch.id);
  } catch (e) { toast(e.message, true); }
});

function stopStream() {
  if (state.streamAbort) state.streamAbort.abort();
  state.streamAbort = null;
}

// Server-sent events read with fetch, so the key travels in a header rather than in the URL.
async function follow(dispatchId) {
  stopStream();
  const abort = new AbortController();
  state.streamAbort = abort;
  updateButtons();
  $("events").replaceChildren();
  $("dispatch-error").textContent = "";
  $("resume-btn").hidden = true;
  $("flown").hidden = true;
  $("flown").tBodies[0].replaceChildren();
  for (const id of ["dispatch-sortie", "dispatch-battery", "dispatch-position"]) $(id).textContent = "–";
  $("battery-bar").style.width = "0";
  map.setVehicle(null);
  state.live = false;
  $("dispatch-id").textContent = `#${dispatchId}`;
  state.dispatch = dispatchId;
  setStatus("pending");
  try {
    const r = await fetch(`/dispatches/${dispatchId}/stream`, { headers: { "X-API-Key": state.key }, signal: abort.signal });
    if (!r.ok) throw new ApiError(`stream: ${r.status}`);
    const reader = r.body.pipeThrough(new TextDecoderStream()).getReader();
    let buffer = "";
    for (;;) {
      const { value, done } = await reader.read();
      if (done) break;
      buffer += value;
      let cut;
      while ((cut = buffer.indexOf("\n\n")) >= 0) {
        const block = buffer.slice(0, cut);
        buffer = buffer.slice(cut + 2);
        const event = /^event: (.*)$/m.exec(block)?.[1];
        const data = /^data: (.*)$/m.exec(block)?.[1];
        if (event && data) onStream(event, JSON.parse(data));
      }
    }
  } catch (e) {
    if (e.name !== "AbortError") toast(e.message, true);
  } finally {
    if (state.streamAbort === abort) state.streamAbort = null;
    updateButtons();
  }
}

function setStatus(status) {
  const b = $("dispatch-status");
  b.textContent = status;
  b.className = `badge status-${status}`;
}

// A failed dispatch can fly the sorties it left, from the first one not done.
$("resume-btn").addEventListener("click", async () => {
  try {
    const dispatch = await api(`/dispatches/${state.dispatch}/resume`, { method: "POST" });
    follow(dispatch.id);
  } catch (e) { toast(e.message, true); }
});

function onStream(kind, data) {
  if (kind === "dispatch") {
    setStatus(data.status);
    $("dispatch-error").textContent = data.error || "";
    $("resume-btn").hidden = !(data.status === "failed" && can("dispatcher"));
    const steps = data.state?.steps;
    if (steps) {
      const k = steps.findIndex((s) => s !== "done");
      $("dispatch-sortie").textContent = k < 0 ? `all ${steps.length} done` : `${k + 1} of ${steps.length} · ${steps[k]}`;
    }
    if (data.telemetry) showTelemetry(data.telemetry);
    return;
  }
  const li = document.createElement("li");
  const time = new Date(data.time).toLocaleTimeString([], { hour12: false });
  const detail = Object.entries(data.detail).filter(([k]) => k !== "from_lat_lon")
    .map(([k, v]) => `${k} ${typeof v === "number" && v <= 1 && k.startsWith("battery") ? pct(v) : v}`).join(", ");
  li.append(text("time", time), text("span", data.sortie ? `S${data.sortie}` : "", "sortie-tag"),
    text("span", data.kind, "kind"), text("span", detail, "detail"));
  $("events").prepend(li);
  if (data.kind === "landed") showFlown(data);
  if (state.live) return;  // the vehicle's own reports are newer than what the events imply
  if (typeof data.detail.battery === "number") showBattery(data.detail.battery);
  const where = positionOf(data);
  if (where) {
    map.setVehicle(where);
    $("dispatch-position").textContent = where.label;
  }
}

// Each landed sortie's time in the air: as planned (priced with the vehicle's parameters) and as flown
// on the vehicle's clock; a sortie followed only after a restart has no flown time.
function showFlown(event) {
  const { planned_s: planned, flown_s: flown } = event.detail;
  if (typeof planned !== "number") return;
  const row = document.createElement("tr");
  const delta = typeof flown === "number" ? (flown - planned) / planned : null;
  row.append(text("td", `S${event.sortie}`), text("td", minutes(planned)),
    text("td", delta === null ? "not watched" : minutes(flown)),
    text("td", delta === null ? "–" : `${delta >= 0 ? "+" : "−"}${Math.abs(100 * delta).toFixed(1)} %`,
      delta === null ? "" : `delta ${Math.abs(delta) >= 0.05 ? "up" : ""}`));
  $("flown").tBodies[0].append(row);
  $("flown").hidden = false;
}

function showBattery(fraction) {
  $("dispatch-battery").textContent = pct(fraction);
  $("battery-bar").style.width = pct(fraction).replace(" ", "");
  $("battery-bar").className = fraction < 0.3 ? "low" : fraction < 0.5 ? "mid" : "";
}

// The plan's tower or hangar nearest to a position, and how far it is (metres, equirectangular).
function nearestNode(lat, lon) {
  let best = null;
  for (const [id, n] of Object.entries(state.nodes)) {
    const dx = (n.lon - lon) * 111320 * Math.cos((lat * Math.PI) / 180), dy = (n.lat - lat) * 111320;
    const d = Math.hypot(dx, dy);
    if (!best || d < best.d) best = { id, kind: n.kind, d };
  }
  return best;
}

// The vehicle's latest report, stored by the service about once a second while a dispatch flies:
// "in air · 412 m AMSL · 85 m from tower 12", or "on ground · hangar B" once it stands in one. Once the
// dispatch stops running it is the last report seen: "last report 10:42:07 · in air · …".
function showTelemetry(t) {
  state.live = true;
  const air = t.landed_state.toLowerCase().replace("_", " ");
  const near = nearestNode(t.latitude_deg, t.longitude_deg);
  let label = t.live ? air : `last report ${new Date(t.time).toLocaleTimeString([], { hour12: false })} · ${air}`;
  if (t.altitude_amsl_m !== null && air !== "on ground") label += ` · ${Math.round(t.altitude_amsl_m)} m AMSL`;
  if (near && near.d < 15) label += ` · ${near.kind} ${near.id}`;
  else if (near) label += ` · ${near.d < 1000 ? `${Math.round(near.d)} m` : km(near.d)} from ${near.kind} ${near.id}`;
  map.setVehicle({ lat: t.latitude_deg, lon: t.longitude_deg, label });
  $("dispatch-position").textContent = label;
  $("dispatch-position").className = t.live ? "" : "stale";
  if (t.battery_fraction !== null) showBattery(t.battery_fraction);
}

// The vehicle's last reported place, from the events: the tower it inspected or the hangar it is at.
function positionOf(event) {
  const sorties = state.plan?.result?.sorties || [];
  const sortie = event.sortie ? sorties[event.sortie - 1] : null;
  let id = null, label = null;
  if (event.detail.tower !== undefined) { id = event.detail.tower; label = `at tower ${id}`; }
  else if (event.detail.hangar !== undefined) { id = event.detail.hangar; label = `hangar ${id}`; }
  else if (sortie && ["pre-flight ok", "uploaded", "started", "dispatch started", "dispatch resumed"].includes(event.kind)) {
    id = sortie.from; label = `hangar ${id}`;
  }
  const node = id !== null ? state.nodes[id] : null;
  return node ? { ...node, label } : null;
}

// --- schedules ------------------------------------------------------------------------------------

async function loadSchedules() {
  const rows = (await api(`/schedules?line_id=${state.line.id}&limit=1000`)).data;
  const ul = $("schedules");
  ul.replaceChildren(...rows.map((s) => {
    const li = document.createElement("li");
    li.append(text("code", s.cron), text("span", ` α ${s.alpha} β ${s.beta} · ${s.time_limit_s} s`, "meta"),
      text("span", s.enabled ? "on" : "off", `badge ${s.enabled ? "status-done" : ""}`));
    return li;
  }));
  if (!rows.length) ul.append(text("li", "None for this line.", "note"));
}

$("schedule-form").addEventListener("submit", async (ev) => {
  ev.preventDefault();
  if (!state.line) return;
  try {
    await api("/schedules", { method: "POST", body: { line_id: state.line.id, uav_profile_id: Number($("profile").value),
      cron: $("cron").value.trim(), ...weights(), time_limit_s: Number($("time-limit").value) } });
    await loadSchedules();
    toast("Schedule added");
  } catch (e) { toast(e.message, true); }
});

if (state.key) signIn(state.key).catch(() => { sessionStorage.removeItem(KEY); state.key = null; });
