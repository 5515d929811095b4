// Hand-written SVG pictures for the results view: front position vs time, plan-view deposit map, side view.
// No charting library: each function returns one <svg> element (the deposit raster is a canvas-made PNG
// embedded as an SVG <image>).

const NS = 'http://www.w3.org/2000/svg';

export function el(tag, attrs = {}, children = []) {
  const e = document.createElementNS(NS, tag);
  for (const [k, v] of Object.entries(attrs)) if (v !== undefined && v !== null) e.setAttribute(k, String(v));
  for (const c of [].concat(children)) if (c !== null && c !== undefined) e.append(c instanceof Node ? c : String(c));
  return e;
}

const num = (v) => (typeof v === 'number' && Number.isFinite(v) ? v : null);

// "Nice" tick values covering [lo, hi] with about `count` steps.
export function niceTicks(lo, hi, count = 5) {
  if (!(hi > lo)) { hi = lo + 1; }
  const raw = (hi - lo) / count;
  const mag = Math.pow(10, Math.floor(Math.log10(raw)));
  const step = [1, 2, 2.5, 5, 10].map((m) => m * mag).find((s) => s >= raw) ?? 10 * mag;
  const ticks = [];
  for (let v = Math.ceil(lo / step - 1e-9) * step; v <= hi + step * 1e-9; v += step) ticks.push(+v.toFixed(12));
  return { ticks, step };
}

function fmtTick(v, step) {
  const d = Math.max(0, -Math.floor(Math.log10(step) + 1e-9));
  return v.toFixed(Math.min(d + (step / Math.pow(10, Math.floor(Math.log10(step))) === 2.5 ? 1 : 0), 6));
}

export const SERIES_COLOURS = ['#1f5fbf', '#d0571b', '#2a9d4b', '#9b3fb5', '#b8860b', '#0f8b8d', '#c2185b', '#555'];

// Perceptually ordered colour ramp (viridis stops), t in [0, 1].
const RAMP = [[68, 1, 84], [72, 40, 120], [62, 74, 137], [49, 104, 142], [38, 130, 142], [31, 158, 137],
              [53, 183, 121], [110, 206, 88], [181, 222, 43], [253, 231, 37]];
export function ramp(t) {
  t = Math.min(1, Math.max(0, t)) * (RAMP.length - 1);
  const i = Math.min(RAMP.length - 2, Math.floor(t));
  const f = t - i;
  return RAMP[i].map((a, k) => Math.round(a + f * (RAMP[i + 1][k] - a)));
}

function axes(g, { x0, x1, y0, y1, px, py, left, top, w, h, xLabel, yLabel, grid = true }) {
  const xt = niceTicks(x0, x1, Math.max(3, Math.round(w / 90)));
  const yt = niceTicks(y0, y1, Math.max(3, Math.round(h / 60)));
  const ax = el('g', { class: 'axes' });
  for (const v of xt.ticks) {
    if (v < x0 - 1e-12 || v > x1 + 1e-12) continue;
    const X = px(v);
    if (grid) ax.append(el('line', { class: 'grid', x1: X, x2: X, y1: top, y2: top + h }));
    ax.append(el('line', { class: 'tick', x1: X, x2: X, y1: top + h, y2: top + h + 5 }));
    ax.append(el('text', { class: 'tick-label', x: X, y: top + h + 18, 'text-anchor': 'middle' }, fmtTick(v, xt.step)));
  }
  for (const v of yt.ticks) {
    if (v < y0 - 1e-12 || v > y1 + 1e-12) continue;
    const Y = py(v);
    if (grid) ax.append(el('line', { class: 'grid', x1: left, x2: left + w, y1: Y, y2: Y }));
    ax.append(el('line', { class: 'tick', x1: left - 5, x2: left, y1: Y, y2: Y }));
    ax.append(el('text', { class: 'tick-label', x: left - 8, y: Y + 4, 'text-anchor': 'end' }, fmtTick(v, yt.step)));
  }
  ax.append(el('rect', { class: 'frame', x: left, y: top, width: w, height: h }));
  ax.append(el('text', { class: 'axis-label', x: left + w / 2, y: top + h + 36, 'text-anchor': 'middle' }, xLabel));
  ax.append(el('text', { class: 'axis-label', transform: `translate(${left - 46},${top + h / 2}) rotate(-90)`,
                         'text-anchor': 'middle' }, yLabel));
  g.append(ax);
}

