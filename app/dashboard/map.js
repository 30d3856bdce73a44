// The map: OpenLayers (vendor/ol/ol.js, the global `ol`, loaded before this module) drawing on a 2-D
// canvas in Web Mercator, over the bundled Natural Earth countries and, if /dashboard/config.json names
// one, an XYZ tile basemap, and under the line the hillshade of its terrain when it has DEM rasters. Every setter changes the features it owns in place (a telemetry update moves
// one feature); only a new line makes the tower and hangar features anew.

const ol = window.ol;
export const SORTIE_COLOURS = ["#1f6feb", "#e8590c", "#2f9e44", "#9c36b5", "#0c8599", "#c2255c",
  "#7950f2", "#b08900", "#495057", "#66a80f"];

export function riskClass(p) {
  if (p === null || p === undefined) return "risk-none";
  return p < 0.3 ? "risk-low" : p <= 0.7 ? "risk-mid" : "risk-high";
}

const RISK_COLOURS = { "risk-low": "#2f9e44", "risk-mid": "#f59f00", "risk-high": "#e03131", "risk-none": "#adb5bd" };
const STATE_COLOURS = { docked: "#2f9e44", flying: "#1f6feb", charging: "#f59f00", unavailable: "#868e96" };
const INK = "#141b24", WHITE = "#ffffff", FOLLOWED = "#d6336c", CONDUCTOR = "#8a949e";
const FONT = 'system-ui, -apple-system, "Segoe UI", Roboto, Arial, sans-serif';
const WORLD_URL = "/dashboard/vendor/world-atlas/countries-50m.json";
const WORLD_CREDIT = "Natural Earth";
const HILLSHADE_OPACITY = 0.55;  // the hillshade lets the outlines or tiles under it show through
const TERRAIN_NAMES_MAX = 3;     // the credit names this many of a line's rasters, and counts the others
const ARROW_MIN_PX = 24;       // a leg shorter than this on screen gets no direction arrow
const TOWER_LABELS_MAX = 60;   // a line of more towers labels them only zoomed in, below ...
const TOWER_LABEL_RES = 30;    // ... this many map metres a pixel
const LABEL_PAD_PX = 4;        // a label's padding, left and right together, in which nothing else is placed
const HALO_PX = 3;             // the white halo round a label's text, which OpenLayers counts in its box
const LABEL_INSET_PX = LABEL_PAD_PX / 2 + HALO_PX;  // how far a label's box reaches before its anchor
const EDGE_PX = 8;             // labels keep this far inside the map's edge
const MIN_FIT_M = 400;         // fitting one point shows at least this much around it
const CLEAR_PX = 12;           // a fitted feature keeps this far from the controls over the map
const VEHICLE_R = 7;           // a fleet marker's radius ...
const VEHICLE_LABEL_DX = 9;    // ... and how far beside it its name starts
const FOLLOWED_R = 13;         // the followed vehicle's halo (its stroke reaches 1 px further) ...
const HANGAR_LABEL_DX = FOLLOWED_R + 2 + LABEL_INSET_PX;  // ... which a hangar's label keeps clear of beside it
const HANGAR_LABEL_DY = FOLLOWED_R + 2 + 10;  // ... and above or below it (half a label's box is 9 px high)
const HANGAR_SIDES = [["left", HANGAR_LABEL_DX, 0], ["right", -HANGAR_LABEL_DX, 0], ["center", 0, -HANGAR_LABEL_DY],
  ["center", 0, HANGAR_LABEL_DY]];  // a hangar label's text alignment and offset: right, left, above, below
const MARK_R_PX = 9;           // the half width of a tower dot's or hangar square's box, with its stroke
const TOWER_LABEL_DX = 6 + LABEL_INSET_PX + 1;  // a tower's label clear of its own dot's box (6 px)
const SCALE_MIN_PX = 64, SCALE_MAX_PX = 160;  // the scale bar's width range ...
const SCALE_CHROME_PX = 16;    // ... and its padding and border (style.css .ol-scale-line)
const WORLD_M = 2 * 20037508.342789244;  // Web Mercator's width

const point = (lat, lon) => new ol.geom.Point(ol.proj.fromLonLat([lon, lat]));
const projected = (coords) => coords.map((c) => ol.proj.fromLonLat(c));
const stroke = (color, width, lineDash) => new ol.style.Stroke({ color, width, lineDash, lineCap: "round", lineJoin: "round" });
const fill = (color) => new ol.style.Fill({ color });

