// The page's shared pieces: DOM and HTTP helpers, number formats, the page state, and the names this
// browser gives to runs. Imported by app.js (form, job list, polling) and results.js (a run's results).

export const $ = (sel, root = document) => root.querySelector(sel);

// ---------------------------------------------------------------------------------------------- helpers
export function h(tag, attrs = {}, children = []) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (v === undefined || v === null || v === false) continue;
    if (k === 'text') e.textContent = v;
    else if (k.startsWith('on')) e.addEventListener(k.slice(2), v);
    else e.setAttribute(k, v === true ? '' : String(v));
  }
  for (const c of [].concat(children)) if (c !== null && c !== undefined && c !== false) e.append(c);
  return e;
}

// The access token of a service started with one (SNOWSPH_TOKEN or --token-file): the service asks for it on
// every change (POST, DELETE). Kept for this tab only (sessionStorage: gone when the tab closes), and sent
// only to this page's own origin, since every request here is same-origin.
const TOKEN_KEY = 'snowsph.token';
export function accessToken() { try { return sessionStorage.getItem(TOKEN_KEY) ?? ''; } catch { return ''; } }
export function setAccessToken(t) {
  try { if (t) sessionStorage.setItem(TOKEN_KEY, t); else sessionStorage.removeItem(TOKEN_KEY); } catch { /* private mode */ }
}

export async function api(path, opts = {}) {
  const headers = { Accept: 'application/json', ...(opts.body ? { 'Content-Type': 'application/json' } : {}) };
  const token = accessToken();
  if (token) headers.Authorization = `Bearer ${token}`;
  const res = await fetch(path, { ...opts, headers });
  let body = null;
  const text = await res.text();
  if (text) { try { body = JSON.parse(text); } catch { body = { detail: text }; } }
  return { ok: res.ok, status: res.status, body, headers: res.headers };
}

export const isNum = (v) => typeof v === 'number' && Number.isFinite(v);
export function fmt(v, digits = 3) {
  if (v === null || v === undefined) return '—';
  if (typeof v === 'boolean') return v ? 'yes' : 'no';
  if (!isNum(v)) return String(v);
  if (v !== 0 && (Math.abs(v) >= 1e6 || Math.abs(v) < 1e-3)) return v.toExponential(2);
  if (Number.isInteger(v)) return v.toLocaleString('en');
  return Number(v.toPrecision(digits + 1)).toLocaleString('en', { maximumFractionDigits: 6 });
}
export function fmtDuration(s) {
  if (!isNum(s)) return '—';
  if (s < 60) return `${s.toFixed(s < 10 ? 1 : 0)} s`;
  if (s < 3600) return `${Math.floor(s / 60)} min ${Math.round(s % 60)} s`;
  return `${Math.floor(s / 3600)} h ${Math.round((s % 3600) / 60)} min`;
}
export function fmtRate(v) {
  if (!isNum(v)) return '—';
  if (v >= 1e6) return `${(v / 1e6).toFixed(2)} M`;
  if (v >= 1e3) return `${(v / 1e3).toFixed(1)} k`;
  return v.toFixed(0);
}
export const shortId = (id) => String(id).slice(0, 8);
export const ACTIVE = new Set(['accepted', 'running']);

// -------------------------------------------------------------------------------------------------- state
export const state = {
  process: null,
  cases: [],               // [{key, label, group, description, preview, paper, kato}]
  jobs: new Map(),         // jobID -> status info
  order: [],               // jobIDs, newest first
  selected: null,
  compare: new Set(),
  results: new Map(),      // jobID -> {ok, body} (fetched once a job is finished)
  pendingResults: new Map(),
  renderedKey: '',
  online: null,
};

// ------------------------------------------------------------------------------------------- run names
// Runs are named by the status info's scene (or preset); for older jobs, by what this browser submitted.
const NAMES_KEY = 'snowsph.jobNames';
export const names = (() => { try { return JSON.parse(localStorage.getItem(NAMES_KEY) ?? '{}'); } catch { return {}; } })();
export function rememberName(id, name) {
  if (!id || !name || names[id] === name) return;
  names[id] = name;
  const keys = Object.keys(names);
  if (keys.length > 500) delete names[keys[0]];
  try { localStorage.setItem(NAMES_KEY, JSON.stringify(names)); } catch { /* private mode */ }
}
export function jobName(j) {
  return j.scene ?? j.preset ?? names[j.jobID] ?? 'run';
}
export function bodyName(body) {
  if (typeof body?.preset === 'string') return body.preset + (body.resolution?.dx ? ` dx ${body.resolution.dx}` : '');
  return body?.name ?? 'scenario';
}

export function progressText(j) {
  const parts = [];
  if (isNum(j.sim_time_s) || isNum(j.end_time_s)) parts.push(`${fmt(j.sim_time_s ?? 0)} / ${fmt(j.end_time_s)} s simulated`);
  if (j.status === 'running' && j.eta_s !== undefined) parts.push(`ETA ${j.eta_s === null ? 'unknown' : fmtDuration(j.eta_s)}`);
  if (isNum(j.particle_steps_per_second) && j.particle_steps_per_second > 0) parts.push(`${fmtRate(j.particle_steps_per_second)} particle-steps/s`);
  if (!ACTIVE.has(j.status) && isNum(j.wall_s)) parts.push(`wall ${fmtDuration(j.wall_s)}`);
  return parts.join(' · ');
}
