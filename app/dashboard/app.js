// The dispatch console: sign in with an API key, pick a line, plan it, upload and start it on a vehicle,
// and follow the flight; see the whole fleet, plan and fly several vehicles at once, and follow a
// campaign's calendar. Everything goes through the service's REST API with the key in X-API-Key.

import { LineMap, SORTIE_COLOURS } from "/dashboard/map.js";
import { compareSelect, missionPicker, planRow, previousOf } from "/dashboard/plans.js";
import { HERE, scheduleEditor, scheduleRow } from "/dashboard/schedules.js";
import { ACTIVE, departure, dispatchRow, distanceText, eventText, foldedError, metresBetween, sortieText } from "/dashboard/dispatches.js";
import { clock, el, km } from "/dashboard/text.js";

const ROLES = ["viewer", "planner", "dispatcher", "admin"];
const KEY = "towerpatrol-key";
const $ = (id) => document.getElementById(id);

const state = {
  key: sessionStorage.getItem(KEY), role: null, lines: [], line: null, profiles: [], vehicles: [],
  plan: null, nodes: {}, streamAbort: null, live: false, dispatch: null, followVehicle: null,
  hangars: [], hangarsById: {}, dispatches: [], plansInfo: {}, tracks: {}, picked: new Set(),
  fleetPlan: null, fleetFlown: null, campaign: null, confirmAction: null, ticks: 0,
  planList: [], planCount: 0, compareWith: null, newestSeen: {}, dispatchRows: "",
};
const map = new LineMap($("map"));
window.tpMap = map;  // what the map draws, for tests and scripts (LineMap.counts)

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
  t.textContent = message.length > 300 ? `${message.slice(0, 280)}…` : message;
  t.className = `toast show${error ? " error" : ""}`;
  clearTimeout(toast.timer);
  toast.timer = setTimeout(() => { t.className = "toast"; }, 5000);
}

const can = (role) => state.role !== null && ROLES.indexOf(state.role) >= ROLES.indexOf(role);
const minutes = (s) => `${(s / 60).toFixed(1)} min`;
const pct = (f) => `${Math.round(f * 100)} %`;
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
function duration(s) {
  if (s < 3600) return minutes(s);
  const h = Math.floor(s / 3600);
  return `${h} h ${Math.round((s - 3600 * h) / 60)} min`;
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
  $("fleet-plan-btn").hidden = !can("planner");
  $("fly-fleet-btn").hidden = !can("dispatcher");
  updateButtons();
}

function updateButtons() {
  $("plan-btn").disabled = !(can("planner") && state.line && $("profile").value) || state.planning;
  const plan = state.plan;
  const flyable = plan && plan.status === "done" && plan.result && plan.result.feasible;
  $("upload-btn").disabled = !(can("dispatcher") && flyable && $("vehicle").value && !state.streamAbort);
  $("fleet-plan-btn").disabled = !(can("planner") && state.line && pickedVehicles().length > 0);
  const fleet = state.fleetPlan;
  $("fly-fleet-btn").disabled = !(can("dispatcher") && fleet && fleet.status === "done"
    && fleet.result?.fleet?.vehicles.some((v) => v.plan_id) && state.fleetFlown !== fleet.id);
  $("campaign-plan-btn").disabled = !(can("planner") && state.campaign);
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
  await loadHangars();
  const ul = $("lines");
  ul.replaceChildren();
  for (const line of state.lines) {
    const li = document.createElement("li");
    li.className = "line-item";
    li.dataset.id = line.id;
    li.append(el("span", line.name, "name"), el("span", `${line.tower_count} towers`, "meta"));
    li.addEventListener("click", () => selectLine(line.id));
    ul.append(li);
  }
  if (!state.lines.length) ul.append(el("li", "No lines yet.", "note"));
  fillSelect($("profile"), state.profiles, (p) => `${p.name} · ${p.cruise_speed_mps} m/s · ${minutes(p.endurance_s)}`);
  fillSelect($("vehicle"), state.vehicles, (v) => v.name);
  updateButtons();
  if (!state.fleetTimer) pollFleet();
}

async function loadHangars() {
  state.hangars = (await api("/hangars?limit=1000")).data;
  state.hangarsById = Object.fromEntries(state.hangars.map((h) => [h.id, h]));
}

function fillSelect(select, rows, label) {
  select.replaceChildren(...rows.map((r) => {
    const o = el("option", label(r));
    o.value = r.id;
    return o;
  }));
}

// --- a line: map, its plans, schedules -----------------------------------------------------------

// The line's terrain under the map, when it has DEM rasters (404: none); dropped if another line was
// picked meanwhile. Any other failure leaves the map without it and says so.
async function loadHillshade(id) {
  try {
    const r = await fetch(`/lines/${id}/terrain/hillshade`, { headers: { "X-API-Key": state.key } });
    if (r.status === 404) return;
    if (!r.ok) throw new ApiError(`${r.status} ${r.statusText}`);
    const extent = r.headers.get("X-Extent").split(",").map(Number);
    const image = await r.blob();
    const rasters = await api(`/lines/${id}/terrain?limit=3`);
    if (state.line?.id !== id) return;
    map.setHillshade({ url: URL.createObjectURL(image), extent, names: rasters.data.map((x) => x.name),
      count: rasters.count });
  } catch (e) {
    toast(`the line's terrain is not shown: ${e.message}`, true);
  }
}

async function selectLine(id) {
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
  loadHillshade(id);  // not awaited: the plan and the rest need not wait for the terrain
  state.tracks = {};
  await loadHangars();
  chooseVehicleAt(id);
  const vehicle = selectedVehicle();
  if (vehicle) $("profile").value = vehicle.uav_profile_id;
  fillHangarPicks();
  fillStartHangar();
  await loadPlans();
  // the line's newest plan, and its newest fleet plan (no route of its own: its vehicles' plans have them)
  const done = state.planList.filter((p) => p.status === "done");
  const latest = done.find((p) => !p.fleet), fleet = done.find((p) => p.fleet);
  state.compareWith = null;
  if (latest) await showPlan(await api(`/plans/${latest.id}`)); else clearPlan();
  await showFleetPlan(fleet ? await api(`/plans/${fleet.id}`) : null);
  await loadSchedules();
  await loadCampaigns();
  renderFleet();
  updateButtons();
  await followSelectedVehicle();  // the Live panel follows the vehicle chosen, whatever plan is shown
}