// Made once and shared by every feature that looks alike (OpenLayers draws a style's image once).
const TOWER_DOTS = Object.fromEntries(Object.entries(RISK_COLOURS).map(([k, c]) => [k,
  new ol.style.Style({ image: new ol.style.Circle({ radius: 5, fill: fill(c), stroke: stroke(WHITE, 1.2),
    declutterMode: "obstacle" }) })]));
const HANGAR_SQUARES = Object.fromEntries(["active", "maintenance", "offline"].map((s) => [s,
  new ol.style.Style({ image: new ol.style.RegularShape({ points: 4, radius: 8.5, angle: Math.PI / 4,
    fill: fill(s === "active" ? INK : "#868e96"), stroke: stroke(WHITE, 1.5), declutterMode: "obstacle" }) })]));
const VEHICLE_DOTS = Object.fromEntries(Object.entries(STATE_COLOURS).map(([k, c]) => [k,
  new ol.style.Style({ image: new ol.style.Circle({ radius: VEHICLE_R, fill: fill(c), stroke: stroke(WHITE, 2),
    declutterMode: "none" }) })]));
const FOLLOWED_MARK = [
  new ol.style.Style({ image: new ol.style.Circle({ radius: FOLLOWED_R, fill: fill("rgba(214, 51, 108, 0.25)"),
    stroke: stroke(FOLLOWED, 1.5), declutterMode: "none" }) }),
  new ol.style.Style({ image: new ol.style.RegularShape({ points: 3, radius: 8, fill: fill(WHITE),
    stroke: stroke(FOLLOWED, 2), declutterMode: "none" }) }),
];
const CONDUCTOR_STYLE = new ol.style.Style({ stroke: stroke("rgba(138, 148, 158, 0.8)", 1.5, [6, 4]) });
const WORLD_STYLE = new ol.style.Style({ fill: fill("#eef1e8"), stroke: stroke("#b9c1b3", 0.8) });
// A ring across the antimeridian (Fiji, Chukotka) made continuous: its points past 180° lie beyond
// the world's edge instead of joining the two ends by a line across the whole map.
function unwrapped(ring) {
  let shift = 0;
  return ring.map(([x, y], k) => {
    const jump = k ? x - ring[k - 1][0] : 0;
    if (jump > WORLD_M / 2) shift -= WORLD_M; else if (jump < -WORLD_M / 2) shift += WORLD_M;
    return [x + shift, y];
  });
}

function unwrapWorld(features) {
  for (const f of features) {
    const g = f.getGeometry();
    if (ol.extent.getWidth(g.getExtent()) < WORLD_M / 2) continue;
    const polygons = g.getType() === "Polygon" ? [g.getCoordinates()] : g.getCoordinates();
    const fixed = polygons.map((rings) => rings.map(unwrapped));
    g.setCoordinates(g.getType() === "Polygon" ? fixed[0] : fixed);
  }
}

const arrows = new Map();  // colour and angle (5° steps) -> the arrowhead drawn so

function arrowHead(colour, angle) {
  const step = Math.round(angle / (Math.PI / 36));
  const key = `${colour}/${step}`;
  if (!arrows.has(key)) {
    arrows.set(key, new ol.style.RegularShape({ points: 3, radius: 5, rotation: step * (Math.PI / 36),
      fill: fill(colour), stroke: stroke(WHITE, 1), declutterMode: "none" }));
  }
  return arrows.get(key);
}

const TOWER_FONT = `400 10px ${FONT}`, NAME_FONT = `700 11px ${FONT}`;
const widths = new Map();  // font and text -> its width on screen (px)
let measurer = null;

function textWidth(text, font) {
  const key = `${font}/${text}`;
  if (!widths.has(key)) {
    measurer ||= document.createElement("canvas").getContext("2d");
    measurer.font = font;
    widths.set(key, measurer.measureText(text).width + LABEL_PAD_PX);
  }
  return widths.get(key);
}

const FONT_PX = /(\d+)px/;

