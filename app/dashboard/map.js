// The map: an SVG drawn from lat/lon (equirectangular around the line's centre, metres, y down),
// with pan (drag) and zoom (wheel) on the viewBox; symbols keep their size on screen.

const NS = "http://www.w3.org/2000/svg";
const R = 6371008.8;
export const SORTIE_COLOURS = ["#1f6feb", "#e8590c", "#2f9e44", "#9c36b5", "#0c8599", "#c2255c",
  "#7950f2", "#b08900", "#495057", "#66a80f"];

export function riskClass(p) {
  if (p === null || p === undefined) return "risk-none";
  return p < 0.3 ? "risk-low" : p <= 0.7 ? "risk-mid" : "risk-high";
}

function el(name, attrs = {}, parent = null) {
  const node = document.createElementNS(NS, name);
  for (const [k, v] of Object.entries(attrs)) node.setAttribute(k, v);
  if (parent) parent.appendChild(node);
  return node;
}

export class LineMap {
  constructor(svg, scaleBar, scaleText) {
    this.svg = svg;
    this.scaleBar = scaleBar;
    this.scaleText = scaleText;
    this.line = null;       // {towers: [{id, number, lat, lon, p_high}], hangars: [...]}
    this.sorties = [];      // [{seq, coords: [[lon, lat], ...]}]
    this.vehicle = null;    // {lat, lon, label}: the one dispatch the Live panel follows
    this.fleet = [];        // [{id, name, lat, lon, state, label}]: every vehicle shown, at its reported place
    this.tracks = [];       // [{id, colour, route: [[[lon, lat], ...], ...], flown: [[lon, lat], ...]}]
    this.view = null;       // {x, y, w, h} in metres
    this.installPanZoom();
    new ResizeObserver(() => this.render()).observe(svg);
  }

  project(lat, lon) {
    const k = Math.PI / 180;
    return [(lon - this.lon0) * k * R * Math.cos(this.lat0 * k), -(lat - this.lat0) * k * R];
  }

  setLine(line) {
    this.line = line;
    this.sorties = [];
    this.vehicle = null;
    this.fleet = [];
    this.tracks = [];
    const pts = [...line.towers, ...line.hangars];
    if (!pts.length) { this.view = null; this.render(); return; }
    const lats = pts.map((p) => p.lat), lons = pts.map((p) => p.lon);
    this.lat0 = (Math.min(...lats) + Math.max(...lats)) / 2;
    this.lon0 = (Math.min(...lons) + Math.max(...lons)) / 2;
    this.fit(pts);
  }

  fit(pts) {
    const xy = pts.map((p) => this.project(p.lat, p.lon));
    const xs = xy.map((p) => p[0]), ys = xy.map((p) => p[1]);
    const [x0, x1, y0, y1] = [Math.min(...xs), Math.max(...xs), Math.min(...ys), Math.max(...ys)];
    const pad = Math.max(x1 - x0, y1 - y0, 200) * 0.06;  // and more on the right, for the labels
    this.view = { x: x0 - pad, y: y0 - pad, w: x1 - x0 + 3.5 * pad, h: y1 - y0 + 2 * pad };
    this.render();
  }

  setSorties(sorties) { this.sorties = sorties; this.render(); }

  setVehicle(vehicle) { this.vehicle = vehicle; this.render(); }

  // Several vehicles at once, each marker coloured by its state (docked, flying, charging, unavailable).
  setFleet(vehicles) { this.fleet = vehicles; this.render(); }

  // Several dispatches at once: each one's planned route (dashed) and the track it has flown (solid).
  setTracks(tracks) { this.tracks = tracks; this.render(); }

  path(coords) {
    return coords.map(([lon, lat], k) => `${k ? "L" : "M"}${this.project(lat, lon).join(" ")}`).join("");
  }

  // metres per screen pixel, and the viewBox that keeps the aspect of the element
  frame() {
    const { width, height } = this.svg.getBoundingClientRect();
    if (!this.view || !width || !height) return null;
    const mpp = Math.max(this.view.w / width, this.view.h / height);
    const w = width * mpp, h = height * mpp;
    const cx = this.view.x + this.view.w / 2, cy = this.view.y + this.view.h / 2;
    return { mpp, box: [cx - w / 2, cy - h / 2, w, h], width };
  }