// The vehicle chosen for a line: the one chosen already if it stands at the line or flies, else the
// first standing in one of its hangars.
function chooseVehicleAt(lineId) {
  const at = (v) => state.hangarsById[v.hangar_id]?.line_id === lineId;
  const v = selectedVehicle();
  if (v && (at(v) || v.state === "flying")) return;
  const here = state.vehicles.find(at);
  if (here) $("vehicle").value = here.id;
}

const selectedVehicle = () => state.vehicles.find((v) => v.id === Number($("vehicle").value)) || null;
const vehicleName = (id) => state.vehicles.find((v) => v.id === id)?.name || `vehicle #${id}`;

// The plans of the line, newest first, every status: the history a dispatcher opens, compares, deletes.
async function loadPlans() {
  const page = await api(`/plans?line_id=${state.line.id}&limit=200`);
  state.planList = page.data;
  state.planCount = page.count;
  renderPlans();
}

function renderPlans() {
  const shown = state.plan?.id ?? null;
  const ul = $("plan-list");
  const flown = new Set(state.dispatches.map((d) => d.plan_id));  // a flown plan stays, the record of the flight
  state.flownPlans = [...flown].sort().join();
  ul.replaceChildren(...state.planList.map((p) => planRow(p, { shown: p.fleet ? state.fleetPlan?.id ?? null : shown,
    vehicleName, canDelete: can("planner") && !flown.has(p.id), onOpen: openPlan, onCompare: (q) => compareWith(q.id),
    onDelete: deletePlan })));
  if (!state.planList.length) ul.append(el("li", "No plans of this line yet.", "note"));
  $("plans-count").textContent = String(state.planCount);
}

async function openPlan(summary) {
  try {
    const plan = await api(`/plans/${summary.id}`);
    if (plan.result?.fleet) await showFleetPlan(plan);
    else {
      state.compareWith = null;
      await showPlan(plan);
    }
    renderPlans();
  } catch (e) { toast(e.message, true); }
}

function compareWith(planId) {
  state.compareWith = planId;
  if (state.plan) showComparison(state.plan);
}

function deletePlan(p) {
  const figures = p.metrics.sorties === null ? "" : `, ${p.metrics.sorties} sorties, ${km(p.metrics.distance_m)}`;
  confirmThen("Delete the plan?", `Delete plan #${p.id} (${p.status}${figures}) of line “${state.line.name}”? `
    + "It cannot be undone.", "Delete", async () => {
    await api(`/plans/${p.id}`, { method: "DELETE" });
    toast(`Plan #${p.id} deleted`);
    if (state.compareWith === p.id) state.compareWith = null;
    await loadPlans();
    if (state.plan?.id === p.id) {
      const next = state.planList.find((q) => q.status === "done" && !q.fleet);
      if (next) await showPlan(await api(`/plans/${next.id}`)); else clearPlan();
    } else if (state.fleetPlan?.id === p.id) await showFleetPlan(null);
    else if (state.plan) showComparison(state.plan);
    renderPlans();
  });
}