// The box on screen ([left, top, right, bottom], CSS pixels) of a label whose point is at `px`, as
// OpenLayers declutters it (a pixel or two larger): its padding and halo lie before its anchor on the side
// the text starts from.
function labelBox(px, t) {
  const w = textWidth(t.getText(), t.getFont()) + 2 * HALO_PX;
  const h = 1.2 * parseFloat(FONT_PX.exec(t.getFont())[1]) + 2 + 2 * HALO_PX;
  const x = px[0] + t.getOffsetX(), y = px[1] + t.getOffsetY(), pad = LABEL_INSET_PX;
  const align = t.getTextAlign();
  const left = align === "right" ? x - w + pad : align === "center" ? x - w / 2 : x - pad;
  return [left, y - h / 2, left + w, y + h / 2];
}

function label(text, { bold = false, colour = "#4a5561", align = "left", dx = 0, dy = 0 } = {}) {
  return new ol.style.Text({ text, font: bold ? NAME_FONT : TOWER_FONT, fill: fill(colour),
    stroke: stroke(WHITE, HALO_PX), textAlign: align, textBaseline: "middle", offsetX: dx, offsetY: dy,
    padding: [1, LABEL_PAD_PX / 2, 1, LABEL_PAD_PX / 2] });
}

// Layers bottom to top. The point layers declutter together; the higher one wins a collision, so a
// hangar's label is never hidden by a vehicle's, and a tower's label never covers either.
const LAYERS = ["world", "tiles", "hillshade", "conductor", "sorties", "tracks", "towers", "hangars", "vehicles", "hangarLabels"];
const DECLUTTERED = new Set(["towers", "hangars", "vehicles", "hangarLabels"]);

export class LineMap {
  constructor(container) {
    this.container = container;
    this.line = null;        // {towers: [{id, number, lat, lon, p_high}], hangars: [...]}
    this.vehicle = null;     // {lat, lon, label}: the one dispatch the Live panel follows
    this.towerFeatures = [];
    this.hangarFeatures = [];
    this.sortieFeatures = new Map();  // seq -> its leg
    this.trackFeatures = new Map();   // id -> {planned, flown, flownPoints}
    this.fleetFeatures = new Map();   // vehicle id -> its marker
    this.sources = {};
    this.layers = {};
    const canvas = document.createElement("div");
    canvas.className = "map-canvas";
    container.prepend(canvas);  // under the legend, north arrow and credits
    for (const [z, name] of LAYERS.entries()) {
      if (name === "tiles" || name === "hillshade") continue;  // added once there is one to show
      this.sources[name] = name === "world"
        ? new ol.source.Vector({ url: WORLD_URL, format: new ol.format.TopoJSON({ layers: ["countries"] }), overlaps: false })
        : new ol.source.Vector();
      this.layers[name] = new ol.layer.Vector({ source: this.sources[name], zIndex: z, declutter: DECLUTTERED.has(name),
        style: this.styleOf(name), properties: { name } });
    }
    this.sources.world.on("featuresloadend", (ev) => unwrapWorld(ev.features));
    this.followed = new ol.Feature({ geometry: new ol.geom.Point([0, 0]), kind: "followed" });
    this.conductor = new ol.Feature({ geometry: new ol.geom.LineString([]), kind: "conductor" });
    this.olMap = new ol.Map({
      target: canvas,
      layers: LAYERS.filter((n) => this.layers[n]).map((n) => this.layers[n]),
      view: new ol.View({ center: [0, 0], zoom: 2, enableRotation: false, maxZoom: 19 }),
      controls: [new ol.control.ScaleLine({ units: "metric", minWidth: SCALE_MIN_PX, maxWidth: SCALE_MAX_PX })],
      interactions: ol.interaction.defaults.defaults({ doubleClickZoom: false, altShiftDragRotate: false,
        pinchRotate: false }),
    });
    // labels are placed from where their point is on screen: place them again once the view stops
    this.olMap.on("moveend", () => { for (const n of ["towers", "vehicles", "hangarLabels"]) this.layers[n].changed(); });
    // a fitted view is fitted again when the map's size changes (the panels below it fill in), until the
    // user moves it
    this.olMap.on("change:size", () => { if (this.fitted) this.fit(this.fitted); });
    this.olMap.on("pointerdrag", () => { this.fitted = null; });
    this.container.addEventListener("wheel", () => { this.fitted = null; }, { passive: true });
    this.olMap.on("dblclick", (ev) => {
      ev.preventDefault();
      if (this.line) this.fit([...this.line.towers, ...this.line.hangars]);
    });
    this.olMap.on("pointermove", (ev) => {
      if (ev.dragging) return;
      const hit = this.olMap.forEachFeatureAtPixel(ev.pixel, (f) => f.get("title") && f, { hitTolerance: 3 });
      canvas.title = hit ? hit.get("title") : "";
    });
    this.legend = container.querySelector(".legend");
    this.credit = container.querySelector("[data-basemap-credit]");
    this.basemapCredit = null;
    this.hillshade = null;   // {url, extent, names, count, loaded}: the line's terrain drawn
    this.showCredit();
    this.showLegend();
    fetch("/dashboard/config.json").then((r) => (r.ok ? r.json() : null)).then((c) => {
      if (c?.basemap) this.setBasemap(c.basemap);
    }).catch((e) => console.warn("no basemap config", e));
  }

