// snowsph web page: submit runs, watch them, read their results. Talks only to the service that served it.
import { linePlot, depositMap, sideView, SERIES_COLOURS } from './plots.js';

const POLL_MS = 1000;
const $ = (sel, root = document) => root.querySelector(sel);

// ---------------------------------------------------------------------------------------------- helpers
function h(tag, attrs = {}, children = []) {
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

async function api(path, opts = {}) {
  const res = await fetch(path, { headers: { Accept: 'application/json', ...(opts.body ? { 'Content-Type': 'application/json' } : {}) }, ...opts });
  let body = null;
  const text = await res.text();
  if (text) { try { body = JSON.parse(text); } catch { body = { detail: text }; } }
  return { ok: res.ok, status: res.status, body, headers: res.headers };
}

const isNum = (v) => typeof v === 'number' && Number.isFinite(v);
function fmt(v, digits = 3) {
  if (v === null || v === undefined) return '—';
  if (typeof v === 'boolean') return v ? 'yes' : 'no';
  if (!isNum(v)) return String(v);
  if (v !== 0 && (Math.abs(v) >= 1e6 || Math.abs(v) < 1e-3)) return v.toExponential(2);
  if (Number.isInteger(v)) return v.toLocaleString('en');
  return Number(v.toPrecision(digits + 1)).toLocaleString('en', { maximumFractionDigits: 6 });
}
function fmtDuration(s) {
  if (!isNum(s)) return '—';
  if (s < 60) return `${s.toFixed(s < 10 ? 1 : 0)} s`;
  if (s < 3600) return `${Math.floor(s / 60)} min ${Math.round(s % 60)} s`;
  return `${Math.floor(s / 3600)} h ${Math.round((s % 3600) / 60)} min`;
}
function fmtRate(v) {
  if (!isNum(v)) return '—';
  if (v >= 1e6) return `${(v / 1e6).toFixed(2)} M`;
  if (v >= 1e3) return `${(v / 1e3).toFixed(1)} k`;
  return v.toFixed(0);
}
const shortId = (id) => String(id).slice(0, 8);
const ACTIVE = new Set(['accepted', 'running']);

// -------------------------------------------------------------------------------------------------- state
const state = {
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

function readHash() {
  const p = new URLSearchParams(location.hash.replace(/^#/, ''));
  state.selected = p.get('job') || null;
  state.compare = new Set((p.get('compare') || '').split(',').filter(Boolean));
}
function writeHash() {
  const p = new URLSearchParams();
  if (state.selected) p.set('job', state.selected);
  if (state.compare.size) p.set('compare', [...state.compare].join(','));
  const s = p.toString().replace(/%2C/g, ',');
  if (location.hash.replace(/^#/, '') !== s) history.replaceState(null, '', s ? `#${s}` : location.pathname);
}
function selectJob(id, { focus = false } = {}) {
  state.selected = id;
  writeHash();
  refreshJobList();
  renderResults();
  if (focus) $('#results').focus();
}

// ------------------------------------------------------------------------------------------ submit form
// The form shows these inputs of the process description (the description lists every scene parameter; the
// rest can be set in the JSON editor). Labels here, units/range/default from the service.
const PARAM_ORDER = ['/end_time', '/fluid/rho0', '/material/cohesion', '/material/tan_phi',
                     '/material/papanastasiou_m', '/material/plastic_viscosity'];
const PARAM_LABELS = {
  '/end_time': 'End time', '/fluid/rho0': 'Snow density ρ₀', '/material/cohesion': 'Cohesion c',
  '/material/tan_phi': 'tan φ (friction)', '/material/papanastasiou_m': 'Papanastasiou m',
  '/material/plastic_viscosity': 'Plastic viscosity μB',
};
const KATO_LABELS = { 'kato-a': 'Kato A — no obstacle', 'kato-b': 'Kato B — stake rows, 2 cm',
                      'kato-c': 'Kato C — stake rows, 4 cm', 'kato-d': 'Kato D — notched obstacle' };
const prettyUnit = (u) => String(u ?? '').replace(/\^3/g, '³').replace(/\^2/g, '²').replace(/^Pa s$/, 'Pa·s').replace(/ s\^-1$/, '/s');
const RES_DX = { preview: 0.02, paper: 0.01 };

function buildCases(presets) {
  const byId = new Map(presets.map((p) => [p.id, p]));
  const cases = new Map();
  for (const p of presets) {
    const base = p.id.replace(/-preview$/, '');
    const kato = /^kato-/.test(base);
    if (!cases.has(base)) cases.set(base, { key: base, kato, preview: null, paper: null });
    const c = cases.get(base);
    if (p.id.endsWith('-preview')) c.preview = p.id; else c.paper = p.id;
    const main = byId.get(base) ?? p;
    c.label = KATO_LABELS[base] ?? (main.title && main.title !== base ? `${base} — ${main.title}` : base);
    c.description = main.description || '';
    c.group = kato ? 'Kato et al. flume experiments' : 'Other scenes';
  }
  return [...cases.values()].sort((a, b) => (a.kato === b.kato ? a.key.localeCompare(b.key) : a.kato ? -1 : 1));
}

function renderPresets() {
  const sel = $('#preset');
  sel.replaceChildren();
  const groups = new Map();
  for (const c of state.cases) {
    if (!groups.has(c.group)) groups.set(c.group, h('optgroup', { label: c.group }));
    groups.get(c.group).append(h('option', { value: c.key, text: c.label }));
  }
  for (const g of groups.values()) sel.append(g);
  const want = state.cases.find((c) => c.key === 'kato-a') ?? state.cases[0];
  if (want) sel.value = want.key;
  onCaseChange();
}

function currentCase() { return state.cases.find((c) => c.key === $('#preset').value); }

function onCaseChange() {
  const c = currentCase();
  const resField = $('#resolution-field');
  const hasInput = !!state.process?.inputs?.['/resolution/dx'];
  const showRes = !!c && (c.kato || (c.preview && c.paper));
  resField.hidden = !showRes;
  if (showRes) {
    for (const r of resField.querySelectorAll('input[name=resolution]')) {
      const variant = r.value === 'preview' ? c.preview : c.paper;
      r.disabled = !variant && !hasInput;
    }
    const checked = resField.querySelector('input[name=resolution]:checked');
    if (checked?.disabled) resField.querySelector('input[name=resolution]:not(:disabled)')?.click();
    $('#resolution-hint').textContent = 'Paper resolution has 8× the snow particles and runs far longer.';
  }
  const chosen = state.process?.presets?.find((q) => q.id === resolvePreset().preset);
  $('#preset-desc').textContent = chosen?.description || c?.description || '';
  showPresetValues();
}

// Which preset id (and dx override, if the chosen variant has no preset of its own) the form means.
function resolvePreset() {
  const c = currentCase();
  if (!c) return { preset: null, dx: undefined };
  if ($('#resolution-field').hidden) return { preset: c.paper ?? c.preview, dx: undefined };
  const res = document.querySelector('input[name=resolution]:checked')?.value ?? 'preview';
  const own = res === 'preview' ? c.preview : c.paper;
  if (own) return { preset: own, dx: undefined };
  return { preset: c.paper ?? c.preview, dx: RES_DX[res] };
}

// The preset's own scene (GET /processes/avalanche/presets/{id}, or a link the preset entry carries): its values
// become the fields' placeholders and the JSON editor can start from it.
function presetScenarioHref(id) {
  if (!id) return null;
  const p = state.process?.presets?.find((q) => q.id === id);
  if (typeof p?.href === 'string') return p.href;
  const l = (p?.links ?? []).find((x) => x.rel === 'scenario' || x.rel === 'describedby');
  return l?.href ?? `/processes/avalanche/presets/${encodeURIComponent(id)}`;
}
const scenarioCache = new Map();
function presetScenario(id) {
  if (!scenarioCache.has(id)) {
    scenarioCache.set(id, api(presetScenarioHref(id)).then((r) => (r.ok && r.body && typeof r.body === 'object' ? r.body : null))
      .catch(() => null));
  }
  return scenarioCache.get(id);
}
function getPointer(obj, ptr) {
  return ptr.split('/').slice(1).reduce((o, k) => (o && typeof o === 'object' ? o[k.replace(/~1/g, '/').replace(/~0/g, '~')] : undefined), obj);
}
async function showPresetValues() {
  const { preset } = resolvePreset();
  const sc = preset ? await presetScenario(preset) : null;
  if (resolvePreset().preset !== preset) return;   // the choice changed meanwhile
  const p = state.process?.presets?.find((q) => q.id === preset);
  for (const c of document.querySelectorAll('#param-fields input[data-pointer]')) {
    let v = sc ? getPointer(sc, c.dataset.pointer) : undefined;
    if (v === undefined && c.dataset.pointer === '/end_time' && isNum(p?.end_time_s) && p.end_time_s > 0) v = p.end_time_s;
    if (v === undefined && sc) v = state.process?.inputs?.[c.dataset.pointer]?.schema?.default;   // the solver's default applies
    c.placeholder = v === undefined || typeof v === 'object' ? "case's value" : String(v);
  }
  $('#json-load').hidden = !sc;
}

// 1000000 -> 10⁶, 0.001 -> 0.001: keeps the range hints on one line.
function compact(v) {
  if (!isNum(v)) return String(v);
  const e = Math.log10(Math.abs(v));
  if (v !== 0 && Math.abs(v) >= 1e4 && Number.isInteger(e)) return '10' + String(e).split('').map((d) => '⁰¹²³⁴⁵⁶⁷⁸⁹'[d]).join('');
  return String(v);
}

function renderParamFields() {
  const box = $('#param-fields');
  box.replaceChildren();
  const inputs = state.process?.inputs ?? {};
  const ptrs = PARAM_ORDER.filter((p) => inputs[p]);
  for (const ptr of ptrs) {
    const d = inputs[ptr] ?? {};
    const sc = d.schema ?? {};
    const id = 'in-' + ptr.replace(/[^a-z0-9]+/gi, '-').replace(/^-|-$/g, '');
    const unit = d['x-unit'] && d['x-unit'] !== '-' ? prettyUnit(d['x-unit']) : '';
    const range = [];
    const lo = sc.minimum ?? sc.exclusiveMinimum, hi = sc.maximum ?? sc.exclusiveMaximum;
    if (lo !== undefined || hi !== undefined) {
      const lb = sc.exclusiveMinimum !== undefined ? '>' : '', rb = sc.exclusiveMaximum !== undefined ? '<' : '';
      range.push(lo !== undefined && hi !== undefined ? `${lb}${compact(lo)} … ${rb}${compact(hi)}`
                 : lo !== undefined ? `${sc.exclusiveMinimum !== undefined ? '>' : '≥'} ${compact(lo)}` : `≤ ${compact(hi)}`);
    }
    if (sc.default !== undefined) range.push(`default ${compact(sc.default)}`);
    let control;
    if (Array.isArray(sc.enum)) {
      control = h('select', { id, name: ptr }, [h('option', { value: '', text: `(case's own${sc.default !== undefined ? `, default ${sc.default}` : ''})` }),
        ...sc.enum.map((v) => h('option', { value: String(v), text: String(v) }))]);
    } else if (sc.type === 'boolean') {
      control = h('select', { id, name: ptr }, [h('option', { value: '', text: "(case's own)" }),
        h('option', { value: 'true', text: 'yes' }), h('option', { value: 'false', text: 'no' })]);
    } else {
      const numeric = sc.type === 'number' || sc.type === 'integer';
      control = h('input', { id, name: ptr, type: numeric ? 'number' : 'text', inputmode: numeric ? 'decimal' : undefined,
                             step: numeric ? (sc.type === 'integer' ? '1' : 'any') : undefined,
                             min: lo, max: hi, placeholder: "case's value",
                             autocomplete: 'off' });
    }
    control.dataset.pointer = ptr;
    control.dataset.type = sc.type ?? 'string';
    control.setAttribute('aria-describedby', `${id}-hint ${id}-err`);
    const title = PARAM_LABELS[ptr] ?? d.title ?? ptr;
    box.append(h('div', { class: 'field param', 'data-field': ptr }, [
      h('label', { for: id }, [title, unit ? h('span', { class: 'unit', text: ` (${unit})` }) : null]),
      control,
      h('p', { id: `${id}-hint`, class: 'hint', title: `${ptr}${d.description ? ': ' + d.description : ''}`, text: range.join(' · ') || ' ' }),
      h('p', { id: `${id}-err`, class: 'error', 'data-error-for': ptr, hidden: true }),
    ]));
  }
}

function setPointer(obj, ptr, value) {
  const parts = ptr.split('/').slice(1).map((s) => s.replace(/~1/g, '/').replace(/~0/g, '~'));
  let o = obj;
  parts.forEach((k, i) => {
    if (i === parts.length - 1) o[k] = value;
    else { if (typeof o[k] !== 'object' || o[k] === null) o[k] = {}; o = o[k]; }
  });
}

// Returns {body, clientErrors}.
function buildBody() {
  const { preset, dx } = resolvePreset();
  const body = { preset };
  const errs = [];
  if (dx !== undefined) setPointer(body, '/resolution/dx', dx);
  for (const c of document.querySelectorAll('#param-fields [data-pointer]')) {
    const ptr = c.dataset.pointer, type = c.dataset.type;
    if (c.validity?.badInput) { errs.push({ pointer: ptr, message: 'not a number' }); continue; }
    const raw = c.value.trim();
    if (raw === '') continue;
    let v = raw;
    if (type === 'number' || type === 'integer') v = Number(raw);
    else if (type === 'boolean') v = raw === 'true';
    setPointer(body, ptr, v);
  }
  return { body, clientErrors: errs };
}

function clearErrors() {
  for (const e of document.querySelectorAll('[data-error-for]')) { e.hidden = true; e.textContent = ''; }
  for (const c of document.querySelectorAll('[aria-invalid]')) c.removeAttribute('aria-invalid');
  const box = $('#form-errors'); box.hidden = true; box.replaceChildren();
  $('#json-err').hidden = true;
}

// Map a JSON pointer from a problem to a form field: the exact field, else the longest field pointer that is
// a prefix of it, else none (general box).
function fieldForPointer(ptr) {
  if (typeof ptr !== 'string') return null;
  const p = ptr.replace(/^#/, '').replace(/^\/(body|inputs)(?=\/)/, '');
  const targets = [...document.querySelectorAll('[data-error-for]')].map((e) => e.dataset.errorFor);
  if (targets.includes(p)) return p;
  let best = null;
  for (const t of targets) if (p.startsWith(t + '/') && (!best || t.length > best.length)) best = t;
  if (!best && p === '/resolution') best = '/resolution/dx';
  return best;
}

function showProblem(problem, status) {
  const errors = Array.isArray(problem?.errors) ? problem.errors : [];
  const general = [];
  let first = null;
  for (const e of errors) {
    const f = fieldForPointer(e.pointer);
    const target = f && document.querySelector(`[data-error-for="${CSS.escape(f)}"]`);
    if (target && !target.closest('[hidden]:not([data-error-for])')) {
      target.hidden = false;
      target.textContent = (target.textContent ? target.textContent + '; ' : '') + (e.message ?? 'invalid') +
        (e.value !== undefined && f === e.pointer ? ` (got ${e.value})` : '') + (f !== e.pointer ? ` [${e.pointer}]` : '');
      const ctrl = f === '/preset' ? $('#preset') : f === '/resolution/dx' ? $('#resolution-field input:checked')
                 : document.querySelector(`[data-pointer="${CSS.escape(f)}"]:not(select#preset)`);
      if (ctrl) { ctrl.setAttribute('aria-invalid', 'true'); first ??= ctrl; }
    } else general.push(e);
  }
  const box = $('#form-errors');
  if (general.length || !errors.length) {
    box.hidden = false;
    box.append(h('p', { class: 'problem-title', text: `${problem?.title ?? 'Request failed'}${status ? ` (HTTP ${status})` : ''}` }));
    if (problem?.detail) box.append(h('p', { text: problem.detail }));
    if (general.length) box.append(h('ul', {}, general.map((e) => h('li', {}, [h('code', { text: e.pointer ?? '' }), ` ${e.message ?? ''}${e.value !== undefined ? ` (got ${e.value})` : ''}`]))));
  }
  (first ?? (box.hidden ? null : box)).focus?.();
}

async function submit(body) {
  clearErrors();
  const btns = [$('#submit-btn'), $('#json-submit')];
  btns.forEach((b) => (b.disabled = true));
  $('#submit-status').textContent = 'Submitting…';
  try {
    const r = await api('/jobs', { method: 'POST', body: JSON.stringify(body) });
    if (r.status === 201 || r.ok) {
      const id = r.body?.jobID ?? (r.headers.get('Location') ?? '').split('/').pop();
      rememberName(id, bodyName(body));
      $('#submit-status').textContent = `Started run ${shortId(id)}.`;
      if (r.body?.jobID) upsertJob(r.body);
      selectJob(id);
      // Two columns: bring the results panel (the new run's progress) back into view.
      if (matchMedia('(min-width: 901px)').matches && $('#results').getBoundingClientRect().top < 0) window.scrollTo({ top: 0 });
      poll(true);
    } else {
      $('#submit-status').textContent = r.status === 422 ? 'The service rejected some values: see the messages.' : 'The run was not started.';
      showProblem(r.body, r.status);
    }
  } catch (e) {
    $('#submit-status').textContent = '';
    showProblem({ title: 'Could not reach the service', detail: String(e) });
  } finally {
    btns.forEach((b) => (b.disabled = false));
  }
}

function onFormSubmit(ev) {
  ev.preventDefault();
  const { body, clientErrors } = buildBody();
  if (clientErrors.length) { clearErrors(); showProblem({ title: 'Please correct the marked values', errors: clientErrors }); return; }
  submit(body);
}

function fillJson() {
  $('#json-text').value = JSON.stringify(buildBody().body, null, 2);
  $('#json-err').hidden = true;
  $('#json-text').removeAttribute('aria-invalid');
}

// The whole scene of the chosen preset with the form's values applied: edit anything, then "Submit JSON".
async function loadPresetScenario() {
  const sc = await presetScenario(resolvePreset().preset);
  if (!sc) { const e = $('#json-err'); e.hidden = false; e.textContent = 'The service did not send this preset’s scene.'; return; }
  const full = structuredClone(sc);
  const { body } = buildBody();
  const merge = (dst, src) => { for (const [k, v] of Object.entries(src)) {
    if (v && typeof v === 'object' && !Array.isArray(v)) { if (typeof dst[k] !== 'object' || dst[k] === null) dst[k] = {}; merge(dst[k], v); } else dst[k] = v; } };
  delete body.preset;
  merge(full, body);
  $('#json-text').value = JSON.stringify(full, null, 2);
  $('#json-err').hidden = true;
}

function submitJson() {
  clearErrors();
  let body;
  try { body = JSON.parse($('#json-text').value); } catch (e) {
    const err = $('#json-err'); err.hidden = false; err.textContent = `Not valid JSON: ${e.message}`;
    $('#json-text').setAttribute('aria-invalid', 'true'); $('#json-text').focus();
    return;
  }
  submit(body);
}

// ---------------------------------------------------------------------------------------------- job list
// Runs are named by the status info's scene (or preset); for older jobs, by what this browser submitted.
const NAMES_KEY = 'snowsph.jobNames';
const names = (() => { try { return JSON.parse(localStorage.getItem(NAMES_KEY) ?? '{}'); } catch { return {}; } })();
function rememberName(id, name) {
  if (!id || !name || names[id] === name) return;
  names[id] = name;
  const keys = Object.keys(names);
  if (keys.length > 500) delete names[keys[0]];
  try { localStorage.setItem(NAMES_KEY, JSON.stringify(names)); } catch { /* private mode */ }
}
function jobName(j) {
  return j.scene ?? j.preset ?? names[j.jobID] ?? 'run';
}
function bodyName(body) {
  if (typeof body?.preset === 'string') return body.preset + (body.resolution?.dx ? ` dx ${body.resolution.dx}` : '');
  return body?.name ?? 'scenario';
}

function progressText(j) {
  const parts = [];
  if (isNum(j.sim_time_s) || isNum(j.end_time_s)) parts.push(`${fmt(j.sim_time_s ?? 0)} / ${fmt(j.end_time_s)} s simulated`);
  if (j.status === 'running' && j.eta_s !== undefined) parts.push(`ETA ${j.eta_s === null ? 'unknown' : fmtDuration(j.eta_s)}`);
  if (isNum(j.particle_steps_per_second) && j.particle_steps_per_second > 0) parts.push(`${fmtRate(j.particle_steps_per_second)} particle-steps/s`);
  if (!ACTIVE.has(j.status) && isNum(j.wall_s)) parts.push(`wall ${fmtDuration(j.wall_s)}`);
  return parts.join(' · ');
}

function upsertJob(j) {
  if (!j?.jobID) return;
  if (!state.jobs.has(j.jobID)) state.order.unshift(j.jobID);
  state.jobs.set(j.jobID, j);
}

function jobItem(id) {
  const li = h('li', { class: 'job', 'data-job': id });
  const sel = h('button', { type: 'button', class: 'job-select', onclick: () => selectJob(id, { focus: true }) });
  const badge = h('span', { class: 'badge' });
  const prog = h('progress', { max: 100, value: 0, 'aria-label': `Progress of run ${shortId(id)}` });
  const pct = h('span', { class: 'pct' });
  const meta = h('p', { class: 'job-meta' });
  const msg = h('p', { class: 'job-msg' });
  const cmp = h('input', { type: 'checkbox', class: 'compare', id: `cmp-${id}`,
                           onchange: (e) => { if (e.target.checked) state.compare.add(id); else state.compare.delete(id); writeHash(); renderResults(); } });
  const cancel = h('button', { type: 'button', class: 'cancel', onclick: () => cancelJob(id) }, 'Cancel');
  li.append(h('div', { class: 'job-head' }, [sel, badge]),
            h('div', { class: 'job-progress' }, [prog, pct]), meta, msg,
            h('div', { class: 'job-actions' }, [h('label', { for: `cmp-${id}`, class: 'check' }, [cmp, ' compare']), cancel]));
  return li;
}

function refreshJobList() {
  const list = $('#job-list');
  const existing = new Map([...list.children].map((li) => [li.dataset.job, li]));
  let prev = null;
  for (const id of state.order) {
    const j = state.jobs.get(id);
    if (!j) continue;
    let li = existing.get(id);
    if (!li) li = jobItem(id);
    existing.delete(id);
    // Keep DOM order without moving the focused element needlessly.
    const want = prev ? prev.nextSibling : list.firstChild;
    if (want !== li) list.insertBefore(li, want);
    prev = li;
    li.dataset.status = j.status;
    li.classList.toggle('selected', id === state.selected);
    const sel = li.querySelector('.job-select');
    sel.textContent = `${jobName(j)} · ${shortId(id)}`;
    sel.setAttribute('aria-pressed', String(id === state.selected));
    const created = j.created ? new Date(j.created) : null;
    sel.title = `Show run ${id}${created ? `, created ${created.toLocaleString()}` : ''}`;
    li.querySelector('.badge').textContent = j.status;
    li.querySelector('.badge').className = `badge st-${j.status}`;
    const prog = li.querySelector('progress');
    const p = isNum(j.progress) ? Math.max(0, Math.min(100, j.progress)) : 0;
    prog.value = p;
    prog.setAttribute('aria-valuetext', `${p.toFixed(0)} percent, ${j.status}`);
    li.querySelector('.pct').textContent = `${p.toFixed(0)} %`;
    li.querySelector('.job-meta').textContent = progressText(j);
    const msg = j.message && j.message !== j.status ? j.message : '';
    li.querySelector('.job-msg').textContent = msg;
    li.querySelector('.job-msg').title = msg;
    li.querySelector('.job-msg').hidden = !msg;
    const cmp = li.querySelector('.compare');
    cmp.checked = state.compare.has(id);
    cmp.disabled = j.status !== 'successful';
    li.querySelector('.cancel').hidden = !ACTIVE.has(j.status);
  }
  for (const li of existing.values()) li.remove();
  $('#jobs-empty').hidden = state.order.length > 0;
}

async function cancelJob(id) {
  const li = document.querySelector(`li[data-job="${CSS.escape(id)}"]`);
  const btn = li?.querySelector('.cancel');
  if (btn) { btn.disabled = true; btn.textContent = 'Cancelling…'; }
  try {
    // DELETE on a finished job removes it and its results: only send it while the job is still active.
    const now = await api(`/jobs/${encodeURIComponent(id)}`);
    if (now.ok && !ACTIVE.has(now.body?.status)) { upsertJob(now.body); return; }
    const r = await api(`/jobs/${encodeURIComponent(id)}`, { method: 'DELETE' });
    if (r.ok && r.body?.jobID) upsertJob(r.body);
    else if (!r.ok) alert(`Could not cancel: ${r.body?.detail ?? r.body?.title ?? r.status}`);
  } finally {
    if (btn) { btn.disabled = false; btn.textContent = 'Cancel'; }
    poll(true);
  }
}

// ----------------------------------------------------------------------------------------------- polling
let pollTimer = null, polling = false;
async function poll(now = false) {
  if (now) { clearTimeout(pollTimer); }
  if (polling) { if (now) pollAgain = true; return; }
  polling = true;
  try {
    const r = await api('/jobs?limit=100');
    if (!r.ok) throw new Error(`HTTP ${r.status}`);
    const seen = new Set();
    const jobs = (r.body?.jobs ?? []).slice().sort((a, b) => String(b.created ?? '').localeCompare(String(a.created ?? '')));
    for (const j of jobs) { seen.add(j.jobID); state.jobs.set(j.jobID, j); }
    state.order = jobs.map((j) => j.jobID);
    // Keep a selected job that falls outside the page of the list.
    if (state.selected && !seen.has(state.selected)) {
      const s = await api(`/jobs/${encodeURIComponent(state.selected)}`);
      if (s.ok && s.body?.jobID) { state.jobs.set(s.body.jobID, s.body); state.order.push(s.body.jobID); }
      else if (s.status === 404) state.jobs.delete(state.selected);
    }
    setOnline(true, r.body?.numberMatched);
    refreshJobList();
    renderResults();
  } catch (e) {
    setOnline(false);
  } finally {
    polling = false;
    const again = pollAgain; pollAgain = false;
    clearTimeout(pollTimer);
    pollTimer = setTimeout(poll, again ? 0 : POLL_MS);
  }
}
let pollAgain = false;

function setOnline(ok, n) {
  const s = $('#service-status');
  s.dataset.online = String(ok);
  s.textContent = ok ? `Connected · ${n ?? state.order.length} run${(n ?? state.order.length) === 1 ? '' : 's'}` : 'The service is not answering — retrying every second…';
}

// ------------------------------------------------------------------------------------------------ results
async function getResults(id) {
  if (state.results.has(id)) return state.results.get(id);
  if (!state.pendingResults.has(id)) {
    state.pendingResults.set(id, api(`/jobs/${encodeURIComponent(id)}/results`).then((r) => {
      const v = { ok: r.ok, status: r.status, body: r.body };
      if (r.ok || r.status === 409) state.results.set(id, v);
      return v;
    }, (e) => ({ ok: false, status: 0, body: { title: 'Could not reach the service', detail: String(e) } }))
      .finally(() => state.pendingResults.delete(id)));
  }
  return state.pendingResults.get(id);
}

function table(rows, caption) {
  return h('table', { class: 'kv' }, [
    caption ? h('caption', { text: caption }) : null,
    h('tbody', {}, rows.filter(Boolean).map(([k, v, unit, key]) =>
      h('tr', key ? { 'data-key': key } : {}, [h('th', { scope: 'row', text: k }), h('td', {}, [String(v), unit && v !== '—' ? h('span', { class: 'unit', text: ` ${unit}` }) : null])]))),
  ]);
}

function findErrorEstimate(res) {
  const av = res.avalanche ?? {};
  for (const o of [av, res, res.metrics ?? {}]) {
    for (const [k, v] of Object.entries(o)) if (/error_estimate|uncertainty/i.test(k) && v !== null && v !== undefined) return [k, v];
  }
  return null;
}

// summary.json "error_estimate" (scene key error_estimate: the run repeated at 2 dx and 4 dx), shown beside
// the run-out: the coarse run-outs, their difference, and the Richardson estimate with the observed order.
function errorEstimateRows(e) {
  if (!e || typeof e !== 'object' || !Array.isArray(e.levels) || e.levels.length === 0) return [];
  const num = (v) => (isNum(v) ? fmt(v) : '—');
  const sign = (v) => (isNum(v) ? (v >= 0 ? '+' : '') + fmt(v) : '—');
  return [
    ['… at 2·dx / 4·dx', `${num(e.runout_2dx_m)} / ${num(e.runout_4dx_m)} (dx − 2·dx: ${sign(e.runout_difference_m)})`, 'm', 'error_estimate_runout'],
    ['… resolution-converged (Richardson)', isNum(e.richardson_runout_m)
      ? `${fmt(e.richardson_runout_m)} (observed order p = ${fmt(e.observed_order)})`
      : `not estimated${e.order_note ? ': ' + e.order_note : ''}`, isNum(e.richardson_runout_m) ? 'm' : '', 'error_estimate_richardson'],
    ['… cost of the estimate', `${fmtDuration(e.extra_wall_seconds)}${isNum(e.extra_cost_fraction) ? ` (+${fmt(e.extra_cost_fraction * 100)} %)` : ''}`, '', 'error_estimate_cost'],
  ];
}

function summaryTables(res) {
  const av = res.avalanche;
  const out = [];
  if (av) {
    const d = av.deposit ?? {}, m = av.mass ?? {};
    out.push(table([
      ['Run-out (front s, 99th pct)', fmt(av.runout_m), 'm', 'runout_m'],
      ...errorEstimateRows(res.error_estimate),
      ['Run-out beyond the slope foot', fmt(av.runout_from_foot_m), 'm', 'runout_from_foot_m'],
      ['Farthest particle s', fmt(av.front_max_m), 'm'],
      ['Stop time', av.stop_time_s === null ? 'not stopped' : fmt(av.stop_time_s), av.stop_time_s === null ? '' : 's', 'stop_time_s'],
      ['Max front speed', fmt(av.max_front_speed_m_s), 'm/s', 'max_front_speed_m_s'],
      isNum(av.peak_speed_max_m_s) ? ['Peak particle speed', fmt(av.peak_speed_max_m_s), 'm/s'] : null,
      av.obstacle_type ? ['Obstacle', av.obstacle_type.replace(/_/g, ' ') + (isNum(av.obstacle_s_m) ? ` at s = ${fmt(av.obstacle_s_m)} m` : '')] : null,
      ['Deposit area', fmt(d.area_m2), 'm²', 'area_m2'],
      ['Deposit volume', fmt(d.volume_m3), 'm³', 'volume_m3'],
      ['Deposit max thickness', isNum(d.max_thickness_m) ? fmt(d.max_thickness_m * 100) : '—', 'cm', 'max_thickness_m'],
      Array.isArray(d.max_at_m) ? ['… at (x, y)', `${fmt(d.max_at_m[0])}, ${fmt(d.max_at_m[1])}`, 'm'] : null,
      ['Lateral spread', fmt(d.lateral_spread_m), 'm'],
      ['Footprint threshold', isNum(d.threshold_m) ? fmt(d.threshold_m * 100) : '—', 'cm'],
    ], 'Run-out and deposit'));
    out.push(table([
      ['Total mass', fmt(m.total_kg), 'kg'],
      ['On the flume', fmt(m.on_flume_kg), 'kg'],
      ['Lost (left the flume)', fmt(m.lost_kg), 'kg'],
      ['Lost fraction', isNum(m.lost_fraction) ? fmt(m.lost_fraction * 100) : '—', '%', 'lost_fraction'],
      m.upslope_of_obstacle_fraction !== null && m.upslope_of_obstacle_fraction !== undefined
        ? ['Held upslope of the obstacle', fmt(m.upslope_of_obstacle_fraction * 100), '%'] : null,
      ['Mass initial → final', `${fmt(res.mass?.initial_kg)} → ${fmt(res.mass?.final_kg)}`, 'kg'],
    ], 'Mass balance'));
  }
  const est = findErrorEstimate(res);
  const s = res.solver ?? {};
  out.push(table([
    ['Scene', res.scene ?? '—'],
    ['Status', res.status ?? '—', '', 'status'],
    res.diagnostic?.message ? ['Diagnostic', res.diagnostic.message] : null,
    ['Particles (snow / boundary)', `${fmt(res.particles?.fluid)} / ${fmt(res.particles?.boundary)}`],
    ['Simulated', `${fmt(res.simulated_time_s)} of ${fmt(res.end_time_s)}`, 's'],
    ['Steps', fmt(res.steps)],
    ['Wall time', fmtDuration(res.wall_seconds), '', 'wall_seconds'],
    ['Threads', fmt(res.threads)],
    ['Particle-steps per second', fmtRate(res.particle_steps_per_second)],
    !av ? ['Mass initial → final', `${fmt(res.mass?.initial_kg)} → ${fmt(res.mass?.final_kg)}`, 'kg'] : null,
    est && est[0] !== 'error_estimate' ? ['Error estimate', typeof est[1] === 'object' ? Object.entries(est[1]).map(([k, v]) => `${k}: ${fmt(v)}`).join(', ') : fmt(est[1]), '', 'error_estimate'] : null,
  ], 'Run'));
  out.push(table([
    ['Material', s.material ?? '—'],
    ['Viscosity treatment', s.viscosity_treatment ?? '—', '', 'viscosity_treatment'],
    ['Viscosity cap', s.viscosity_cap_Pa_s === null || s.viscosity_cap_Pa_s === undefined ? 'none' : fmt(s.viscosity_cap_Pa_s), s.viscosity_cap_Pa_s ? 'Pa·s' : '', 'viscosity_cap_Pa_s'],
    isNum(s.viscosity_cap_hit_fraction) ? ['Cap hit fraction', fmt(s.viscosity_cap_hit_fraction * 100), '%'] : null,
    s.viscous_solve ? ['Viscous solve', `${s.viscous_solve.preconditioner ?? ''}, CG its mean ${fmt(s.viscous_solve.cg_iterations_mean)}, Picard mean ${fmt(s.viscous_solve.picard_passes_mean)}`] : null,
    ['dx / h', `${fmt(s.dx_m)} / ${fmt(s.h_m)}`, 'm'],
    ['Sound speed c0', fmt(s.c0_m_s), 'm/s'],
    ['Integrator / kernel', `${s.integrator ?? '—'} / ${s.kernel ?? '—'}`],
    res.time_step ? ['Time step min / mean / max', `${fmt(res.time_step.min_s)} / ${fmt(res.time_step.mean_s)} / ${fmt(res.time_step.max_s)}`, 's'] : null,
  ], 'Solver settings'));
  const metrics = Object.entries(res.metrics ?? {});
  if (metrics.length) out.push(table(metrics.map(([k, v]) => [k, fmt(v)]), 'Case metrics'));
  return out;
}

const LINK_GROUPS = [
  ['VTK (ParaView)', (t) => /\.pvd$/.test(t) || /^frames\.(zip|tar|tar\.gz|tgz)$/.test(t)],
  ['HDF5', (t) => /\.h5$|\.hdf5$/.test(t)],
  ['GeoJSON', (t) => /\.geojson$/.test(t)],
  ['ASCII grids', (t) => /\.asc$/.test(t)],
  ['Tables', (t) => /\.(csv|json)$/.test(t)],
];
function downloads(links) {
  const files = (links ?? []).filter((l) => l.href && l.rel !== 'self' && l.rel !== 'up' && l.rel !== 'status');
  const name = (l) => l.title || l.href.split('/results/').pop() || l.href;
  const frames = files.filter((l) => /\.vtp$/.test(name(l)));
  const rest = files.filter((l) => !/\.vtp$/.test(name(l)));
  const a = (l) => h('a', { href: l.href, download: name(l).split('/').pop(), type: l.type, 'data-file': name(l) }, name(l));
  const used = new Set();
  const dl = h('dl', { class: 'downloads' });
  for (const [label, test] of LINK_GROUPS) {
    const items = rest.filter((l) => !used.has(l) && test(name(l)));
    if (label.startsWith('VTK') && frames.length) {
      items.push(null);
    }
    if (!items.length) continue;
    dl.append(h('dt', { text: label }));
    dl.append(h('dd', {}, items.map((l) => {
      if (l) { used.add(l); return a(l); }
      return h('details', { class: 'frames' }, [h('summary', { text: `${frames.length} frame files (.vtp)` }), h('div', { class: 'frame-links' }, frames.map(a))]);
    })));
  }
  const other = rest.filter((l) => !used.has(l));
  if (other.length) { dl.append(h('dt', { text: 'Other' })); dl.append(h('dd', {}, other.map(a))); }
  return files.length ? dl : h('p', { class: 'hint', text: 'No files were listed for this run.' });
}

function figure(id, caption, svg, note) {
  return h('figure', { class: 'fig', id }, [h('figcaption', {}, [h('strong', { text: caption }), note ? h('span', { class: 'hint', text: ` ${note}` }) : null]), svg]);
}

async function renderResults() {
  const body = $('#results-body');
  const id = state.selected;
  const j = id ? state.jobs.get(id) : null;
  const key = [id, j?.status, [...state.compare].sort().join(',')].join('|');
  if (j && ACTIVE.has(j.status)) {
    if (state.renderedKey !== key) {
      state.renderedKey = key;
      body.replaceChildren(h('p', { class: 'running-note' }, [h('strong', { text: `${jobName(j)} · ${shortId(id)}` }), ` is ${j.status}. Results appear here when it finishes.`]),
                           h('div', { class: 'job-progress' }, [h('progress', { id: 'sel-progress', max: 100, value: 0, 'aria-label': 'Progress of the selected run' }), h('span', { id: 'sel-pct', class: 'pct' })]),
                           h('p', { id: 'sel-meta', class: 'job-meta' }));
    }
    const p = isNum(j.progress) ? j.progress : 0;
    $('#sel-progress').value = p; $('#sel-pct').textContent = `${p.toFixed(0)} %`; $('#sel-meta').textContent = progressText(j);
    return;
  }
  if (state.renderedKey === key) return;
  state.renderedKey = key;
  if (!id) { body.replaceChildren(h('p', { class: 'hint', text: 'Pick a case and press “Start run”: the run appears under Runs with its progress, and when it finishes its run-out, pictures and downloads appear here. Select any run to see its results.' })); return; }
  if (!j) { body.replaceChildren(h('p', { class: 'hint', text: `Run ${id} is not known to the service.` })); return; }
  if (j.status === 'dismissed') { body.replaceChildren(h('p', { class: 'note', text: `Run ${shortId(id)} was cancelled (dismissed).` })); return; }
  body.replaceChildren(h('p', { class: 'hint', text: 'Loading results…' }));
  const r = await getResults(id);
  if (state.renderedKey !== key) return;   // the selection changed meanwhile
  if (!r.ok) {
    if (r.status !== 409) state.renderedKey = '';   // not a final answer (e.g. not ready yet): ask again next poll
    body.replaceChildren(h('div', { class: 'error-box' }, [h('p', { class: 'problem-title', text: `${jobName(j)} · ${shortId(id)}: ${j.status}` }),
      h('p', { text: r.body?.detail ?? r.body?.title ?? `HTTP ${r.status}` }), h('p', { class: 'job-meta', text: progressText(j) })]));
    return;
  }
  const res = r.body;
  const av = res.avalanche ?? null;
  if (res.scene && !names[id]) { rememberName(id, res.scene); refreshJobList(); }
  const parts = [h('p', { class: 'result-head' }, [h('strong', { text: `${res.scene ?? jobName(j)} · ${shortId(id)}` }), ` — ${res.status ?? j.status}`])];
  const tables = h('div', { class: 'tables' }, summaryTables(res));
  if (av) {
    // The numbers an analyst looks for first; the full tables follow the pictures.
    const d = av.deposit ?? {};
    const stat = (label, v, unit) => h('div', { class: 'stat' }, [h('dt', { text: label }), h('dd', {}, [String(v), v !== '—' && unit ? h('span', { class: 'unit', text: ` ${unit}` }) : null])]);
    parts.push(h('dl', { class: 'stats' }, [
      stat('Run-out s', fmt(av.runout_m), 'm'),
      stat('Beyond the slope foot', fmt(av.runout_from_foot_m), 'm'),
      stat('Stop time', av.stop_time_s === null ? 'not stopped' : fmt(av.stop_time_s), av.stop_time_s === null ? '' : 's'),
      stat('Max front speed', fmt(av.max_front_speed_m_s), 'm/s'),
      stat('Deposit area', fmt(d.area_m2), 'm²'),
      stat('Deposit volume', fmt(d.volume_m3), 'm³'),
      stat('Max thickness', isNum(d.max_thickness_m) ? fmt(d.max_thickness_m * 100) : '—', 'cm'),
    ]));
  } else parts.push(tables);
  if (av) {
    // Front position vs time: the selected run plus every run ticked for comparison.
    const ids = [id, ...[...state.compare].filter((c) => c !== id)];
    const series = [];
    const skipped = [];
    for (const [k, cid] of ids.entries()) {
      const cr = cid === id ? r : await getResults(cid);
      const f = cr?.ok ? cr.body?.avalanche?.front : null;
      const cj = state.jobs.get(cid);
      if (!f) { skipped.push(shortId(cid)); continue; }
      series.push({ id: cid, name: `${cr.body.scene ?? jobName(cj ?? {})} · ${shortId(cid)}`, x: f.t_s, y: f.s_p99_m,
                    colour: SERIES_COLOURS[k % SERIES_COLOURS.length], bold: cid === id });
    }
    if (state.renderedKey !== key) return;
    const fl = av.flume ?? {};
    const W = Math.max(340, Math.min(900, Math.round(body.clientWidth - 20)));
    parts.push(h('div', { class: 'figs' }, [
      figure('fig-front', 'Front position along the path', linePlot({ title: 'Front position s (99th percentile) vs time', series,
        xLabel: 'time t (s)', yLabel: 'front s (m)', yMin: 0,
        hLines: [{ y: fl.foot_s_m, label: 'slope foot' }, { y: fl.end_s_m, label: 'flume end' }, { y: av.obstacle_s_m, label: 'obstacle' }],
        width: Math.min(W, 760), height: Math.round(Math.min(W, 760) * 0.52) }),
        skipped.length ? `(no front data for ${skipped.join(', ')})` : series.length > 1 ? '' : 'Tick “compare” on other runs to overlay them.'),
      av.deposit && av.deposit.nx ? figure('fig-map', 'Deposit thickness, plan view', depositMap(av, { width: W })) : null,
      av.profile && av.profile.surface_z_m ? figure('fig-side', 'Side view of the final deposit', sideView(av, { width: W })) : null,
    ]));
    parts.push(h('h3', { text: 'Summary' }), tables);
  } else {
    parts.push(h('p', { class: 'note', id: 'no-avalanche', text: 'This scene has no flume, so there are no run-out pictures; the summary above is the whole result.' }));
  }
  parts.push(h('h3', { text: 'Downloads' }), downloads(res.links));
  body.replaceChildren(...parts);
}

// -------------------------------------------------------------------------------------------------- start
async function start() {
  readHash();
  window.addEventListener('hashchange', () => { readHash(); refreshJobList(); renderResults(); });
  $('#run-form').addEventListener('submit', onFormSubmit);
  $('#preset').addEventListener('change', onCaseChange);
  for (const r of document.querySelectorAll('input[name=resolution]')) r.addEventListener('change', onCaseChange);
  $('#json-fill').addEventListener('click', fillJson);
  $('#json-load').addEventListener('click', loadPresetScenario);
  $('#json-submit').addEventListener('click', submitJson);
  $('#json-editor').addEventListener('toggle', (e) => { if (e.target.open && !$('#json-text').value.trim()) fillJson(); });
  let lastW = 0, rt = null;
  window.addEventListener('resize', () => {
    clearTimeout(rt);
    rt = setTimeout(() => { const w = $('#results-body').clientWidth; if (Math.abs(w - lastW) > 40) { lastW = w; state.renderedKey = ''; renderResults(); } }, 200);
  });
  poll();
  for (;;) {
    try {
      const r = await api('/processes/avalanche');
      if (!r.ok) throw new Error(`HTTP ${r.status}`);
      state.process = r.body;
      break;
    } catch (e) {
      $('#preset-desc').textContent = 'Waiting for the service’s process description…';
      await new Promise((ok) => setTimeout(ok, 2000));
    }
  }
  state.cases = buildCases(state.process.presets ?? []);
  renderParamFields();
  renderPresets();
  document.body.dataset.ready = 'true';
}

start();