  render() {
    const svg = this.svg;
    svg.replaceChildren();
    const f = this.frame();
    if (!f || !this.line) return;
    const { mpp, box } = f;
    svg.setAttribute("viewBox", box.join(" "));
    const defs = el("defs", {}, svg);
    SORTIE_COLOURS.forEach((c, i) => {
      const m = el("marker", { id: `arrow-${i}`, viewBox: "0 0 10 10", refX: "5", refY: "5",
        markerWidth: "4", markerHeight: "4", orient: "auto", markerUnits: "strokeWidth" }, defs);
      el("path", { d: "M0 0 L10 5 L0 10 Z", fill: c }, m);
    });

    const line = this.line;
    if (line.towers.length > 1) {
      const d = line.towers.map((t, i) => `${i ? "L" : "M"}${this.project(t.lat, t.lon).join(" ")}`).join("");
      el("path", { d, class: "conductor", "stroke-width": 1.5 * mpp }, svg);
    }
    const route = el("g", { id: "route" }, svg);
    for (const s of this.sorties) {
      const i = (s.seq - 1) % SORTIE_COLOURS.length;
      const xy = s.coords.map(([lon, lat]) => this.project(lat, lon));
      const g = el("g", { class: "sortie", "data-seq": s.seq }, route);
      el("path", { d: xy.map((p, k) => `${k ? "L" : "M"}${p.join(" ")}`).join(""), stroke: SORTIE_COLOURS[i],
        "stroke-width": 2.5 * mpp, class: "leg" }, g);
      for (let k = 1; k < xy.length; k++) {
        const [a, b] = [xy[k - 1], xy[k]];
        if (Math.hypot(b[0] - a[0], b[1] - a[1]) < 24 * mpp) continue;  // too short for an arrow
        const mid = [(a[0] + b[0]) / 2, (a[1] + b[1]) / 2];
        el("path", { d: `M${a.join(" ")}L${mid.join(" ")}L${b.join(" ")}`, class: "arrow",
          "stroke-width": 2.5 * mpp, "marker-mid": `url(#arrow-${i})` }, g);
      }
    }
    const tracks = el("g", { id: "tracks" }, svg);
    for (const t of this.tracks) {
      const g = el("g", { class: "track", "data-id": t.id }, tracks);
      for (const part of t.route) {
        el("path", { d: this.path(part), stroke: t.colour, "stroke-width": 2 * mpp,
          "stroke-dasharray": `${6 * mpp} ${4 * mpp}`, class: "planned" }, g);
      }
      if (t.flown.length > 1) el("path", { d: this.path(t.flown), stroke: t.colour, "stroke-width": 3.5 * mpp, class: "flown" }, g);
    }
    const towers = el("g", { id: "towers" }, svg);
    const showLabels = line.towers.length <= 60 || mpp < 15;
    for (const t of line.towers) {
      const [x, y] = this.project(t.lat, t.lon);
      const c = el("circle", { cx: x, cy: y, r: 5 * mpp, "stroke-width": 1.2 * mpp,
        class: `tower ${riskClass(t.p_high)}`, "data-id": t.number }, towers);
      el("title", {}, c).textContent =
        `tower ${t.number}${t.name && t.name !== String(t.number) ? ` (${t.name})` : ""} · risk ${t.p_high ?? "not assessed"}`;
      if (showLabels) el("text", { x: x + 7 * mpp, y: y - 6 * mpp, "font-size": 10 * mpp, class: "tlabel" },
        towers).textContent = t.number;
    }
    const hangars = el("g", { id: "hangars" }, svg);
    for (const h of line.hangars) {
      const [x, y] = this.project(h.lat, h.lon);
      const s = 12 * mpp;
      el("rect", { x: x - s / 2, y: y - s / 2, width: s, height: s, rx: 2 * mpp, "stroke-width": 1.5 * mpp,
        class: `hangar ${h.status}` }, hangars);
      const label = el("text", { x: x + 10 * mpp, y: y + 4 * mpp, "font-size": 11 * mpp, class: "hlabel" }, hangars);
      label.textContent = `${h.name} · ${h.battery_sets} sets`;
    }
    const fleet = el("g", { id: "fleet-markers" }, svg);
    for (const v of this.fleet) {
      const [x, y] = this.project(v.lat, v.lon);
      const g = el("g", { class: `vehicle-marker state-${v.state}`, "data-id": v.id, "data-name": v.name,
        "data-lat": v.lat, "data-lon": v.lon, transform: `translate(${x} ${y}) scale(${mpp})` }, fleet);
      el("circle", { r: 7, class: "vbody" }, g);
      el("text", { x: 10, y: -8, class: "vlabel" }, g).textContent = v.name;
      el("title", {}, g).textContent = v.label;
    }
    if (this.vehicle) {
      const [x, y] = this.project(this.vehicle.lat, this.vehicle.lon);
      const g = el("g", { id: "uav-marker", transform: `translate(${x} ${y}) scale(${mpp})` }, svg);
      el("circle", { r: 13, class: "uav-halo" }, g);
      el("path", { d: "M0 -8 L7 7 L0 3 L-7 7 Z", class: "uav" }, g);
    }
    this.renderScale(mpp);
  }