  // The credits of what is drawn under the line: the tile basemap's, the terrain's rasters, Natural Earth.
  showCredit() {
    let terrain = null;
    if (this.hillshade) {
      const { names, count } = this.hillshade;
      const more = count - Math.min(names.length, TERRAIN_NAMES_MAX);
      terrain = `terrain: ${names.slice(0, TERRAIN_NAMES_MAX).join(", ")}${more > 0 ? ` and ${more} more` : ""}`;
    }
    if (this.credit) this.credit.textContent = [this.basemapCredit, terrain, WORLD_CREDIT].filter(Boolean).join(" · ");
  }

  // An XYZ raster basemap over the world outlines (which show where a tile is missing).
  setBasemap({ url, attribution }) {
    if (this.layers.tiles) this.olMap.removeLayer(this.layers.tiles);
    this.layers.tiles = new ol.layer.Tile({ source: new ol.source.XYZ({ url, maxZoom: 19 }), zIndex: LAYERS.indexOf("tiles"),
      properties: { name: "tiles" } });
    this.olMap.addLayer(this.layers.tiles);
    this.basemapCredit = attribution || null;
    this.showCredit();
  }

  // The line's terrain lit from the north-west (GET /lines/{id}/terrain/hillshade: `url` of its PNG, its
  // WGS84 `extent` [west, south, east, north], the rasters' `names` and `count`) over the outlines and
  // any tile basemap, under the line; null takes it away.
  setHillshade(hillshade) {
    if (this.layers.hillshade) this.olMap.removeLayer(this.layers.hillshade);
    if (this.hillshade?.url.startsWith("blob:")) URL.revokeObjectURL(this.hillshade.url);
    this.layers.hillshade = null;
    const shown = this.hillshade = hillshade && { ...hillshade, loaded: false };
    if (shown) {
      const source = new ol.source.ImageStatic({ url: shown.url, imageExtent: shown.extent, projection: "EPSG:4326" });
      source.on("imageloadend", () => { shown.loaded = true; });
      source.on("imageloaderror", () => console.warn("the hillshade could not be drawn", shown.url));
      this.layers.hillshade = new ol.layer.Image({ source, opacity: HILLSHADE_OPACITY,
        zIndex: LAYERS.indexOf("hillshade"), properties: { name: "hillshade" } });
      this.olMap.addLayer(this.layers.hillshade);
    }
    this.showCredit();
    this.showLegend();
  }

  styleOf(name) {
    switch (name) {
      case "world": return WORLD_STYLE;
      case "conductor": return CONDUCTOR_STYLE;
      case "sorties": return (f, res) => this.sortieStyle(f, res);
      case "tracks": return (f) => f.get("style");
      case "towers": return (f, res) => this.towerStyle(f, res);
      case "hangars": return (f) => HANGAR_SQUARES[f.get("status")] || HANGAR_SQUARES.active;
      case "vehicles": return (f) => this.vehicleStyle(f);
      case "hangarLabels": return (f) => this.hangarLabel(f);
      default: throw new Error(`no style for layer ${name}`);
    }
  }

  // Which side of its point a label goes, so that it stays inside the map: right unless that runs off.
  side(f, widthPx) {
    const size = this.olMap.getSize();
    const px = size && this.olMap.getPixelFromCoordinate(f.getGeometry().getCoordinates());
    if (!px) return { right: true, below: false };
    return { right: px[0] + widthPx + EDGE_PX < size[0], below: px[1] < 14 + EDGE_PX };
  }

