// A line's nightly schedules as a dispatcher keeps them: one row a schedule (its cron and the time zone
// it is read in, the next run there, how the last run went, on or off), and the row turned into a form
// to edit it.

import { el } from "/dashboard/text.js";

// The zone the browser runs in: the default for a new schedule (a line's night is local).
export const HERE = Intl.DateTimeFormat().resolvedOptions().timeZone || "UTC";

// An instant in a zone: "Tue 24 Dec 02:00".
export function inZone(iso, zone) {
  return new Date(iso).toLocaleString("en-GB", { timeZone: zone, weekday: "short", day: "numeric", month: "short",
    hour: "2-digit", minute: "2-digit", hour12: false }).replace(",", "");
}

// How the newest run went: "plan #12 done", "plan #12 failed", "no plan: <why>", or "not run yet".
export function lastRunText(run) {
  if (!run) return "not run yet";
  if (run.plan_id === null) return `no plan: ${run.error || "none made"}`;
  const status = run.plan_status || "deleted";
  return `plan #${run.plan_id} ${status}${run.error ? ` (${run.error})` : ""}`;
}

// A schedule of the list: cron · zone, next run (in its zone), last run, on/off; Edit and Delete.
export function scheduleRow(s, { canEdit, onEdit, onDelete }) {
  const li = el("li", undefined, "schedule-row");
  li.dataset.id = s.id;
  const head = el("div", undefined, "shead");
  head.append(el("code", s.cron, "s-cron"), el("span", s.time_zone, "s-zone"),
    el("span", s.enabled ? "on" : "off", `badge ${s.enabled ? "status-done" : ""}`));
  const next = el("div", s.next_run_at ? `next ${inZone(s.next_run_at, s.time_zone)}` : "next: none (off)", "s-next");
  next.title = s.next_run_at ? new Date(s.next_run_at).toISOString() : "";
  const last = el("div", `last: ${lastRunText(s.last_run)}`,
    `s-last${s.last_run && (s.last_run.plan_id === null || s.last_run.plan_status === "failed") ? " bad" : ""}`);
  if (s.last_run) last.title = `slot ${inZone(s.last_run.slot_time, s.time_zone)}`;
  const meta = el("div", `α ${s.alpha} β ${s.beta} · ${s.time_limit_s} s · ${s.solver}`, "meta");
  li.append(head, next, last, meta);
  if (canEdit) {
    const actions = el("div", undefined, "pactions");
    for (const [label, cls, action] of [["Edit", "s-edit", onEdit], ["Delete", "s-delete", onDelete]]) {
      const b = el("button", label, `small ${cls}`);
      b.type = "button";
      b.addEventListener("click", () => action(s));
      actions.append(b);
    }
    li.append(actions);
  }
  return li;
}

// The row as a form: cron, time zone, on/off; `onSave` gets the changed fields (a PATCH body).
export function scheduleEditor(s, { onSave, onCancel }) {
  const form = el("form", undefined, "schedule-edit");
  form.dataset.id = s.id;
  const cron = el("input", undefined, "e-cron");
  cron.value = s.cron;
  cron.setAttribute("aria-label", "cron expression");
  cron.title = "minute hour day month weekday";
  const zone = el("input", undefined, "e-zone");
  zone.value = s.time_zone;
  zone.setAttribute("aria-label", "time zone");
  zone.setAttribute("list", "zones");
  const on = el("input", undefined, "e-enabled");
  on.type = "checkbox";
  on.checked = s.enabled;
  const enabled = el("label", undefined, "check");
  enabled.append(on, " on");
  const save = el("button", "Save", "small e-save");
  save.type = "submit";
  const cancel = el("button", "Cancel", "small ghost e-cancel");
  cancel.type = "button";
  cancel.addEventListener("click", onCancel);
  const error = el("p", "", "error e-error");
  form.append(cron, zone, enabled, save, cancel, error);
  form.addEventListener("submit", async (ev) => {
    ev.preventDefault();
    const body = {};
    if (cron.value.trim() !== s.cron) body.cron = cron.value.trim();
    if (zone.value.trim() !== s.time_zone) body.time_zone = zone.value.trim();
    if (on.checked !== s.enabled) body.enabled = on.checked;
    if (!Object.keys(body).length) { onCancel(); return; }
    try { await onSave(body); } catch (e) { error.textContent = e.message; }
  });
  return form;
}