// series: [{name, colour, x:[], y:[], bold}], hLines: [{y, label}]
export function linePlot({ title, series, xLabel, yLabel, hLines = [], width = 640, height = 340, yMin }) {
  const left = 62, right = 16, top = 14, bottom = 48;
  const w = width - left - right, h = height - top - bottom;
  let x0 = Infinity, x1 = -Infinity, y0 = Infinity, y1 = -Infinity;
  for (const s of series) {
    s.x.forEach((xv, i) => {
      const yv = s.y[i];
      if (num(xv) === null || num(yv) === null) return;
      x0 = Math.min(x0, xv); x1 = Math.max(x1, xv); y0 = Math.min(y0, yv); y1 = Math.max(y1, yv);
    });
  }
  if (!Number.isFinite(x0)) { x0 = 0; x1 = 1; y0 = 0; y1 = 1; }
  for (const l of hLines) if (num(l.y) !== null) { y0 = Math.min(y0, l.y); y1 = Math.max(y1, l.y); }
  if (yMin !== undefined) y0 = Math.min(y0, yMin);
  x0 = Math.min(x0, 0);
  const pad = (y1 - y0) * 0.05 || 0.5; y1 += pad; if (yMin === undefined) y0 -= pad;
  if (x1 <= x0) x1 = x0 + 1;
  const px = (v) => left + ((v - x0) / (x1 - x0)) * w;
  const py = (v) => top + h - ((v - y0) / (y1 - y0)) * h;

  const svg = el('svg', { class: 'plot', viewBox: `0 0 ${width} ${height}`, role: 'img', 'aria-label': title });
  svg.append(el('title', {}, title));
  axes(svg, { x0, x1, y0, y1, px, py, left, top, w, h, xLabel, yLabel });
  const usedY = [];
  for (const l of hLines.filter((q) => num(q.y) !== null).sort((a, b) => b.y - a.y)) {
    const Y = py(l.y);
    svg.append(el('line', { class: 'ref-line', x1: left, x2: left + w, y1: Y, y2: Y }));
    // Labels of close lines go below their line instead of on top of each other.
    const below = usedY.some((u) => Math.abs(u - (Y - 4)) < 13);
    const ly = below ? Y + 13 : Y - 4;
    usedY.push(ly);
    svg.append(el('text', { class: 'ref-label', x: left + w - 4, y: ly, 'text-anchor': 'end' }, l.label));
  }
  const lines = el('g', { class: 'series' });
  series.forEach((s, k) => {
    const pts = [];
    s.x.forEach((xv, i) => { if (num(xv) !== null && num(s.y[i]) !== null) pts.push(`${px(xv).toFixed(1)},${py(s.y[i]).toFixed(1)}`); });
    if (pts.length === 0) return;
    lines.append(el('polyline', { class: 'series-line' + (s.bold ? ' bold' : ''), points: pts.join(' '),
                                  stroke: s.colour ?? SERIES_COLOURS[k % SERIES_COLOURS.length],
                                  'data-job': s.id ?? '', 'stroke-dasharray': s.dash }, el('title', {}, s.name)));
  });
  svg.append(lines);
  // Legend (top left, inside the frame).
  const leg = el('g', { class: 'legend' });
  series.forEach((s, k) => {
    const y = top + 14 + k * 16;
    leg.append(el('line', { x1: left + 10, x2: left + 30, y1: y - 4, y2: y - 4,
                            stroke: s.colour ?? SERIES_COLOURS[k % SERIES_COLOURS.length], 'stroke-width': 3,
                            'stroke-dasharray': s.dash }));
    leg.append(el('text', { x: left + 36, y }, s.name));
  });
  svg.append(leg);
  return svg;
}