function clearPlan() {
  state.plan = null;
  state.nodes = {};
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

const lineHangars = () => state.hangars.filter((h) => h.line_id === state.line?.id);

// The hangars a plan may use, ticked: the line's active ones unless the dispatcher says otherwise.
function fillHangarPicks() {
  $("plan-hangars").replaceChildren(...lineHangars().map((h) => {
    const box = document.createElement("input");
    box.type = "checkbox";
    box.value = h.id;
    box.checked = h.status === "active";
    box.addEventListener("change", updateFerry);
    const label = document.createElement("label");
    label.title = h.status === "active" ? `${h.battery_sets} battery sets` : `${h.status}: not used unless ticked`;
    label.append(box, ` ${h.name}`);
    return label;
  }));
}

// Where the plan starts: by default where the chosen vehicle stands (the service starts a vehicle's
// plan there), else the hangar nearest the line's first tower; or any hangar of the line.
function fillStartHangar() {
  const v = selectedVehicle();
  const hangars = lineHangars();
  const stands = v && hangars.find((h) => h.id === v.hangar_id);
  const select = $("start-hangar");
  const before = select.value;
  const auto = el("option", stands ? `where ${v.name} stands (${stands.name})` : "nearest the line's first tower");
  auto.value = "";
  select.replaceChildren(auto, ...hangars.map((h) => {
    const o = el("option", h.name + (h.id === stands?.id ? ` · ${v.name} here` : "") + (h.status === "active" ? "" : ` · ${h.status}`));
    o.value = h.id;
    return o;
  }));
  select.value = hangars.some((h) => String(h.id) === before) ? before : "";
  updateFerry();
}

$("start-hangar").addEventListener("change", updateFerry);

const pickedHangars = () => [...document.querySelectorAll("#plan-hangars input")].filter((b) => b.checked).map((b) => Number(b.value));

// The vehicle a plan is made for: the chosen one, if it flies the profile and stands in a hangar the plan uses.
function planVehicle() {
  const v = selectedVehicle();
  const ok = v && v.uav_profile_id === Number($("profile").value) && pickedHangars().includes(v.hangar_id);
  return ok ? v : null;
}

// A start away from where the vehicle stands may fly it there first (ferry).
function updateFerry() {
  const v = planVehicle();
  const start = Number($("start-hangar").value);
  $("ferry-row").hidden = !(v && start && start !== v.hangar_id);
  if (v) $("ferry-text").textContent = `fly ${v.name} from ${state.hangarsById[v.hangar_id]?.name} there first (ferry)`;
}

function planBody() {
  const body = { line_id: state.line.id, uav_profile_id: Number($("profile").value), ...weights(),
    time_limit_s: Number($("time-limit").value) };
  const start = Number($("start-hangar").value);
  if (start) body.start_hangar_id = start;
  const picked = pickedHangars();
  const usual = lineHangars().filter((h) => h.status === "active").map((h) => h.id);
  if (picked.join() !== usual.join()) body.hangar_ids = picked;
  const v = planVehicle();
  if (v) body.vehicle_id = v.id;
  if (v && start && !$("ferry-row").hidden && $("ferry").checked) body.ferry = true;
  return body;
}

$("plan-btn").addEventListener("click", async () => {
  const body = planBody();
  state.planning = true;  // until this plan ends: the fleet's polls redraw the buttons meanwhile
  $("plan-btn").disabled = true;
  $("plan-note").textContent = "";
  setProgress(0, "queued");
  try {
    const accepted = await api("/plans", { method: "POST", body });
    $("plan-note").textContent = accepted.warnings.join(" ");
    let plan = await api(`/plans/${accepted.id}`);
    while (plan.status === "queued" || plan.status === "running") {
      setProgress(plan.progress, plan.status === "queued" ? "queued" : `${pct(plan.progress)}`
        + (plan.best_objective !== null ? ` · best ${plan.best_objective.toFixed(4)}` : ""));
      await new Promise((r) => setTimeout(r, 300));
      plan = await api(`/plans/${accepted.id}`);
    }
    if (plan.status !== "done") throw new ApiError(`plan ${plan.id} ${plan.status}: ${plan.status_reason || ""}`);
    setProgress(1, "done");
    state.compareWith = null;
    await loadPlans();
    await showPlan(plan);
    renderPlans();
  } catch (e) {
    $("plan-progress").hidden = true;
    foldedError($("plan-note"), e.message);
    toast(e.message, true);
  } finally {
    state.planning = false;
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
    const sw = el("span", "", "swatch");
    sw.style.background = SORTIE_COLOURS[k % SORTIE_COLOURS.length];
    const first = document.createElement("td");
    first.append(sw, ` ${k + 1}`);
    const used = profile ? ` (${pct(s.energy_s / profile.endurance_s)})` : "";
    const left = profile ? ` (${pct(s.reserve_left_s / profile.endurance_s)})` : "";
    tr.append(first, el("td", `${s.from} → ${s.to}`), el("td", s.towers.join(" · ")), el("td", km(s.distance_m)),
      el("td", minutes(s.energy_s) + used), el("td", minutes(s.reserve_left_s) + left));
    return tr;
  }));
  $("downloads").replaceChildren(...missionPicker(result.sorties.length, {
    zip: (fmt) => download(`/plans/${plan.id}/missions.zip?format=${fmt}`, `plan-${plan.id}-missions.zip`),
    one: (k, fmt) => download(`/plans/${plan.id}/missions/${k}?format=${fmt}`, `plan-${plan.id}-sortie-${k}`),
  }));
  showComparison(plan);
  // the title last: once it names the plan, everything of the plan is shown
  $("plan-title").textContent = `Plan #${plan.id} · ${result.sorties.length} sorties · ${km(result.distance_m)}`
    + ` · α ${plan.alpha} β ${plan.beta}` + (result.feasible ? "" : " · NOT FEASIBLE");
  updateButtons();
}

async function download(path, fallback) {
  try {
    const r = await api(path, { raw: true });
    const name = /filename="([^"]+)"/.exec(r.headers.get("Content-Disposition") || "")?.[1] || fallback;
    const a = document.createElement("a");
    a.href = URL.createObjectURL(await r.blob());
    a.download = name;
    a.click();
    URL.revokeObjectURL(a.href);
  } catch (e) { toast(e.message, true); }
}

// The plan's figures against another plan's: the previous plan of the line unless the dispatcher picks one.
function showComparison(plan) {
  const box = $("compare");
  box.replaceChildren();
  const previous = previousOf(plan, state.planList);
  const other = state.compareWith ? state.planList.find((p) => p.id === state.compareWith) || null : previous;
  const now = plan.result;
  const rows = [["Distance", now.distance_m, other?.metrics?.distance_m, km],
    ["Risk ratio sum", now.risk_ratio_sum, other?.metrics?.risk_ratio_sum, (v) => v.toFixed(3)],
    ["Objective", now.objective, other?.metrics?.objective, (v) => v.toFixed(4)],
    ["Sorties", now.sorties.length, other?.metrics?.sorties, (v) => String(v)]];
  // how far from optimal the plan can at most be: its distance against a lower bound for any plan
  if (now.gap !== undefined && now.gap !== null) {
    rows.push(["Gap to bound", 100 * now.gap, other?.metrics?.gap == null ? null : 100 * other.metrics.gap,
      (v) => `${v.toFixed(1)} %`]);
  }
  const which = other && other.id === previous?.id ? "previous plan" : "plan";
  const against = el("span", other ? `vs. ${which} #${other.id} (α ${other.alpha} β ${other.beta})`
    : "no previous plan of this line to compare with", "meta");
  against.id = "compare-label";
  box.append(against);
  if (state.planList.some((p) => p.id !== plan.id && p.status === "done" && !p.fleet)) {
    box.append(compareSelect(plan, state.planList, state.compareWith, compareWith));
  }
  for (const [label, value, before, fmt] of rows) {
    const cell = document.createElement("div");
    cell.className = "metric";
    cell.append(el("span", label, "label"), el("strong", fmt(value)));
    if (label === "Gap to bound") {
      cell.title = `no plan can be shorter than ${km(now.lower_bound_m)}; this one is at most ${fmt(value)} longer`;
    }
    if (before !== undefined && before !== null) {
      const delta = value - before;
      const d = el("span", `${delta > 0 ? "+" : delta < 0 ? "−" : "±"}${fmt(Math.abs(delta))}`,
        delta > 0 ? "delta up" : delta < 0 ? "delta down" : "delta");
      d.title = `plan #${other.id}: ${fmt(before)}`;
      cell.append(d);
    }
    box.append(cell);
  }
}