  towerStyle(f, res) {
    const dot = TOWER_DOTS[f.get("risk")];
    if (this.towerFeatures.length > TOWER_LABELS_MAX && res > TOWER_LABEL_RES) return dot;
    const { right, below } = this.side(f, textWidth(f.get("label"), TOWER_FONT) + TOWER_LABEL_DX);
    const key = `${right}${below}`;
    const cache = (f.labels ||= {});
    cache[key] ||= new ol.style.Style({ text: label(f.get("label"), { align: right ? "left" : "right",
      dx: right ? TOWER_LABEL_DX : -TOWER_LABEL_DX, dy: below ? 9 : -7 }) });
    return [dot, cache[key]];
  }

  // A hangar's label on the first side of it (right, left, above, below) that stays inside the map and
  // covers no tower dot or other hangar: it is placed before them (the top layer wins), so it keeps
  // clear of them itself. Where every side covers one, the first side inside the map.
  hangarLabel(f) {
    const text = f.get("label");
    const cache = (f.labels ||= {});
    const sides = HANGAR_SIDES.map(([align, dx, dy], k) => (cache[k] ||= new ol.style.Style({
      text: label(text, { bold: true, colour: INK, align, dx, dy }) })));
    const size = this.olMap.getSize();
    const px = size && this.olMap.getPixelFromCoordinate(f.getGeometry().getCoordinates());
    if (!px) return sides[0];
    const inside = sides.filter((s) => {
      const [left, top, right, bottom] = labelBox(px, s.getText());
      return left >= EDGE_PX && top >= EDGE_PX && right <= size[0] - EDGE_PX && bottom <= size[1] - EDGE_PX;
    });
    return inside.find((s) => !this.covers(labelBox(px, s.getText()), f)) || inside[0] || sides[0];
  }

  // Whether a box on screen covers a tower dot or a hangar square other than `self`'s.
  covers([left, top, right, bottom], self) {
    const r = MARK_R_PX;
    const a = this.olMap.getCoordinateFromPixel([left - r, bottom + r]);
    const b = this.olMap.getCoordinateFromPixel([right + r, top - r]);
    const extent = ol.extent.boundingExtent([a, b]);
    return this.sources.towers.getFeaturesInExtent(extent).length > 0
      || this.sources.hangars.getFeaturesInExtent(extent).some((h) => h !== self);
  }

  // A fleet marker with its name above left (the hangar's label is on the right of the hangar it stands
  // in), or above right where the left would run off the map.
  vehicleStyle(f) {
    if (f.get("kind") === "followed") return FOLLOWED_MARK;
    const name = f.get("name");
    const size = this.olMap.getSize();
    const px = size && this.olMap.getPixelFromCoordinate(f.getGeometry().getCoordinates());
    const left = !px || px[0] - VEHICLE_LABEL_DX - textWidth(name, NAME_FONT) - HALO_PX >= EDGE_PX;
    const cache = (f.labels ||= {});
    const key = `${f.get("state")}/${name}/${left}`;
    cache[key] ||= [VEHICLE_DOTS[f.get("state")] || VEHICLE_DOTS.unavailable, new ol.style.Style({
      text: label(name, { bold: true, colour: INK, align: left ? "right" : "left",
        dx: left ? -VEHICLE_LABEL_DX : VEHICLE_LABEL_DX, dy: -11 }) })];
    return cache[key];
  }

  // A sortie's legs in its colour, with an arrowhead halfway along each leg long enough on screen.
  sortieStyle(f, res) {
    const colour = f.get("colour");
    const styles = [f.get("lineStyle")];
    for (const [mid, angle] of this.arrowsOf(f, res)) {
      styles.push(new ol.style.Style({ geometry: new ol.geom.Point(mid), image: arrowHead(colour, angle) }));
    }
    return styles;
  }

  arrowsOf(f, res) {
    const xy = f.getGeometry().getCoordinates();
    const out = [];
    for (let k = 1; k < xy.length; k++) {
      const [a, b] = [xy[k - 1], xy[k]];
      const dx = b[0] - a[0], dy = b[1] - a[1];
      if (Math.hypot(dx, dy) / res < ARROW_MIN_PX) continue;
      out.push([[(a[0] + b[0]) / 2, (a[1] + b[1]) / 2], Math.PI / 2 - Math.atan2(dy, dx)]);
    }
    return out;
  }

