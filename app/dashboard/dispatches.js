// Dispatches as a dispatcher follows them: one row a dispatch (newest first), how far a dispatch got in
// words that fit how it ended, and how far a vehicle stands from where a plan starts.

import { clock, el } from "/dashboard/text.js";

export const ACTIVE = ["pending", "running", "held", "paused", "link_lost"];

// Sorties done of a dispatch: "2/6 sorties", or "" before its runner has a state.
function sortiesDone(d) {
  const steps = d.state?.steps || [];
  return steps.length ? `${steps.filter((s) => s === "done").length}/${steps.length} sorties` : "";
}

// How far a dispatch got: "2 of 6 · airborne" while it flies; once ended, how it ended there
// ("aborted in sortie 2 of 6", "failed in sortie 3 of 6", "all 6 done"): the step an ended dispatch
// stopped at ("airborne") is no more where the vehicle is.
export function sortieText(d) {
  const steps = d.state?.steps;
  if (!steps) return "–";
  const k = steps.findIndex((s) => s !== "done");
  if (k < 0) return `all ${steps.length} done`;
  if (ACTIVE.includes(d.status)) return `${k + 1} of ${steps.length} · ${steps[k]}`;
  return `${d.status} in sortie ${k + 1} of ${steps.length}`;
}

// A dispatch of the list: #id, status, vehicle, plan, when it started, sorties done; `onOpen` follows it.
export function dispatchRow(d, { followed, vehicleName, onOpen }) {
  const li = el("li", undefined, `dispatch-row${d.id === followed ? " active" : ""}`);
  li.dataset.id = d.id;
  li.append(el("strong", `#${d.id}`, "d-id"), el("span", d.status, `badge status-${d.status}`),
    el("span", vehicleName(d.vehicle_id), "d-vehicle"), el("span", `plan #${d.plan_id}`, "d-plan"),
    el("span", clock(d.created_at), "d-started"), el("span", sortiesDone(d), "d-sorties"));
  li.title = d.error || "";
  li.addEventListener("click", () => onOpen(d));
  return li;
}

// Ground distance in metres (haversine: the page compares places continents apart too).
export function metresBetween(lat1, lon1, lat2, lon2) {
  const r = Math.PI / 180, a = Math.sin(((lat2 - lat1) * r) / 2) ** 2
    + Math.cos(lat1 * r) * Math.cos(lat2 * r) * Math.sin(((lon2 - lon1) * r) / 2) ** 2;
  return 2 * 6371008.8 * Math.asin(Math.min(1, Math.sqrt(a)));
}

// A distance as the service says it: "850 m", "12.4 km", "9,412 km".
export function distanceText(m) {
  if (m < 1000) return `${Math.round(m)} m`;
  return m < 100000 ? `${(m / 1000).toFixed(1)} km` : `${Math.round(m / 1000).toLocaleString("en-US")} km`;
}

// Where a plan's first sortie departs from (the hangar of its line with that name) and, unless the
// vehicle stands in it, how far the vehicle is (from its hangar, else its last reported position):
// { hangar, metres } with metres null when it stands there or nothing says where it is.
export function departure(vehicle, plan, hangars) {
  const name = plan.result?.sorties?.[0]?.from;
  const mine = hangars.filter((h) => h.line_id === plan.line_id);
  const hangar = mine.find((h) => h.name === name) || mine.find((h) => h.id === plan.start_hangar_id);
  if (!hangar || vehicle.hangar_id === hangar.id) return { hangar, metres: null };
  const stands = hangars.find((h) => h.id === vehicle.hangar_id);
  const from = stands ? [stands.lat, stands.lon] : vehicle.position ? [vehicle.position.lat_deg, vehicle.position.lon_deg] : null;
  return { hangar, metres: from ? metresBetween(from[0], from[1], hangar.lat, hangar.lon) : null, away: true };
}

const percent = (f) => `${Math.round(100 * f)} %`;
const mins = (s) => (s < 90 ? `${Math.round(s)} s` : `${(s / 60).toFixed(1)} min`);
const num = (v) => typeof v === "number" && Number.isFinite(v);

// The generic reading of a detail the page has no sentence for: "key value" pairs, words for the keys,
// fractions of a battery in per cent, true/false said as yes/no.
function plainDetail(detail) {
  return Object.entries(detail).filter(([k, v]) => v !== null && !["from_lat_lon", "via", "weather_time"].includes(k))
    .map(([k, v]) => {
      const key = k.replaceAll("_", " ");
      if (typeof v === "boolean") return `${key}: ${v ? "yes" : "no"}`;
      if (num(v) && k.startsWith("battery")) return `${key} ${percent(v)}`;
      if (num(v) && k.endsWith("_s")) return `${key.slice(0, -2)} ${mins(v)}`;
      return `${key} ${Array.isArray(v) ? v.join(", ") : v}`;
    }).join(", ");
}

function weatherWords(d) {
  if (!num(d.wind_speed_mps)) return d.hangar !== undefined ? `at hangar ${d.hangar}, weather unknown` : "";
  const rain = num(d.precipitation_mm) && d.precipitation_mm > 0 ? `, ${d.precipitation_mm} mm rain` : "";
  return `at hangar ${d.hangar}: wind ${d.wind_speed_mps} m/s from ${Math.round(d.wind_from_deg)}°, gusts ${d.gusts_mps} m/s${rain}`;
}