  renderScale(mpp) {
    const target = 120 * mpp;  // about 120 px
    const p = 10 ** Math.floor(Math.log10(target));
    const metres = [1, 2, 5, 10].map((m) => m * p).filter((m) => m <= target).pop();
    this.scaleBar.style.width = `${metres / mpp}px`;
    this.scaleText.textContent = metres >= 1000 ? `${metres / 1000} km` : `${metres} m`;
  }

  // What is drawn, for tests and scripts (window.tpMap.counts()): the towers, the hangars and their
  // labels, the plan's sorties, the vehicle markers, the dispatches' tracks and those with a flown part.
  counts() {
    return {
      towers: this.line ? this.line.towers.length : 0,
      hangars: this.line ? this.line.hangars.length : 0,
      hangarLabels: this.line ? this.line.hangars.map((h) => `${h.name} · ${h.battery_sets} sets`) : [],
      sorties: this.sorties.length,
      vehicles: this.fleet.length + (this.vehicle ? 1 : 0),
      tracks: this.tracks.length,
      flown: this.tracks.filter((t) => t.flown.length > 1).length,
    };
  }

  installPanZoom() {
    let drag = null;
    this.svg.addEventListener("wheel", (ev) => {
      if (!this.view) return;
      ev.preventDefault();
      const f = this.frame();
      const r = this.svg.getBoundingClientRect();
      const px = f.box[0] + ((ev.clientX - r.left) / r.width) * f.box[2];
      const py = f.box[1] + ((ev.clientY - r.top) / r.height) * f.box[3];
      const k = ev.deltaY > 0 ? 1.2 : 1 / 1.2;
      this.view = { x: px - (px - f.box[0]) * k, y: py - (py - f.box[1]) * k, w: f.box[2] * k, h: f.box[3] * k };
      this.render();
    }, { passive: false });
    this.svg.addEventListener("pointerdown", (ev) => {
      if (!this.view) return;
      drag = { x: ev.clientX, y: ev.clientY, view: { ...this.view }, mpp: this.frame().mpp };
      this.svg.setPointerCapture(ev.pointerId);
    });
    this.svg.addEventListener("pointermove", (ev) => {
      if (!drag) return;
      this.view = { ...drag.view, x: drag.view.x - (ev.clientX - drag.x) * drag.mpp,
        y: drag.view.y - (ev.clientY - drag.y) * drag.mpp };
      this.render();
    });
    const end = () => { drag = null; };
    this.svg.addEventListener("pointerup", end);
    this.svg.addEventListener("pointercancel", end);
    this.svg.addEventListener("dblclick", () => this.line && this.fit([...this.line.towers, ...this.line.hangars]));
  }
}
