// Dispatches as a dispatcher follows them: one row a dispatch (newest first), how far a dispatch got in
// words that fit how it ended, and how far a vehicle stands from where a plan starts.

function el(tag, content, cls) {
  const e = document.createElement(tag);
  if (content !== undefined) e.textContent = content;
  if (cls) e.className = cls;
  return e;
}

export const ACTIVE = ["pending", "running", "held", "link_lost"];
const clock = (iso) => new Date(iso).toLocaleTimeString([], { hour12: false });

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