// --- dispatch -------------------------------------------------------------------------------------

$("vehicle").addEventListener("change", () => {
  updateButtons();
  fillStartHangar();
  followSelectedVehicle().catch((e) => toast(e.message, true));
});
$("profile").addEventListener("change", () => { updateButtons(); updateFerry(); });

// The one confirmation dialog: what is about to fly, and the action once confirmed.
function confirmThen(title, message, ok, action) {
  $("confirm-title").textContent = title;
  $("confirm-text").textContent = message;
  $("confirm-ok").textContent = ok;
  state.confirmAction = action;
  $("confirm").returnValue = "";
  $("confirm").showModal();
}

// Upload and start the plan shown on the vehicle chosen; one that does not stand where the plan starts
// is named with how far away it is, before anything is uploaded (the service refuses it too, saying so).
$("upload-btn").addEventListener("click", () => {
  const vehicle = selectedVehicle();
  const plan = state.plan;
  const what = `plan #${plan.id} (${plan.result.sorties.length} sorties, ${km(plan.result.distance_m)}, line “${state.line.name}”)`;
  const go = async () => {
    const dispatch = await api("/dispatches", { method: "POST", body: { plan_id: plan.id, vehicle_id: vehicle.id } });
    state.newestSeen[vehicle.id] = dispatch.id;
    follow(dispatch.id);
  };
  const start = departure(vehicle, plan, state.hangars);
  if (!start.away) {
    confirmThen("Upload and start?", `Upload ${what} to vehicle “${vehicle.name}” and start it?`, "Upload and start", go);
    return;
  }
  const where = start.metres === null ? `${vehicle.name} stands in no known place, not in hangar ${start.hangar.name}`
    : `${vehicle.name} stands ${distanceText(start.metres)} from hangar ${start.hangar.name}`;
  confirmThen("Not where the plan starts", `${where}, where plan #${plan.id} starts. A plan flies only from `
    + "where its vehicle stands: plan again from there, or with a ferry. Upload " + what + ` to “${vehicle.name}” anyway?`,
  "Upload anyway", go);
});

// The Live panel follows the vehicle chosen: its newest dispatch, and each newer one once it starts.
async function followSelectedVehicle() {
  const v = selectedVehicle();
  $("live-vehicle").textContent = v ? v.name : "";
  if (!v) return;
  const newest = (await api(`/dispatches?vehicle_id=${v.id}&limit=1`)).data[0];
  state.newestSeen[v.id] = Math.max(state.newestSeen[v.id] || 0, newest?.id || 0);
  if (!newest) resetLive(null);
  else if (newest.id !== state.dispatch) follow(newest.id);
  renderDispatches();
}

// The dispatches, newest first; a dispatch of the vehicle chosen that started since is followed.
function renderDispatches() {
  const rows = state.dispatches.slice(0, 40);
  const key = JSON.stringify([state.dispatch, rows.map((d) => [d.id, d.status, d.state?.steps, d.vehicle_id])]);
  if (key !== state.dispatchRows) {
    state.dispatchRows = key;
    $("dispatch-list").replaceChildren(...rows.map((d) => dispatchRow(d, { followed: state.dispatch, vehicleName, onOpen: openDispatch })));
    if (!rows.length) $("dispatch-list").append(el("li", "No dispatches yet.", "note"));
  }
  const v = selectedVehicle();
  const newest = v && state.line && state.dispatches.find((d) => d.vehicle_id === v.id);
  if (newest && v.id in state.newestSeen && newest.id > state.newestSeen[v.id]) {
    state.newestSeen[v.id] = newest.id;
    if (newest.id !== state.dispatch) follow(newest.id);
  }
}

function openDispatch(d) {
  const mine = state.dispatches.filter((x) => x.vehicle_id === d.vehicle_id).map((x) => x.id);
  state.newestSeen[d.vehicle_id] = Math.max(state.newestSeen[d.vehicle_id] || 0, ...mine);  // no newer one to follow
  if (Number($("vehicle").value) !== d.vehicle_id) {
    $("vehicle").value = d.vehicle_id;
    $("live-vehicle").textContent = vehicleName(d.vehicle_id);
    fillStartHangar();
    updateButtons();
  }
  if (d.id !== state.dispatch || !state.streamAbort) follow(d.id);
}

// Abort the dispatch followed: the vehicle stops its sortie and lands at the nearest hangar.
$("abort-btn").addEventListener("click", () => {
  const id = state.dispatch;
  const name = state.followVehicle ? vehicleName(state.followVehicle) : "its vehicle";
  confirmThen("Abort the dispatch?", `Abort dispatch #${id}? ${name} stops its sortie and lands at the nearest `
    + "hangar; the towers it has not inspected are left for another plan.", "Abort", async () => {
    await api(`/dispatches/${id}/abort`, { method: "POST" });
    $("abort-btn").disabled = true;
    toast(`Dispatch #${id}: abort asked, landing at the nearest hangar`);
  });
});

// Pause the dispatch followed (the vehicle holds where it is, its battery draining), or continue it.
for (const [button, verb, title, said] of [
  ["pause-btn", "pause", "Pause the dispatch?", "holds where it is (in the air, its battery draining) until continued"],
  ["continue-btn", "continue", "Continue the dispatch?", "flies its mission on from where it paused"]]) {
  $(button).addEventListener("click", () => {
    const id = state.dispatch;
    const name = state.followVehicle ? vehicleName(state.followVehicle) : "its vehicle";
    confirmThen(title, `${verb === "pause" ? "Pause" : "Continue"} dispatch #${id}? ${name} ${said}.`,
      verb === "pause" ? "Pause" : "Continue", async () => {
        $(button).disabled = true;
        await api(`/dispatches/${id}/${verb}`, { method: "POST" });
        toast(`Dispatch #${id}: ${verb} asked`);
      });
  });
}

$("confirm").addEventListener("close", async () => {
  const action = state.confirmAction;
  state.confirmAction = null;
  if ($("confirm").returnValue !== "ok" || !action) return;
  try { await action(); } catch (e) { toast(e.message, true); }
});