  setLine(line) {
    this.line = line;
    this.setHillshade(null);  // the new line's comes when it has one
    this.setSorties([]);
    this.setVehicle(null);
    this.setFleet([]);
    this.setTracks([]);
    this.towerFeatures = line.towers.map((t) => new ol.Feature({
      geometry: point(t.lat, t.lon), kind: "tower", id: t.number, risk: riskClass(t.p_high), label: String(t.number),
      title: `tower ${t.number}${t.name && t.name !== String(t.number) ? ` (${t.name})` : ""} · risk ${t.p_high ?? "not assessed"}`,
    }));
    this.hangarFeatures = line.hangars.map((h) => new ol.Feature({
      geometry: point(h.lat, h.lon), kind: "hangar", id: h.id, status: h.status, label: `${h.name} · ${h.battery_sets} sets`,
      title: `hangar ${h.name} · ${h.battery_sets} battery sets · ${h.status}`,
    }));
    this.sources.towers.clear(true);
    this.sources.towers.addFeatures(this.towerFeatures);
    for (const name of ["hangars", "hangarLabels"]) {
      this.sources[name].clear(true);
      this.sources[name].addFeatures(this.hangarFeatures);  // one feature, drawn by both layers
    }
    this.conductor.getGeometry().setCoordinates(projected(line.towers.map((t) => [t.lon, t.lat])));
    this.sources.conductor.clear(true);
    if (line.towers.length > 1) this.sources.conductor.addFeature(this.conductor);
    this.showLegend();
    const pts = [...line.towers, ...line.hangars];
    if (pts.length) this.fit(pts);
  }

  // The padding that keeps every fitted feature clear of the legend, north arrow, scale bar and credits:
  // each one is cleared on the side that costs the map the smaller share of its width or height. The
  // scale bar grows with the zoom up to its largest width, which is cleared.
  padding() {
    this.legend?.classList.add("full");  // measured with every entry, so that one shown later covers nothing
    const box = this.container.getBoundingClientRect();
    const pad = [16, 16, 16, 16];  // top, right, bottom, left
    for (const el of this.container.querySelectorAll(".legend, .north, .credits, .ol-scale-line")) {
      const r = el.getBoundingClientRect().toJSON();
      if (!r.width || !r.height) continue;
      if (el.matches(".ol-scale-line")) r.right = r.left + SCALE_MAX_PX + SCALE_CHROME_PX;
      const [left, right] = [r.right - box.left, box.right - r.left].map((d) => d + CLEAR_PX);
      const [top, bottom] = [r.bottom - box.top, box.bottom - r.top].map((d) => d + CLEAR_PX);
      const across = Math.min(left, right) / box.width, down = Math.min(top, bottom) / box.height;
      if (across < down) {
        if (left < right) pad[3] = Math.max(pad[3], left); else pad[1] = Math.max(pad[1], right);
      } else if (top < bottom) pad[0] = Math.max(pad[0], top);
      else pad[2] = Math.max(pad[2], bottom);
    }
    this.legend?.classList.remove("full");
    return pad;
  }

  fit(pts) {
    if (!pts.length) return;
    this.fitted = pts;
    this.olMap.updateSize();
    const size = this.olMap.getSize();
    if (!size || !size[0] || !size[1]) return;  // hidden: fitted once it has a size
    const xy = pts.map((p) => ol.proj.fromLonLat([p.lon, p.lat]));
    let extent = ol.extent.boundingExtent(xy);
    const grow = MIN_FIT_M - Math.min(ol.extent.getWidth(extent), ol.extent.getHeight(extent));
    if (grow > 0) extent = ol.extent.buffer(extent, grow / 2);
    this.olMap.getView().fit(extent, { padding: this.padding(), size, maxZoom: 18 });
  }

  setSorties(sorties) {
    const seen = new Set();
    for (const s of sorties) {
      seen.add(s.seq);
      const coords = projected(s.coords);
      const f = this.sortieFeatures.get(s.seq);
      if (f) { f.getGeometry().setCoordinates(coords); continue; }
      const colour = SORTIE_COLOURS[(s.seq - 1) % SORTIE_COLOURS.length];
      const made = new ol.Feature({ geometry: new ol.geom.LineString(coords), kind: "sortie", seq: s.seq, colour,
        lineStyle: new ol.style.Style({ stroke: stroke(colour, 2.5) }), title: `sortie ${s.seq}` });
      this.sortieFeatures.set(s.seq, made);
      this.sources.sorties.addFeature(made);
    }
    this.drop(this.sortieFeatures, seen, this.sources.sorties);
    this.showLegend();
  }