// Marching squares over cell-centre values (padded with zeros so the contour closes); returns an SVG path
// string of segments in plan coordinates mapped by (px, py).
export function contourPath(values, nx, ny, x0, y0, cell, level, px, py) {
  const v = (i, j) => (i < 0 || j < 0 || i >= nx || j >= ny ? 0 : (values[j * nx + i] ?? 0));
  const X = (i) => x0 + (i + 0.5) * cell, Y = (j) => y0 + (j + 0.5) * cell;
  const parts = [];
  const seg = (a, b) => parts.push(`M${px(a[0]).toFixed(1)},${py(a[1]).toFixed(1)}L${px(b[0]).toFixed(1)},${py(b[1]).toFixed(1)}`);
  for (let j = -1; j < ny; j++) {
    for (let i = -1; i < nx; i++) {
      const a = v(i, j), b = v(i + 1, j), c = v(i + 1, j + 1), d = v(i, j + 1);
      const idx = (a >= level ? 1 : 0) | (b >= level ? 2 : 0) | (c >= level ? 4 : 0) | (d >= level ? 8 : 0);
      if (idx === 0 || idx === 15) continue;
      const lerp = (p, q, vp, vq) => { const t = (level - vp) / (vq - vp || 1e-30); return [p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])]; };
      const pa = [X(i), Y(j)], pb = [X(i + 1), Y(j)], pc = [X(i + 1), Y(j + 1)], pd = [X(i), Y(j + 1)];
      const eAB = () => lerp(pa, pb, a, b), eBC = () => lerp(pb, pc, b, c), eCD = () => lerp(pd, pc, d, c), eDA = () => lerp(pa, pd, a, d);
      switch (idx) {
        case 1: case 14: seg(eDA(), eAB()); break;
        case 2: case 13: seg(eAB(), eBC()); break;
        case 3: case 12: seg(eDA(), eBC()); break;
        case 4: case 11: seg(eBC(), eCD()); break;
        case 6: case 9: seg(eAB(), eCD()); break;
        case 7: case 8: seg(eDA(), eCD()); break;
        case 5: seg(eDA(), eAB()); seg(eBC(), eCD()); break;
        case 10: seg(eAB(), eBC()); seg(eCD(), eDA()); break;
      }
    }
  }
  return parts.join('');
}

const ringPath = (ring, px, py) =>
  ring.map((p, k) => `${k ? 'L' : 'M'}${px(p[0]).toFixed(1)},${py(p[1]).toFixed(1)}`).join('') + 'Z';