function stopStream() {
  if (state.streamAbort) state.streamAbort.abort();
  state.streamAbort = null;
}

// The Live panel emptied, for the dispatch `dispatchId` about to be followed (null: none, idle).
function resetLive(dispatchId) {
  stopStream();
  $("events").replaceChildren();
  $("dispatch-error").textContent = "";
  $("resume-btn").hidden = true;
  $("flown").hidden = true;
  $("flown").tBodies[0].replaceChildren();
  for (const id of ["dispatch-sortie", "dispatch-battery", "dispatch-position"]) $(id).textContent = "–";
  $("battery-bar").style.width = "0";
  map.setVehicle(null);
  state.followVehicle = null;
  state.live = false;
  for (const id of ["abort-btn", "pause-btn", "continue-btn"]) {
    $(id).hidden = true;
    $(id).disabled = false;
  }
  $("dispatch-id").textContent = dispatchId === null ? "–" : `#${dispatchId}`;
  state.dispatch = dispatchId;
  setStatus(dispatchId === null ? "idle" : "pending");
  renderDispatches();
}

// Server-sent events read with fetch, so the key travels in a header rather than in the URL.
async function follow(dispatchId) {
  resetLive(dispatchId);
  const abort = new AbortController();
  state.streamAbort = abort;
  updateButtons();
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
    state.followVehicle = data.vehicle_id;
    setStatus(data.status);
    foldedError($("dispatch-error"), data.error || "");
    $("resume-btn").hidden = !(data.status === "failed" && can("dispatcher"));
    $("abort-btn").hidden = !(ACTIVE.includes(data.status) && can("dispatcher"));
    if (data.abort_requested_at) $("abort-btn").disabled = true;
    $("pause-btn").hidden = !(data.status === "running" && can("dispatcher") && !data.abort_requested_at);
    $("continue-btn").hidden = !(data.status === "paused" && can("dispatcher") && !data.abort_requested_at);
    for (const id of ["pause-btn", "continue-btn"]) if ($(id).hidden) $(id).disabled = false;
    if (data.state?.steps) $("dispatch-sortie").textContent = sortieText(data);
    if (ACTIVE.includes(data.status)) addToTrack(data.id, data.telemetry);
    if (data.telemetry) showTelemetry(data.telemetry);
    else if (!map.vehicle) showReported(data.vehicle_id);
    return;
  }
  const li = document.createElement("li");
  const time = new Date(data.time).toLocaleTimeString([], { hour12: false });
  const detail = el("span", "", "detail");
  foldedError(detail, eventText(data.kind, data.detail));
  li.append(el("time", time), el("span", data.sortie ? `S${data.sortie}` : "", "sortie-tag"),
    el("span", data.kind, "kind"), detail);
  $("events").prepend(li);
  if (data.kind === "landed") showFlown(data);
  if (state.live) return;  // the vehicle's own reports are newer than what the events imply
  if (typeof data.detail.battery === "number") showBattery(data.detail.battery);
  const where = positionOf(data);
  if (where) {
    map.setVehicle({ ...where, name: vehicleName(state.followVehicle) });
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
  row.append(el("td", `S${event.sortie}`), el("td", minutes(planned)),
    el("td", delta === null ? "not watched" : minutes(flown)),
    el("td", delta === null ? "–" : `${delta >= 0 ? "+" : "−"}${Math.abs(100 * delta).toFixed(1)} %`,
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
  // the followed vehicle is drawn by this marker alone (renderFleet leaves its fleet marker out)
  const flying = air === "on ground" ? "docked" : "flying";
  map.setVehicle({ lat: t.latitude_deg, lon: t.longitude_deg, label, name: vehicleName(state.followVehicle), state: flying });
  $("dispatch-position").textContent = label;
  $("dispatch-position").className = t.live ? "" : "stale";
  if (t.battery_fraction !== null) showBattery(t.battery_fraction);
}

// Where the events say the vehicle was, never where the plan would have it: the point an abort left from,
// the tower it reported inspecting, the hangar it landed in; null for any other event ("dispatch started"
// and "pre-flight ok" say nothing of where it is: its telemetry does).
function positionOf(event) {
  const from = event.detail.from_lat_lon;
  if (Array.isArray(from)) return { lat: from[0], lon: from[1], label: `${event.kind} from here` };
  let id = null, label = null;
  if (event.kind === "tower inspected") { id = event.detail.tower; label = `at tower ${id}`; }
  else if (/(^|: )landed$/.test(event.kind) && event.detail.hangar !== undefined) { id = event.detail.hangar; label = `hangar ${id}`; }
  const node = id !== null ? state.nodes[id] : null;
  return node ? { lat: node.lat, lon: node.lon, label } : null;
}

// The followed vehicle's place when neither its telemetry nor the events say it: where the service last
// had it (whereIs), shown by its fleet marker, not by a marker of the followed dispatch.
function showReported(vehicleId) {
  const v = state.vehicles.find((x) => x.id === vehicleId);
  const where = v && whereIs(v, null);
  $("dispatch-position").textContent = where ? where.label : "not reported";
  $("dispatch-position").className = "stale";
}

// --- schedules ------------------------------------------------------------------------------------

async function loadSchedules() {
  const rows = (await api(`/schedules?line_id=${state.line.id}&limit=1000`)).data;
  const ul = $("schedules");
  ul.replaceChildren(...rows.map((s) => scheduleRow(s, { canEdit: can("planner"), onEdit: editSchedule, onDelete: deleteSchedule })));
  if (!rows.length) ul.append(el("li", "None for this line.", "note"));
}

function editSchedule(s) {
  const row = document.querySelector(`.schedule-row[data-id="${s.id}"]`);
  row.replaceChildren(scheduleEditor(s, {
    onCancel: () => loadSchedules().catch((e) => toast(e.message, true)),
    onSave: async (body) => {
      await api(`/schedules/${s.id}`, { method: "PATCH", body });
      toast(`Schedule ${s.cron} changed`);
      await loadSchedules();
    },
  }));
}

function deleteSchedule(s) {
  confirmThen("Delete the schedule?", `Delete the nightly schedule “${s.cron}” (${s.time_zone}) of line `
    + `“${state.line.name}”? Its plans stay; no new ones are made.`, "Delete", async () => {
    await api(`/schedules/${s.id}`, { method: "DELETE" });
    toast("Schedule deleted");
    await loadSchedules();
  });
}

$("schedule-form").addEventListener("submit", async (ev) => {
  ev.preventDefault();
  if (!state.line) return;
  $("schedule-error").textContent = "";
  try {
    await api("/schedules", { method: "POST", body: { line_id: state.line.id, uav_profile_id: Number($("profile").value),
      cron: $("cron").value.trim(), time_zone: $("zone").value.trim(), ...weights(), time_limit_s: Number($("time-limit").value) } });
    await loadSchedules();
    toast("Schedule added");
  } catch (e) { foldedError($("schedule-error"), e.message); }
});

$("zone").value = HERE;
$("zones").replaceChildren(...(Intl.supportedValuesOf?.("timeZone") || []).map((z) => {
  const o = document.createElement("option");
  o.value = z;
  return o;
}));

// --- the fleet: every vehicle, its dispatch, fleet plans ------------------------------------------

const FLEET_POLL_MS = 700;
const CAMPAIGN_EVERY = 7;  // polls between two reloads of the campaigns
const colourOf = (vehicleId) => SORTIE_COLOURS[vehicleId % SORTIE_COLOURS.length];

// The newest dispatch of a vehicle (the list is newest first): the one it flies, or flew last.
const newestDispatch = (vehicleId) => state.dispatches.find((d) => d.vehicle_id === vehicleId);

// The vehicles the panel shows: standing in, at home in, or flying for the line shown; every vehicle
// without a line or with "all lines" ticked.
function shownVehicles() {
  if (!state.line || $("fleet-all").checked) return state.vehicles;
  const lineOf = (hangarId) => state.hangarsById[hangarId]?.line_id;
  return state.vehicles.filter((v) => lineOf(v.hangar_id) === state.line.id || lineOf(v.home_hangar_id) === state.line.id
    || state.plansInfo[newestDispatch(v.id)?.plan_id]?.line_id === state.line.id);
}

// A vehicle a fleet of the shown line may plan: docked in one of its hangars (it starts there).
function plannable(v) {
  return Boolean(state.line && v.state === "docked" && state.hangarsById[v.hangar_id]?.line_id === state.line.id);
}

function pickedVehicles() {
  return shownVehicles().filter((v) => state.picked.has(v.id) && plannable(v));
}

$("fleet-all").addEventListener("change", renderFleet);

// What the page knows of a dispatched plan: its line, sorties and towers; its route once asked for.
async function planInfo(planId) {
  if (state.plansInfo[planId]) return state.plansInfo[planId];
  const plan = await api(`/plans/${planId}`);
  const sorties = plan.result?.sorties || [];
  state.plansInfo[planId] = { line_id: plan.line_id, sorties: sorties.length, route: null,
    towers: sorties.reduce((n, s) => n + s.towers.length, 0) };
  return state.plansInfo[planId];
}

async function planRoute(planId) {
  const info = await planInfo(planId);
  if (!info.route) {
    const doc = await api(`/plans/${planId}/geojson`);
    info.route = doc.features.filter((f) => f.properties.kind === "sortie").map((f) => f.geometry.coordinates);
  }
  return info.route;
}

// Every vehicle and the newest dispatches, polled; each flying dispatch's telemetry adds to the track
// the page has seen it fly.
async function pollFleet() {
  try {
    const [vehicles, dispatches] = await Promise.all([api("/vehicles?limit=1000"), api("/dispatches?limit=200")]);
    state.vehicles = vehicles.data;
    state.dispatches = dispatches.data;
    if (state.vehicles.some((v) => v.hangar_id !== null && !state.hangarsById[v.hangar_id])) await loadHangars();
    for (const v of state.vehicles) {
      const d = newestDispatch(v.id);
      if (!d) continue;
      const info = await planInfo(d.plan_id);
      if (ACTIVE.includes(d.status) && state.line && info.line_id === state.line.id) await planRoute(d.plan_id);
      if (ACTIVE.includes(d.status)) addToTrack(d.id, d.telemetry);
    }
    renderFleet();
    renderDispatches();
    if (state.line && [...new Set(state.dispatches.map((d) => d.plan_id))].sort().join() !== state.flownPlans) renderPlans();
    if (state.line && ++state.ticks % CAMPAIGN_EVERY === 0) await loadCampaigns();
  } catch (e) {
    if (!(e instanceof ApiError)) console.warn(e);  // shown again once the service answers
  } finally {
    state.fleetTimer = setTimeout(pollFleet, FLEET_POLL_MS);
  }
}

// A flying dispatch's track as the page sees its telemetry (polled, and streamed for the one followed).
function addToTrack(dispatchId, t) {
  if (!t) return;
  const track = (state.tracks[dispatchId] ||= []);
  const last = track[track.length - 1];
  if (!last || last[0] !== t.longitude_deg || last[1] !== t.latitude_deg) track.push([t.longitude_deg, t.latitude_deg]);
}

// Where a vehicle is, as reported, never guessed: its flying dispatch's live telemetry, else its last
// reported position (unless it stands in a hangar away from it since), else the hangar the service says
// it stands in; null when nothing says.
function whereIs(v, d) {
  const t = d?.telemetry;
  if (t && ACTIVE.includes(d.status)) {
    const air = t.landed_state.toLowerCase().replace("_", " ");
    return { lat: t.latitude_deg, lon: t.longitude_deg, label: `${v.name} · ${air} · ${clock(t.time)}` };
  }
  const hangar = state.hangarsById[v.hangar_id];
  const p = v.position;
  if (p && (!hangar || metresBetween(p.lat_deg, p.lon_deg, hangar.lat, hangar.lon) < 50)) {
    return { lat: p.lat_deg, lon: p.lon_deg, label: `${v.name} · ${v.state} · reported ${clock(v.last_seen_at)}` };
  }
  if (hangar) return { lat: hangar.lat, lon: hangar.lon, label: `${v.name} · ${v.state} in hangar ${hangar.name}` };
  return null;
}

function dispatchSummary(d) {
  const info = state.plansInfo[d.plan_id];
  const steps = d.state?.steps || [];
  const k = steps.findIndex((s) => s !== "done");
  const sortie = !steps.length ? "" : k < 0 ? ` · all ${steps.length} sorties` : ` · sortie ${k + 1} of ${steps.length}`;
  const inspected = (d.state?.inspected || []).length;
  return `dispatch #${d.id} ${d.status}${sortie} · ${inspected}${info ? ` of ${info.towers}` : ""} towers`;
}

function fleetRow(v) {
  const li = document.createElement("li");
  li.className = "vehicle-row";
  li.dataset.id = v.id;
  const hangar = state.hangarsById[v.hangar_id];
  const pick = document.createElement("input");
  pick.type = "checkbox";
  pick.className = "pick";
  pick.value = v.id;
  pick.disabled = !plannable(v);
  pick.checked = state.picked.has(v.id) && !pick.disabled;
  pick.title = pick.disabled ? "a fleet plans vehicles docked in a hangar of the line shown" : "plan it in the fleet";
  pick.setAttribute("aria-label", `plan ${v.name} in the fleet`);
  pick.addEventListener("change", () => {
    if (pick.checked) state.picked.add(v.id); else state.picked.delete(v.id);
    updateButtons();
  });
  const head = document.createElement("div");
  head.className = "vhead";
  const swatch = el("span", "", "swatch");
  swatch.style.background = colourOf(v.id);
  head.append(pick, swatch, el("strong", v.name, "v-name"), el("span", v.state, `badge v-state state-${v.state}`));
  const meta = document.createElement("div");
  meta.className = "vmeta";
  meta.append(el("span", hangar ? `hangar ${hangar.name}` : "in no hangar", "v-hangar"),
    el("span", v.battery_pct === null ? "battery –" : `${Math.round(v.battery_pct)} %`, "v-battery"),
    el("span", v.last_seen_at ? `seen ${clock(v.last_seen_at)}` : "never seen", "v-seen"));
  li.append(head, meta);
  const d = newestDispatch(v.id);
  if (d) li.append(el("div", dispatchSummary(d), `v-dispatch d-${d.status}`));
  return li;
}

function renderFleet() {
  const shown = shownVehicles();
  const ul = $("fleet");
  ul.replaceChildren(...shown.map(fleetRow));
  if (!shown.length) ul.append(el("li", state.line ? "No vehicle at this line." : "No vehicles.", "note"));
  updateButtons();
  if (!state.line) return;
  const markers = [], tracks = [];
  for (const v of shown) {
    const d = newestDispatch(v.id);
    const where = whereIs(v, d);
    // the vehicle the Live panel follows has its own marker there
    if (where && !(v.id === state.followVehicle && map.vehicle)) markers.push({ id: v.id, name: v.name, state: v.state, ...where });
    const info = d && state.plansInfo[d.plan_id];
    if (d && info?.line_id === state.line.id && (ACTIVE.includes(d.status) || state.tracks[d.id])) {
      tracks.push({ id: `d${d.id}`, colour: colourOf(v.id), route: ACTIVE.includes(d.status) ? info.route || [] : [],
        flown: state.tracks[d.id] || [] });
    }
  }
  const fleet = state.fleetPlan;
  if (fleet && fleet.line_id === state.line.id && state.fleetFlown !== fleet.id) {  // planned, not flown yet
    for (const part of fleet.result.fleet.vehicles) {
      const route = part.plan_id && state.plansInfo[part.plan_id]?.route;
      if (route) tracks.push({ id: `p${part.plan_id}`, colour: colourOf(part.vehicle_id), route, flown: [] });
    }
  }
  map.setFleet(markers);
  map.setTracks(tracks);
}

$("fleet-plan-btn").addEventListener("click", async () => {
  const vehicles = pickedVehicles();
  const profiles = [...new Set(vehicles.map((v) => v.uav_profile_id))];
  if (profiles.length !== 1) { toast("The vehicles of one fleet plan fly one UAV profile.", true); return; }
  const body = { line_id: state.line.id, uav_profile_id: profiles[0], vehicle_ids: vehicles.map((v) => v.id),
    ...weights(), time_limit_s: Number($("time-limit").value) };
  $("fleet-plan-btn").disabled = true;
  $("fleet-note").textContent = "";
  const progress = (fraction, label) => {
    $("fleet-progress").hidden = false;
    $("fleet-bar").style.width = pct(fraction).replace(" ", "");
    $("fleet-progress-text").textContent = label;
  };
  progress(0, "queued");
  try {
    const accepted = await api("/fleet-plans", { method: "POST", body });
    let plan = await api(`/plans/${accepted.id}`);
    while (plan.status === "queued" || plan.status === "running") {
      progress(plan.progress, plan.status === "queued" ? "queued" : pct(plan.progress));
      await sleep(300);
      plan = await api(`/plans/${accepted.id}`);
    }
    if (plan.status !== "done") throw new ApiError(`fleet plan ${plan.id} ${plan.status}: ${plan.status_reason || ""}`);
    progress(1, "done");
    await showFleetPlan(plan);
  } catch (e) {
    $("fleet-progress").hidden = true;
    foldedError($("fleet-note"), e.message);
    toast(e.message, true);
  } finally {
    updateButtons();
  }
});

// A fleet plan's figures: the makespan, and each vehicle's start, sorties, towers, distance, last landing.
async function showFleetPlan(plan) {
  state.fleetPlan = plan;
  $("fleet-result").hidden = !plan;
  if (!plan) { updateButtons(); return; }
  const fleet = plan.result.fleet;
  for (const part of fleet.vehicles) if (part.plan_id) await planRoute(part.plan_id);
  const flown = state.dispatches.some((d) => fleet.vehicles.some((p) => p.plan_id === d.plan_id));
  state.fleetFlown = flown ? plan.id : state.fleetFlown === plan.id ? plan.id : null;
  $("fleet-parts").tBodies[0].replaceChildren(...fleet.vehicles.map((p) => {
    const tr = document.createElement("tr");
    tr.dataset.vehicle = p.vehicle_id;
    const first = document.createElement("td");
    const sw = el("span", "", "swatch");
    sw.style.background = colourOf(p.vehicle_id);
    first.append(sw, ` ${p.vehicle}`);
    tr.append(first, el("td", p.start), el("td", String(p.sorties)), el("td", String(p.towers)),
      el("td", km(p.distance_m)), el("td", p.sorties ? duration(p.last_landing_s) : "–"));
    return tr;
  }));
  const days = fleet.days.length > 1 ? ` · ${fleet.days.length} days` : "";
  const left = fleet.left.length ? ` · ${fleet.left.length} towers left` : "";
  $("fleet-title").textContent = `Fleet plan #${plan.id} · ${fleet.vehicles.length} vehicles · makespan ${duration(fleet.makespan_s)}${days}${left}`;
  renderFleet();
}

$("fly-fleet-btn").addEventListener("click", () => {
  const plan = state.fleetPlan;
  const parts = plan.result.fleet.vehicles.filter((p) => p.plan_id);
  confirmThen("Fly the fleet?", `Upload and start fleet plan #${plan.id} on ${parts.length} vehicles at once `
    + `(${parts.map((p) => `“${p.vehicle}” ${p.sorties} sorties`).join(", ")}; makespan ${duration(plan.result.fleet.makespan_s)}, `
    + `line “${state.line.name}”)?`, "Fly fleet", async () => {
    const flown = await api(`/fleet-plans/${plan.id}/dispatches`, { method: "POST" });
    state.fleetFlown = plan.id;
    toast(`Fleet plan #${plan.id}: dispatches ${flown.dispatches.map((d) => `#${d.id}`).join(", ")} started`);
    updateButtons();
  });
});

// --- campaigns ------------------------------------------------------------------------------------

async function loadCampaigns() {
  const rows = (await api(`/campaigns?line_id=${state.line.id}&limit=1000`)).data.sort((a, b) => a.id - b.id);
  const select = $("campaign");
  const current = Number(select.value);
  const ids = rows.map((c) => c.id).join();
  if (select.dataset.ids !== ids) {
    fillSelect(select, rows, (c) => `${c.name} · from ${c.start_date} · ${c.days} days`);
    select.dataset.ids = ids;
    if (rows.some((c) => c.id === current)) select.value = current;
    else if (rows.length) select.value = rows[rows.length - 1].id;  // the newest
  }
  select.hidden = !rows.length;
  if (!rows.length) {
    state.campaign = null;
    $("campaign-note").textContent = "No campaign for this line (POST /campaigns).";
    $("calendar").hidden = true;
    $("campaign-plan-btn").hidden = true;
    updateButtons();
    return;
  }
  await showCampaign(Number(select.value));
}

$("campaign").addEventListener("change", () => showCampaign(Number($("campaign").value)).catch((e) => toast(e.message, true)));

function localDate(zone, when = new Date()) {
  const parts = Object.fromEntries(new Intl.DateTimeFormat("en", { timeZone: zone, year: "numeric", month: "2-digit",
    day: "2-digit" }).formatToParts(when).map((p) => [p.type, p.value]));
  return `${parts.year}-${parts.month}-${parts.day}`;
}

// The calendar: per day its window (the line's local time), the sorties and towers planned, the towers
// flown and those due; today highlighted.
async function showCampaign(id) {
  const c = await api(`/campaigns/${id}`);
  state.campaign = c;
  const today = localDate(c.time_zone);
  const hm = (iso) => new Date(iso).toLocaleTimeString([], { timeZone: c.time_zone, hour: "2-digit", minute: "2-digit", hour12: false });
  const names = c.vehicle_ids.map((v) => state.vehicles.find((x) => x.id === v)?.name || `#${v}`).join(", ");
  $("campaign-note").textContent = `${c.time_zone} · ${names}${c.enabled ? "" : " · disabled"}`;
  $("calendar").tBodies[0].replaceChildren(...c.calendar.map((day) => {
    const tr = document.createElement("tr");
    tr.dataset.date = day.date;
    if (day.date === today) tr.className = "today";
    const planned = el("td", `${day.planned_sorties} · ${day.planned_towers}`);
    planned.title = `${day.planned_sorties} sorties, ${day.planned_towers} towers`
      + (day.plan_id ? ` (fleet plan #${day.plan_id})` : "");
    tr.append(el("td", day.date.slice(5)), el("td", `${hm(day.window_opens)}–${hm(day.window_closes)}`), planned,
      el("td", String(day.flown_towers)), el("td", day.due_towers === null ? "–" : String(day.due_towers)));
    return tr;
  }));
  $("calendar").hidden = false;
  $("campaign-plan-btn").hidden = !can("planner");
  updateButtons();
}

$("campaign-plan-btn").addEventListener("click", async () => {
  const c = state.campaign;
  $("campaign-plan-btn").disabled = true;
  try {
    const accepted = await api(`/campaigns/${c.id}/plans`, { method: "POST", body: {} });
    if (!accepted) { toast("No tower is due on the next day."); return; }
    toast(`Fleet plan #${accepted.id} queued for the next day`);
    let plan;
    do {
      await sleep(500);
      plan = await api(`/plans/${accepted.id}`);
    } while (plan.status === "queued" || plan.status === "running");
    if (plan.status !== "done") toast(`fleet plan ${plan.id} ${plan.status}: ${plan.status_reason || ""}`, true);
    await showCampaign(c.id);
  } catch (e) { toast(e.message, true); } finally { updateButtons(); }
});

if (state.key) signIn(state.key).catch(() => { sessionStorage.removeItem(KEY); state.key = null; });