  setVehicle(vehicle) {
    this.vehicle = vehicle;
    const src = this.sources.vehicles;
    if (!vehicle) {
      if (src.hasFeature(this.followed)) src.removeFeature(this.followed);
    } else {
      this.followed.getGeometry().setCoordinates(ol.proj.fromLonLat([vehicle.lon, vehicle.lat]));
      this.followed.set("title", vehicle.label);
      if (!src.hasFeature(this.followed)) src.addFeature(this.followed);
    }
    this.showLegend();
  }

  // Several vehicles at once, each marker coloured by its state (docked, flying, charging, unavailable).
  setFleet(vehicles) {
    const seen = new Set();
    for (const v of vehicles) {
      seen.add(v.id);
      const at = ol.proj.fromLonLat([v.lon, v.lat]);
      const props = { name: v.name, state: v.state, lat: v.lat, lon: v.lon, title: v.label };
      const f = this.fleetFeatures.get(v.id);
      if (f) {
        f.getGeometry().setCoordinates(at);
        f.setProperties(props);
        continue;
      }
      const made = new ol.Feature({ geometry: new ol.geom.Point(at), kind: "vehicle", id: v.id, ...props });
      this.fleetFeatures.set(v.id, made);
      this.sources.vehicles.addFeature(made);
    }
    this.drop(this.fleetFeatures, seen, this.sources.vehicles);
    this.showLegend();
  }

  // Several dispatches at once: each one's planned route (dashed) and the track it has flown (solid).
  setTracks(tracks) {
    const seen = new Set();
    for (const t of tracks) {
      seen.add(t.id);
      let parts = this.trackFeatures.get(t.id);
      if (!parts) {
        parts = {
          planned: new ol.Feature({ geometry: new ol.geom.MultiLineString([]), kind: "planned", title: "planned route",
            style: new ol.style.Style({ stroke: stroke(t.colour + "8c", 2, [6, 4]) }) }),
          flown: new ol.Feature({ geometry: new ol.geom.LineString([]), kind: "flown", title: "flown track",
            style: new ol.style.Style({ stroke: stroke(t.colour, 3.5) }) }),
        };
        this.trackFeatures.set(t.id, parts);
        this.sources.tracks.addFeatures([parts.planned, parts.flown]);
      }
      parts.flownPoints = t.flown.length;
      parts.plannedParts = t.route.length;
      parts.planned.getGeometry().setCoordinates(t.route.map(projected));
      parts.flown.getGeometry().setCoordinates(t.flown.length > 1 ? projected(t.flown) : []);
    }
    for (const [id, parts] of this.trackFeatures) {
      if (seen.has(id)) continue;
      this.sources.tracks.removeFeature(parts.planned);
      this.sources.tracks.removeFeature(parts.flown);
      this.trackFeatures.delete(id);
    }
    this.showLegend();
  }

  drop(features, seen, source) {
    for (const [key, f] of features) {
      if (seen.has(key)) continue;
      source.removeFeature(f);
      features.delete(key);
    }
  }

  // Show the legend's entry of each symbol drawn now and hide the others: it names all that the map
  // shows and takes no room for what it does not.
  showLegend() {
    if (!this.legend) return;
    const drawn = new Set(this.symbols());
    for (const el of this.legend.querySelectorAll("[data-symbol]")) el.hidden = !drawn.has(el.dataset.symbol);
  }

  // Each label the map places at this view whose point is on screen (towers while labelled, hangars,
  // vehicles; a label declutter drops is counted too), with its box on screen in CSS pixels from the
  // map's top left ([left, top, right, bottom]).
  labels() {
    const size = this.olMap.getSize();
    if (!size || !this.line) return [];
    const res = this.olMap.getView().getResolution();
    const out = [];
    const add = (kind, f, styles) => {
      const px = this.olMap.getPixelFromCoordinate(f.getGeometry().getCoordinates());
      if (!px || px[0] < 0 || px[1] < 0 || px[0] > size[0] || px[1] > size[1]) return;
      for (const style of [styles].flat()) {
        const t = style.getText();
        if (!t) continue;
        out.push({ kind, text: t.getText(), box: labelBox(px, t) });
      }
    };
    for (const f of this.towerFeatures) add("tower", f, this.towerStyle(f, res));
    for (const f of this.hangarFeatures) add("hangar", f, this.hangarLabel(f));
    for (const f of this.fleetFeatures.values()) add("vehicle", f, this.vehicleStyle(f));
    return out;
  }