// A dispatch event's detail as a sentence an operator reads: "battery 100 %, 88 % needed (the sortie and
// its reserve)" for pre-flight ok, "read back and checked" for an upload, "lowest 34 % (52 % planned)" for
// a landing; the vehicle's own words where it gave them.
export function eventText(kind, d) {
  const sortieFlown = () => {
    const parts = [`at hangar ${d.hangar}`];
    if (num(d.battery)) parts.push(`battery ${percent(d.battery)} left`);
    if (num(d.battery_min)) parts.push(`lowest ${percent(d.battery_min)}`);
    if (num(d.flown_battery) && num(d.planned_battery)) parts.push(`used ${percent(d.flown_battery)} of the ${percent(d.planned_battery)} planned`);
    else if (num(d.planned_battery)) parts.push(`${percent(d.planned_battery)} of a battery planned`);
    if (num(d.flown_s) && num(d.planned_s)) parts.push(`flew ${mins(d.flown_s)} (${mins(d.planned_s)} planned)`);
    return parts.join(", ");
  };
  if (typeof d.words === "string") return d.words;
  switch (kind) {
    case "pre-flight ok":
      return `battery ${percent(d.battery)}, ${percent(d.needed)} needed (the sortie and its reserve)`;
    case "uploaded": {
      const tries = num(d.attempts) && d.attempts > 1 ? ` after ${d.attempts} attempts` : "";
      return d.verified ? `mission uploaded${tries}, read back and checked` : `mission uploaded${tries}; not read back to check it`;
    }
    case "started": return d.restarted ? "started again after a restart" : "mission started";
    case "airborne": return d.resumed ? "in the air (followed again after a restart)" : "took off";
    case "landed": return d.resumed ? "landed (seen after a restart)" : sortieFlown();
    case "done": return d.hangar !== undefined ? `sortie done, at hangar ${d.hangar}` : "sortie done";
    case "pending": return d.returned !== undefined ? `back at hangar ${d.returned}${d.why ? ` (${d.why})` : ""}: to be flown again` : "";
    case "tower inspected":
      return d.unwatched ? `tower ${d.tower}, inspected while nobody watched` : `tower ${d.tower}${num(d.battery) ? `, battery ${percent(d.battery)}` : ""}`;
    case "towers skipped": return `towers ${(d.towers || []).join(", ")} not inspected`;
    case "dispatch started": return num(d.flown_before) ? `${d.flown_before} sorties flown before` : "";
    case "dispatch failed": return d.error || "";
    case "vehicle says": return `“${d.text}” (${d.severity})`;
    case "link lost": return `${d.error}; waiting ${mins(d.waiting_s)} for it; meanwhile ${d.failsafe}`;
    case "link regained": return `after ${mins(d.lost_s)}, ${d.in_air ? "in the air" : "on the ground"}${num(d.battery) ? `, battery ${percent(d.battery)}` : ""}`;
    case "start refused": return `attempt ${d.attempt}: the vehicle said “${d.said}”`;
    case "weather ok": return weatherWords(d);
    case "weather hold": return `${d.reason}; ${weatherWords(d)}`;
    case "weather cleared": return `after ${mins(d.held_s)} held; ${weatherWords(d)}`;
    case "pad hold": return `no free pad at hangar ${d.hangar}: ${d.reason}`;
    case "pad clear": return `a pad at hangar ${d.hangar} is free, after ${mins(d.held_s)}`;
    case "vehicle parameters":
      return `flies at ${d.speed_mps} m/s; on a lost link: ${d.failsafe}${d.missing?.length ? `; not read: ${d.missing.join(", ")}` : ""}`;
    case "vehicle slower than planned": return `${d.vehicle_mps} m/s, not the planned ${d.plan_mps} m/s (${d.why})`;
    case "longer than the battery as the vehicle flies it": return `${mins(d.planned_s)} of flight, ${mins(d.usable_s)} usable`;
    default:
      if (kind.endsWith(": landing at the nearest hangar")) {
        return `to hangar ${d.hangar}${d.why ? `, because ${d.why}` : ""}${d.terrain ? `; ${d.terrain}` : ""}`;
      }
      if (kind.endsWith(": landed")) return `at hangar ${d.hangar}${num(d.battery) ? `, battery ${percent(d.battery)} left` : ""}`;
      return d.why || plainDetail(d);
  }
}

// A long error (a list of problems joined with "; ") folded: its first problem shown, the others in a
// <details> that opens on a click, so that a page of problems never fills the panel.
export function foldedError(box, message) {
  box.replaceChildren();
  if (!message) return;
  if (message.length <= 240) {
    box.textContent = message;
    return;
  }
  const parts = message.split(/;\s+/);
  const more = el("details", undefined, "more");
  if (parts.length > 1) {
    more.append(el("summary", `${parts.length - 1} more`), el("ul", undefined, "problems"));
    more.lastChild.append(...parts.slice(1).map((p) => el("li", p)));
    box.append(el("span", parts[0], "first"), more);
  } else {
    more.append(el("summary", "all of it"), el("p", message));
    box.append(el("span", `${message.slice(0, 200)}…`, "first"), more);
  }
}