// Plan-view deposit thickness map. av = summary.avalanche.
export function depositMap(av, { width = 760 } = {}) {
  const dep = av.deposit, flume = av.flume ?? {};
  const outline = Array.isArray(flume.outline_plan_m) ? flume.outline_plan_m : [];
  const { nx, ny, cell_m: cell, x0_m: gx0, y0_m: gy0 } = dep;
  const vals = (dep.thickness_m ?? []).map((t) => (num(t) === null ? 0 : t));
  let xmin = gx0, xmax = gx0 + nx * cell, ymin = gy0, ymax = gy0 + ny * cell;
  for (const p of outline) { xmin = Math.min(xmin, p[0]); xmax = Math.max(xmax, p[0]); ymin = Math.min(ymin, p[1]); ymax = Math.max(ymax, p[1]); }
  const left = 58, right = 86, top = 30, bottom = 66;
  const w = width - left - right;
  const scale = w / (xmax - xmin);
  const h = (ymax - ymin) * scale;
  const height = top + h + bottom;
  const px = (x) => left + (x - xmin) * scale;
  const py = (y) => top + (ymax - y) * scale;   // +y (left, looking downslope) is up on the map
  let tmax = num(dep.max_thickness_m) ?? 0;
  for (const t of vals) if (t > tmax) tmax = t;
  if (!(tmax > 0)) tmax = 0.01;
  const useCm = tmax < 1;
  const unit = useCm ? 'cm' : 'm', k = useCm ? 100 : 1;

  const svg = el('svg', { class: 'plot map', viewBox: `0 0 ${width} ${height.toFixed(0)}`, role: 'img',
                          'aria-label': `Plan view of the deposit thickness, maximum ${(tmax * k).toFixed(1)} ${unit}` });
  svg.append(el('title', {}, 'Deposit thickness, plan view'));
  axes(svg, { x0: xmin, x1: xmax, y0: ymin, y1: ymax, px, py, left, top, w, h,
              xLabel: 'x downslope (m)', yLabel: 'y lateral (m)', grid: false });
  if (outline.length) svg.append(el('path', { class: 'flume-fill', d: ringPath(outline, px, py) }));

  // Raster: one pixel per cell, drawn on a canvas, embedded as a PNG.
  const canvas = document.createElement('canvas');
  canvas.width = Math.max(1, nx); canvas.height = Math.max(1, ny);
  const ctx = canvas.getContext('2d');
  const img = ctx.createImageData(canvas.width, canvas.height);
  let painted = 0;
  for (let j = 0; j < ny; j++) for (let i = 0; i < nx; i++) {
    const t = vals[j * nx + i];
    if (!(t > 0)) continue;
    const [r, g, b] = ramp(t / tmax);
    const o = ((ny - 1 - j) * nx + i) * 4;
    img.data[o] = r; img.data[o + 1] = g; img.data[o + 2] = b; img.data[o + 3] = 255;
    painted++;
  }
  ctx.putImageData(img, 0, 0);
  svg.append(el('image', { class: 'deposit-raster', x: px(gx0), y: py(gy0 + ny * cell), width: nx * cell * scale,
                           height: ny * cell * scale, preserveAspectRatio: 'none', href: canvas.toDataURL('image/png'),
                           'data-cells': painted }));

  if (outline.length) svg.append(el('path', { class: 'flume-outline', d: ringPath(outline, px, py) }, el('title', {}, 'flume outline')));
  if (num(flume.corner_x_m) !== null) {
    const X = px(flume.corner_x_m);
    svg.append(el('line', { class: 'foot-line', x1: X, x2: X, y1: py(ymax), y2: py(ymin) }));
    svg.append(el('text', { class: 'ref-label', x: X + 4, y: top - 6 }, 'slope foot'));
  }
  for (const ring of av.obstacles_plan_m ?? []) {
    if (ring.length) svg.append(el('path', { class: 'obstacle', d: ringPath(ring, px, py) }, el('title', {}, 'obstacle')));
  }
  const level = num(dep.threshold_m);
  if (level !== null && level > 0) {
    const d = contourPath(vals, nx, ny, gx0, gy0, cell, level, px, py);
    svg.append(el('path', { class: 'footprint', d }, el('title', {}, `footprint: thickness ≥ ${(level * k).toFixed(1)} ${unit}`)));
  }
  if (Array.isArray(dep.max_at_m)) {
    const X = px(dep.max_at_m[0]), Y = py(dep.max_at_m[1]);
    svg.append(el('path', { class: 'max-mark', d: `M${X - 5},${Y - 5}L${X + 5},${Y + 5}M${X - 5},${Y + 5}L${X + 5},${Y - 5}` },
                  el('title', {}, `maximum ${(tmax * k).toFixed(2)} ${unit}`)));
  }
  // Downslope arrow.
  svg.append(el('text', { class: 'ref-label', x: left, y: top - 6 }, 'downslope →'));

  // Colour bar with units.
  const cbx = left + w + 24, cbw = 14, cbh = Math.max(80, Math.min(h, 220));
  const defs = el('defs');
  const grad = el('linearGradient', { id: 'thick-ramp', x1: 0, y1: 1, x2: 0, y2: 0 });
  for (let s = 0; s <= 10; s++) { const [r, g, b] = ramp(s / 10); grad.append(el('stop', { offset: s / 10, 'stop-color': `rgb(${r},${g},${b})` })); }
  defs.append(grad); svg.prepend(defs);
  const cb = el('g', { class: 'colour-bar' });
  cb.append(el('rect', { x: cbx, y: top, width: cbw, height: cbh, fill: 'url(#thick-ramp)', stroke: '#444' }));
  const ct = niceTicks(0, tmax * k, 4);
  for (const v of ct.ticks) {
    if (v > tmax * k + 1e-9) continue;
    const Y = top + cbh - (v / (tmax * k)) * cbh;
    cb.append(el('line', { class: 'tick', x1: cbx + cbw, x2: cbx + cbw + 4, y1: Y, y2: Y }));
    cb.append(el('text', { class: 'tick-label', x: cbx + cbw + 6, y: Y + 4 }, fmtTick(v, ct.step)));
  }
  cb.append(el('text', { class: 'axis-label', 'text-anchor': 'middle',
                         transform: `translate(${cbx + cbw + 44},${top + cbh / 2}) rotate(-90)` }, `thickness (${unit})`));
  svg.append(cb);

  // Scale bar (bottom right of the map, inside the frame).
  const target = (xmax - xmin) / 5;
  const len = [0.1, 0.2, 0.25, 0.5, 1, 2, 5, 10].reduce((best, c) => (Math.abs(c - target) < Math.abs(best - target) ? c : best), 1);
  const sbx = left + w - len * scale - 10, sby = top + h - 12;
  const sb = el('g', { class: 'scale-bar' });
  sb.append(el('rect', { x: sbx - 4, y: sby - 16, width: len * scale + 8, height: 22, class: 'scale-bg' }));
  sb.append(el('path', { d: `M${sbx},${sby - 4}V${sby}H${sbx + len * scale}V${sby - 4}` }));
  sb.append(el('text', { x: sbx + (len * scale) / 2, y: sby - 5, 'text-anchor': 'middle' }, `${len} m`));
  svg.append(sb);

  // Legend for the contour and obstacles.
  const lg = el('g', { class: 'legend' });
  const ly = top + h + 58;
  lg.append(el('line', { class: 'footprint', x1: left, x2: left + 22, y1: ly - 4, y2: ly - 4 }));
  lg.append(el('text', { x: left + 28, y: ly }, `footprint (≥ ${level !== null ? (level * k).toFixed(1) : '?'} ${unit})`));
  if ((av.obstacles_plan_m ?? []).length) {
    const lx = left + Math.min(200, w * 0.6);
    lg.append(el('rect', { class: 'obstacle', x: lx, y: ly - 10, width: 12, height: 10 }));
    lg.append(el('text', { x: lx + 18, y: ly }, 'obstacle'));
  }
  svg.append(lg);

  // Hover read-out of the thickness under the pointer.
  const readout = el('text', { class: 'readout', x: left + w, y: top + h + 58, 'text-anchor': 'end' }, '');
  svg.append(readout);
  svg.addEventListener('pointermove', (ev) => {
    const m = svg.getScreenCTM(); if (!m) return;
    const p = new DOMPoint(ev.clientX, ev.clientY).matrixTransform(m.inverse());
    const x = xmin + (p.x - left) / scale, y = ymax - (p.y - top) / scale;
    const i = Math.floor((x - gx0) / cell), j = Math.floor((y - gy0) / cell);
    if (i >= 0 && j >= 0 && i < nx && j < ny) readout.textContent = `x ${x.toFixed(2)} m, y ${y.toFixed(2)} m: ${(vals[j * nx + i] * k).toFixed(2)} ${unit}`;
    else readout.textContent = '';
  });
  return svg;
}

