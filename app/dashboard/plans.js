// The plans of a line as a dispatcher browses them: one row a plan (its figures and what it belongs to),
// the choice of the plan to compare the shown one with, and the mission files of a plan (one zip of all
// sorties, or one sortie picked), whatever its number of sorties.

import { el, km } from "/dashboard/text.js";

const when = (iso) => {
  const d = new Date(iso);
  return `${String(d.getMonth() + 1).padStart(2, "0")}-${String(d.getDate()).padStart(2, "0")} `
    + d.toLocaleTimeString([], { hour12: false, hour: "2-digit", minute: "2-digit" });
};

// What a plan belongs to: the vehicle it was planned for, the fleet plan it is a share of, the campaign
// (and day) it was planned for; a fleet plan says so.
export function belongsTo(p, vehicleName) {
  const parts = [];
  if (p.fleet_plan_id) parts.push(`fleet #${p.fleet_plan_id}`);
  if (p.vehicle_id) parts.push(vehicleName(p.vehicle_id));
  if (p.campaign_id) parts.push(`campaign #${p.campaign_id}${p.campaign_day ? ` · ${p.campaign_day.slice(5)}` : ""}`);
  return parts.join(" · ");
}

// A plan of a list: #id, status, weights, when, what it belongs to; its towers, sorties, distance and
// objective; Open (a done plan), Compare (with the one shown) and Delete (a finished one).
export function planRow(p, { shown, vehicleName, canDelete, onOpen, onCompare, onDelete }) {
  const m = p.metrics;
  const li = el("li", undefined, `plan-row${p.id === shown ? " active" : ""}`);
  li.dataset.id = p.id;
  const head = el("div", undefined, "phead");
  head.append(el("strong", `#${p.id}`, "p-id"), el("span", p.status, `badge status-${p.status}`),
    el("span", `α ${p.alpha} β ${p.beta}`, "p-weights"), el("span", when(p.created_at), "p-created"));
  const fleet = p.fleet;
  const owner = fleet ? `fleet plan${belongsTo(p, vehicleName) ? ` · ${belongsTo(p, vehicleName)}` : ""}`
    : belongsTo(p, vehicleName);
  const meta = el("div", undefined, "pmeta");
  const figures = p.status === "done" || m.sorties !== null
    ? [`${m.towers ?? "–"} towers`, `${m.sorties ?? "–"} sorties`, m.distance_m === null ? "–" : km(m.distance_m),
      m.objective === null ? "" : `obj ${m.objective.toFixed(4)}`]
    : [p.status_reason || p.status];
  meta.append(el("span", figures.filter(Boolean).join(" · "), "p-figures"));
  if (owner) meta.append(el("span", owner, "p-owner"));
  const actions = el("div", undefined, "pactions");
  const button = (label, cls, action, title) => {
    const b = el("button", label, `small ${cls}`);
    b.type = "button";
    if (title) b.title = title;
    b.addEventListener("click", (ev) => { ev.stopPropagation(); action(p); });
    actions.append(b);
    return b;
  };
  const done = p.status === "done";
  if (done && p.id !== shown) button("Open", "p-open", onOpen, "show its route and sorties");
  if (done && !fleet && shown !== null && p.id !== shown) button("Compare", "p-compare", onCompare, "compare the plan shown with it");
  if (canDelete && !["queued", "running"].includes(p.status)) button("Delete", "p-delete", onDelete);
  li.append(head, meta, actions);
  if (p.status_reason) li.title = p.status_reason;
  if (done) li.addEventListener("click", () => { if (p.id !== shown) onOpen(p); });
  return li;
}

// The plan `plan` is compared with by default: the newest done plan of its line made before it.
export function previousOf(plan, plans) {
  return plans.filter((p) => p.id < plan.id && p.status === "done" && !p.fleet)
    .sort((a, b) => b.id - a.id)[0] || null;
}

// The select of plans to compare with: "previous plan (#n)" first, then every other done plan.
export function compareSelect(plan, plans, chosen, onChange) {
  const select = el("select", undefined, "compare-with");
  select.id = "compare-with";
  select.setAttribute("aria-label", "compare with plan");
  const previous = previousOf(plan, plans);
  const auto = el("option", previous ? `previous plan (#${previous.id})` : "no previous plan");
  auto.value = "";
  select.append(auto);
  for (const p of plans.filter((q) => q.id !== plan.id && q.status === "done" && !q.fleet).sort((a, b) => b.id - a.id)) {
    const o = el("option", `plan #${p.id} · α ${p.alpha} β ${p.beta}`);
    o.value = p.id;
    select.append(o);
  }
  select.value = chosen ? String(chosen) : "";
  select.addEventListener("change", () => onChange(select.value ? Number(select.value) : null));
  return select;
}

// A plan's mission files, compact at any number of sorties: every sortie in one zip (.plan or WPL), or
// the sortie picked.
export function missionPicker(sorties, { zip, one }) {
  const box = [el("span", "Mission files:", "meta")];
  for (const [fmt, label] of [["plan", "all .plan (zip)"], ["wpl", "all WPL (zip)"]]) {
    const a = el("a", label, "download zip");
    a.href = "#";
    a.id = `zip-${fmt}`;
    a.addEventListener("click", (ev) => { ev.preventDefault(); zip(fmt); });
    box.push(a);
  }
  const pick = el("select", undefined, "sortie-pick");
  pick.id = "sortie-pick";
  pick.setAttribute("aria-label", "sortie");
  for (let k = 1; k <= sorties; k++) {
    const o = el("option", `sortie ${k}`);
    o.value = k;
    pick.append(o);
  }
  box.push(pick);
  for (const [fmt, label] of [["plan", ".plan"], ["wpl", "WPL"]]) {
    const a = el("a", label, "download");
    a.href = "#";
    a.id = `sortie-${fmt}`;
    a.addEventListener("click", (ev) => { ev.preventDefault(); one(Number(pick.value), fmt); });
    box.push(a);
  }
  return box;
}