  // Each vehicle marker's box on screen (the followed one with its halo), as labels() has them.
  marks() {
    const out = [];
    const add = (id, f, r) => {
      const px = this.olMap.getPixelFromCoordinate(f.getGeometry().getCoordinates());
      if (px) out.push({ id, box: [px[0] - r, px[1] - r, px[0] + r, px[1] + r] });
    };
    for (const [id, f] of this.fleetFeatures) add(id, f, VEHICLE_R + 2);
    if (this.vehicle) add("followed", this.followed, FOLLOWED_R + 1.5);
    return out;
  }

  // What is drawn, for tests and scripts (window.tpMap.counts()): the towers, the hangars and their
  // labels, the plan's sorties, the vehicle markers, the dispatches' tracks and those with a flown part,
  // the labels placed at this view, and the hillshade (1 once its image is loaded and drawn).
  counts() {
    const tracks = [...this.trackFeatures.values()];
    return {
      labels: this.labels().length,
      towers: this.towerFeatures.length,
      hangars: this.hangarFeatures.length,
      hangarLabels: this.hangarFeatures.map((f) => f.get("label")),
      sorties: this.sortieFeatures.size,
      vehicles: this.fleetFeatures.size + (this.vehicle ? 1 : 0),
      tracks: tracks.length,
      flown: tracks.filter((t) => t.flownPoints > 1).length,
      hillshade: this.hillshade?.loaded && this.olMap.getLayers().getArray().includes(this.layers.hillshade) ? 1 : 0,
    };
  }

  // Each feature of one kind as plain data, for tests and scripts: "towers" (id, risk), "hangars" (id,
  // label, status), "sorties" (seq, colour, arrows at the current zoom), "tracks" (id, planned parts,
  // flown points), "vehicles" (id, name, state, lat, lon; the followed one with id "followed" and its
  // label), "hillshade" (extent, names, loaded, zIndex; none or one).
  drawn(kind) {
    const res = this.olMap.getView().getResolution();
    switch (kind) {
      case "towers": return this.towerFeatures.map((f) => ({ id: f.get("id"), risk: f.get("risk") }));
      case "hangars": return this.hangarFeatures.map((f) => ({ id: f.get("id"), label: f.get("label"), status: f.get("status") }));
      case "sorties": return [...this.sortieFeatures.values()].map((f) => ({ seq: f.get("seq"), colour: f.get("colour"),
        arrows: this.arrowsOf(f, res).length }));
      case "tracks": return [...this.trackFeatures].map(([id, t]) => ({ id, planned: t.plannedParts, flown: t.flownPoints }));
      case "vehicles": return [
        ...[...this.fleetFeatures.values()].map((f) => ({ id: f.get("id"), name: f.get("name"), state: f.get("state"),
          lat: f.get("lat"), lon: f.get("lon") })),
        ...(this.vehicle ? [{ id: "followed", name: this.vehicle.name, state: this.vehicle.state, lat: this.vehicle.lat,
          lon: this.vehicle.lon, label: this.vehicle.label }] : []),
      ];
      case "hillshade": return this.hillshade ? [{ extent: this.hillshade.extent, names: this.hillshade.names,
        loaded: this.hillshade.loaded, zIndex: this.layers.hillshade.getZIndex() }] : [];
      default: throw new Error(`no features of kind ${kind}`);
    }
  }

  // The legend's keys of every symbol drawn now (index.html #legend [data-symbol]).
  symbols() {
    const out = new Set(["world"]);
    for (const f of this.towerFeatures) out.add(f.get("risk"));
    if (this.hangarFeatures.length) out.add("hangar");
    if (this.hillshade) out.add("hillshade");
    if (this.towerFeatures.length > 1) out.add("conductor");
    if (this.sortieFeatures.size) out.add("sortie").add("arrow");
    for (const t of this.trackFeatures.values()) {
      if (t.plannedParts) out.add("planned");
      if (t.flownPoints > 1) out.add("flown");
    }
    for (const f of this.fleetFeatures.values()) out.add(`state-${f.get("state")}`);
    if (this.vehicle) out.add("followed");
    return [...out];
  }
}