// Side view along the path: the flume surface and the deposit on it (thickness exaggerated when thin).
export function sideView(av, { width = 760 } = {}) {
  const p = av.profile;
  const useX = Array.isArray(p.x_m) && p.x_m.length === p.surface_z_m.length;
  const xs = useX ? p.x_m : p.s_m;
  const n = Math.min(xs.length, p.surface_z_m.length);
  const pts = [];
  for (let i = 0; i < n; i++) {
    const x = num(xs[i]), z = num(p.surface_z_m[i]);
    if (x === null || z === null) continue;
    pts.push([x, z, num(p.thickness_m?.[i]) ?? 0]);
  }
  let x0 = Infinity, x1 = -Infinity, z0 = Infinity, z1 = -Infinity, tmax = 0;
  for (const [x, z, t] of pts) { x0 = Math.min(x0, x); x1 = Math.max(x1, x); z0 = Math.min(z0, z); z1 = Math.max(z1, z); tmax = Math.max(tmax, t); }
  if (!Number.isFinite(x0)) { x0 = 0; x1 = 1; z0 = 0; z1 = 1; }
  const span = Math.max(z1 - z0, 0.1 * (x1 - x0));
  const exag = [1, 2, 5, 10, 20, 50, 100].find((f) => tmax * f >= 0.06 * span) ?? 100;
  for (const [, z, t] of pts) z1 = Math.max(z1, z + t * exag);
  z1 = Math.max(z1, z0 + span) + span * 0.08;
  z0 -= span * 0.06;
  const left = 58, right = 16, top = 24, bottom = 64;
  const w = width - left - right;
  const scale = w / (x1 - x0);
  const h = Math.max(120, (z1 - z0) * scale);
  const zscale = h / (z1 - z0);
  const height = top + h + bottom;
  const px = (x) => left + (x - x0) * scale;
  const pz = (z) => top + h - (z - z0) * zscale;
  const title = `Side view of the final deposit${exag > 1 ? `, thickness exaggerated ×${exag}` : ''}`;
  const svg = el('svg', { class: 'plot side', viewBox: `0 0 ${width} ${height.toFixed(0)}`, role: 'img', 'aria-label': title });
  svg.append(el('title', {}, title));
  axes(svg, { x0, x1, y0: z0, y1: z1, px, py: pz, left, top, w, h,
              xLabel: useX ? 'x downslope (m)' : 'path s (m)', yLabel: 'height z (m)' });
  const ground = pts.map(([x, z], k) => `${k ? 'L' : 'M'}${px(x).toFixed(1)},${pz(z).toFixed(1)}`).join('');
  if (pts.length) {
    svg.append(el('path', { class: 'ground-fill', d: `${ground}L${px(pts[pts.length - 1][0]).toFixed(1)},${pz(z0)}L${px(pts[0][0]).toFixed(1)},${pz(z0)}Z` }));
    const top_ = pts.map(([x, z, t]) => [x, z + t * exag]);
    const dep = pts.map(([x, z], k) => `${k ? 'L' : 'M'}${px(x).toFixed(1)},${pz(z).toFixed(1)}`).join('') +
      top_.slice().reverse().map(([x, z]) => `L${px(x).toFixed(1)},${pz(z).toFixed(1)}`).join('') + 'Z';
    svg.append(el('defs', {}, el('clipPath', { id: 'side-clip' }, el('rect', { x: left, y: top, width: w, height: h }))));
    svg.append(el('path', { class: 'deposit-fill', d: dep, 'clip-path': 'url(#side-clip)' }, el('title', {}, 'deposit')));
    svg.append(el('path', { class: 'ground-line', d: ground }, el('title', {}, 'flume surface')));
  }
  // Obstacle position (first obstacle's upslope face), converted from s to x along the profile.
  const so = num(av.obstacle_s_m);
  if (so !== null && Array.isArray(p.s_m)) {
    let xo = so;
    if (useX) {
      for (let i = 1; i < n; i++) if (p.s_m[i] >= so && p.s_m[i - 1] <= so) {
        const f = (so - p.s_m[i - 1]) / ((p.s_m[i] - p.s_m[i - 1]) || 1);
        xo = p.x_m[i - 1] + f * (p.x_m[i] - p.x_m[i - 1]); break;
      }
    }
    svg.append(el('line', { class: 'obstacle-line', x1: px(xo), x2: px(xo), y1: top, y2: top + h }));
    svg.append(el('text', { class: 'ref-label', x: px(xo) + 4, y: top + 12 }, 'obstacle'));
  }
  const lg = el('g', { class: 'legend' });
  const ly = top + h + 58;
  lg.append(el('rect', { class: 'deposit-fill', x: left, y: ly - 10, width: 16, height: 10 }));
  lg.append(el('text', { x: left + 22, y: ly }, `deposit${exag > 1 ? ` (thickness ×${exag})` : ''}`));
  const lx = left + Math.min(190, w * 0.55);
  lg.append(el('line', { class: 'ground-line', x1: lx, x2: lx + 22, y1: ly - 4, y2: ly - 4 }));
  lg.append(el('text', { x: lx + 28, y: ly }, 'flume surface'));
  svg.append(lg);
  return svg;
}
