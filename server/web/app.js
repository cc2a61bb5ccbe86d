// polydep web page: the form, the result panel, job progress and the eta map. Plain JS, no build step,
// no external resources; it talks to the same JSON API as any client (docs/web.md, schema/openapi.json).
'use strict';

const $ = (id) => document.getElementById(id);
const SVGNS = 'http://www.w3.org/2000/svg';

// Used when GET /v1/materials is not available; the API's list wins when it answers.
// Densities in g/cm3 at room temperature (CRC Handbook); Sn as the paper models it (7.3).
const FALLBACK = {
  substrates: [{ id: 'pa6', name: 'PA6 (polyamide 6)', threshold: 0.8 }],
  particles: [
    { id: 'Cu', name: 'copper', density_g_cm3: 8.96 },
    { id: 'Sn', name: 'tin', density_g_cm3: 7.3 },
    { id: 'Al', name: 'aluminium', density_g_cm3: 2.70 },
    { id: 'Zn', name: 'zinc', density_g_cm3: 7.14 },
    { id: 'Ni', name: 'nickel', density_g_cm3: 8.91 },
    { id: 'Ti', name: 'titanium', density_g_cm3: 4.51 },
    { id: 'Ag', name: 'silver', density_g_cm3: 10.49 },
    { id: 'Fe', name: 'iron', density_g_cm3: 7.87 },
    { id: 'W', name: 'tungsten', density_g_cm3: 19.25 },
    { id: 'Mg', name: 'magnesium', density_g_cm3: 1.74 },
  ],
};

// Form inputs <-> URL parameters (named as the API names them, so a link reads like a query).
const NUMERIC = {
  density: 'density_g_cm3', diameter: 'diameter_um', d10: 'd10_um', d50: 'd50_um', d90: 'd90_um',
  velocity: 'velocity_m_s', pressure: 'pressure_mpa', temperature: 'temperature_c', standoff: 'standoff_mm',
  dose: 'powder_mass_g_m2',
};
const CHOICES = { substrate: 'substrate', material: 'material', gas: 'gas', nozzle: 'nozzle', mode: 'mode' };
const RADIOS = ['particle_by', 'size_by', 'velocity_by'];
const DEFAULTS = {
  substrate: 'pa6', particle_by: 'material', material: 'Cu', density: '8.96', size_by: 'diameter',
  diameter: '30', d10: '22', d50: '32', d90: '41', velocity_by: 'velocity', velocity: '300', gas: 'air',
  nozzle: 'generic-low-pressure', pressure: '0.7', temperature: '25', standoff: '30', mode: 'auto', dose: '',
};
const WAIT_S = 3;            // how long one POST may hold the connection before the API answers 202
const POLL_MS = [300, 500, 800, 1000, 1500]; // poll back-off, then every 1.5 s

const state = {
  materials: FALLBACK,
  materialsFromApi: false,
  run: 0,          // generation counter: a new submit abandons the previous one
  job: null,       // URL of the job being polled
  lastQuery: null,
  lastResult: null,
};

/* ---------- small helpers ---------- */

function el(tag, attrs, ...kids) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs || {})) {
    if (k === 'class') e.className = v; else if (k === 'text') e.textContent = v; else e.setAttribute(k, v);
  }
  for (const k of kids) e.append(k);
  return e;
}
function svg(tag, attrs) {
  const e = document.createElementNS(SVGNS, tag);
  for (const [k, v] of Object.entries(attrs || {})) e.setAttribute(k, String(v));
  return e;
}
const isNum = (x) => typeof x === 'number' && Number.isFinite(x);
function fmt(x, digits) { return isNum(x) ? x.toFixed(digits) : '—'; }
function pick(obj, ...names) { // first defined value among dotted paths
  for (const n of names) {
    let v = obj;
    for (const part of n.split('.')) v = v == null ? undefined : v[part];
    if (v !== undefined && v !== null) return v;
  }
  return undefined;
}
function radio(name) { const r = document.querySelector(`input[name="${name}"]:checked`); return r ? r.value : ''; }
function setRadio(name, value) {
  const r = document.querySelector(`input[name="${name}"][value="${CSS.escape(value)}"]`);
  if (r) r.checked = true;
}
function sleep(ms) { return new Promise((res) => setTimeout(res, ms)); }

async function fetchJson(url, opts) {
  const resp = await fetch(url, Object.assign({ headers: { Accept: 'application/json' } }, opts));
  const text = await resp.text();
  let body = null;
  try { body = text ? JSON.parse(text) : null; } catch (e) { body = { detail: text.slice(0, 300) }; }
  return { resp, body };
}

/* ---------- materials ---------- */

// Accepts an array, or an object keyed by id, of material records; returns an array with ids.
function asList(x) {
  if (Array.isArray(x)) return x;
  if (x && typeof x === 'object') return Object.entries(x).map(([id, v]) => Object.assign({ id }, v));
  return [];
}
function parseMaterials(data) {
  let subs = asList(pick(data, 'substrates', 'data.substrates'));
  let parts = asList(pick(data, 'particles', 'particle_presets', 'presets', 'data.particles'));
  const all = asList(pick(data, 'materials', 'items'));
  if (!subs.length) subs = all.filter((m) => /substrate|polymer/i.test(m.kind || m.type || m.role || ''));
  if (!parts.length) parts = all.filter((m) => /particle|metal|powder/i.test(m.kind || m.type || m.role || ''));
  subs = subs.map((s) => ({
    id: String(pick(s, 'id', 'substrate', 'name')),
    name: String(pick(s, 'name', 'label', 'title', 'id')),
    threshold: pick(s, 'eta_threshold', 'threshold_eta', 'threshold', 'eta_c', 'parameters.eta_threshold'),
  })).filter((s) => s.id && s.id !== 'undefined');
  parts = parts.map((p) => ({
    id: String(pick(p, 'id', 'material', 'symbol', 'name')),
    name: String(pick(p, 'name', 'label', 'id')),
    density_g_cm3: pick(p, 'density_g_cm3', 'density'),
  })).filter((p) => p.id && p.id !== 'undefined');
  return subs.length && parts.length ? { substrates: subs, particles: parts } : null;
}
function fillMaterialSelects() {
  const sub = $('substrate'), mat = $('material');
  const keepS = sub.value, keepM = mat.value;
  // The name up to its first comma fits the box ("PA6 (nylon 6)"); the whole name is the tooltip.
  sub.replaceChildren(...state.materials.substrates.map((s) =>
    el('option', { value: s.id, title: s.name || s.id, text: s.name && s.name !== s.id ? s.name.split(',')[0] : s.id })));
  mat.replaceChildren(...state.materials.particles.map((p) => el('option', {
    value: p.id,
    text: `${p.id}${p.name && p.name !== p.id ? ' (' + p.name + ')' : ''}` +
      (isNum(p.density_g_cm3) ? ` — ${p.density_g_cm3} g/cm³` : ''),
  })));
  if ([...sub.options].some((o) => o.value === keepS)) sub.value = keepS;
  if ([...mat.options].some((o) => o.value === keepM)) mat.value = keepM;
  substrateTitle();
}
function substrateTitle() {
  const sub = $('substrate');
  sub.title = (state.materials.substrates.find((x) => x.id === sub.value) || {}).name || '';
}
async function loadMaterials() {
  try {
    const { resp, body } = await fetchJson('/v1/materials');
    const parsed = resp.ok ? parseMaterials(body) : null;
    if (parsed) { state.materials = parsed; state.materialsFromApi = true; }
  } catch (e) { /* network error: keep the built-in list */ }
  fillMaterialSelects();
  document.body.dataset.materials = state.materialsFromApi ? 'api' : 'fallback';
  if (!state.materialsFromApi)
    $('form-help').textContent += ' (Material list from the page: the server did not answer /v1/materials.)';
}
function substrateThreshold(id) {
  const s = state.materials.substrates.find((x) => x.id === id);
  return s && isNum(s.threshold) ? s.threshold : 0.8;
}
function particleDensity(id) {
  const p = state.materials.particles.find((x) => x.id === id);
  return p && isNum(p.density_g_cm3) ? p.density_g_cm3 : undefined;
}

/* ---------- form state and URL ---------- */

function readForm() {
  const q = {};
  for (const name of RADIOS) q[name] = radio(name);
  for (const id of Object.keys(CHOICES)) q[id] = $(id).value;
  for (const id of Object.keys(NUMERIC)) q[id] = $(id).value.trim();
  return q;
}
function writeForm(q) {
  for (const name of RADIOS) if (q[name]) setRadio(name, q[name]);
  for (const id of Object.keys(CHOICES)) {
    if (q[id] === undefined) continue;
    const sel = $(id);
    if (![...sel.options].some((o) => o.value === q[id])) sel.append(el('option', { value: q[id], text: q[id] }));
    sel.value = q[id];
  }
  for (const id of Object.keys(NUMERIC)) if (q[id] !== undefined) $(id).value = q[id];
  syncVisibility();
}
// Only the inputs in use go into the URL, so the link says exactly what was asked.
function toParams(q) {
  const p = new URLSearchParams();
  p.set('substrate', q.substrate);
  if (q.particle_by === 'density') p.set('density_g_cm3', q.density); else p.set('material', q.material);
  if (q.size_by === 'psd') { p.set('d10_um', q.d10); p.set('d50_um', q.d50); p.set('d90_um', q.d90); }
  else p.set('diameter_um', q.diameter);
  if (q.velocity_by === 'process') {
    p.set('gas', q.gas); p.set('pressure_mpa', q.pressure); p.set('temperature_c', q.temperature);
    p.set('nozzle', q.nozzle); p.set('standoff_mm', q.standoff);
  } else p.set('velocity_m_s', q.velocity);
  if (q.dose !== '') p.set('powder_mass_g_m2', q.dose);
  p.set('mode', q.mode);
  const w = new URLSearchParams(location.search).get('wait_s');
  if (w !== null) p.set('wait_s', w);
  return p;
}
function fromParams(p) {
  const q = {};
  for (const [id, key] of Object.entries(CHOICES)) if (p.has(key)) q[id] = p.get(key);
  for (const [id, key] of Object.entries(NUMERIC)) if (p.has(key)) q[id] = p.get(key);
  if (p.has('density_g_cm3')) q.particle_by = 'density'; else if (p.has('material')) q.particle_by = 'material';
  if (p.has('d50_um')) q.size_by = 'psd'; else if (p.has('diameter_um')) q.size_by = 'diameter';
  if (p.has('pressure_mpa') || p.has('gas')) q.velocity_by = 'process';
  else if (p.has('velocity_m_s')) q.velocity_by = 'velocity';
  return q;
}
function syncVisibility() {
  for (const block of document.querySelectorAll('[data-when]')) {
    const [name, value] = block.dataset.when.split('=');
    const on = radio(name) === value;
    block.hidden = !on;
    for (const input of block.querySelectorAll('input, select')) input.disabled = !on;
  }
  const help = {
    auto: 'Answers from the cache or by interpolating a precomputed map when it can, else runs the solver.',
    cached: 'Answers only from the cache or a map; never starts a solve.',
    exact: 'Looks up or solves exactly this point (may take a while).',
  };
  $('mode-help').textContent = help[$('mode').value] || '';
}

/* ---------- errors next to the fields ---------- */

function clearErrors() {
  for (const e of document.querySelectorAll('.err')) e.textContent = '';
  for (const i of document.querySelectorAll('[aria-invalid]')) i.removeAttribute('aria-invalid');
  $('form-error').hidden = true;
  $('form-error').textContent = '';
}
// Finds the visible input for a field name as the API reports it: "diameter_um", "particle.density_g_cm3",
// the JSON pointer "/particle/density_g_cm3", or a parent such as "particle".
function inputForField(field) {
  if (!field) return null;
  const norm = String(field).replace(/^\$\.?/, '').replace(/^\//, '').replace(/\//g, '.')
    .replace(/\[(\d+)\]/g, '.$1');
  const inputs = [...document.querySelectorAll('[data-field]')].filter((i) => !i.disabled);
  let hit = inputs.find((i) => i.dataset.field === norm);
  const last = norm.split('.').pop();
  if (!hit) hit = inputs.find((i) => i.dataset.field.split('.').pop() === last);
  if (!hit) hit = inputs.find((i) => i.dataset.field.split('.')[0] === norm.split('.')[0]);
  if (!hit && /^(spray|psd)/.test(norm)) hit = inputs.find((i) => i.dataset.field.startsWith('psd'));
  return hit || null;
}
function showFieldError(field, message) {
  const input = inputForField(field);
  if (!input) return false;
  const box = $(`${input.id}-err`);
  box.textContent = box.textContent ? `${box.textContent} ${message}` : message;
  input.setAttribute('aria-invalid', 'true');
  return input;
}
function showFormError(message) {
  $('form-error').textContent = message;
  $('form-error').hidden = false;
}
// An RFC 9457 problem document: the detail goes next to the field it names, or on top of the form.
function showProblem(p, status) {
  const problems = Array.isArray(p && p.errors) && p.errors.length ? p.errors : [p || {}];
  let first = null;
  for (const e of problems) {
    const msg = e.detail || e.message || e.title || (p && p.title) || `request failed (HTTP ${status})`;
    const input = showFieldError(e.field || e.pointer || e.name, msg);
    if (input) { first = first || input; continue; }
    showFormError(`${(p && p.title) || 'Error'}: ${msg}${e.field ? ` (field ${e.field})` : ''}`);
  }
  if (first) first.focus();
}

/* ---------- the request ---------- */

// The API body from the form, or null after marking the empty or non-numeric inputs.
function buildBody(q) {
  const num = (id) => {
    const raw = q[id];
    const v = Number(raw);
    if (raw === '' || !Number.isFinite(v)) {
      showFieldError($(id).dataset.field, raw === '' ? 'Enter a number.' : `"${raw}" is not a number.`);
      return NaN;
    }
    return v;
  };
  const body = { substrate: q.substrate };
  body.particle = q.particle_by === 'density' ? { density_g_cm3: num('density') } : { material: q.material };
  if (q.size_by === 'psd') body.psd = { d10_um: num('d10'), d50_um: num('d50'), d90_um: num('d90') };
  else body.diameter_um = num('diameter');
  if (q.velocity_by === 'process') {
    body.process = {
      gas: q.gas, pressure_mpa: num('pressure'), temperature_c: num('temperature'), nozzle: q.nozzle,
      standoff_mm: num('standoff'),
    };
  } else body.velocity_m_s = num('velocity');
  if (q.dose !== '') body.powder_mass_g_m2 = num('dose');
  body.mode = q.mode;
  // ?wait_s= in the URL overrides how long one POST may wait (0 always gives a job to follow).
  const w = Number(new URLSearchParams(location.search).get('wait_s'));
  body.wait_s = new URLSearchParams(location.search).has('wait_s') && Number.isFinite(w) ? w : WAIT_S;
  return document.querySelector('.err:not(:empty)') ? null : body;
}

function setBusy(busy, text) {
  $('submit').disabled = busy;
  $('progress').hidden = !busy;
  if (text) $('progress-text').textContent = text;
  document.body.dataset.busy = busy ? '1' : '0';
}

async function submit(pushUrl) {
  clearErrors();
  syncVisibility();
  const q = readForm();
  const body = buildBody(q);
  if (!body) { const bad = document.querySelector('[aria-invalid=true]'); if (bad) bad.focus(); return; }
  const params = toParams(q).toString();
  if (pushUrl && location.search.slice(1) !== params) history.pushState(q, '', `?${params}`);
  const run = ++state.run;
  state.lastQuery = q;
  state.job = null;
  document.body.dataset.state = 'running';
  $('result-empty').hidden = true;
  $('answer').classList.add('stale'); // the last answer stays readable, marked, until the new one lands
  $('map-card').classList.add('stale');
  $('progress-bar').removeAttribute('value');
  setBusy(true, 'Asking the server…');
  const t0 = performance.now();
  const ticker = setInterval(() => {
    if (run !== state.run) return clearInterval(ticker);
    $('progress').dataset.elapsed = ((performance.now() - t0) / 1000).toFixed(1);
    const base = $('progress-text').dataset.base || 'Working';
    $('progress-text').textContent = `${base} — ${((performance.now() - t0) / 1000).toFixed(0)} s`;
  }, 250);
  $('progress-text').dataset.base = 'Asking the server';
  try {
    let r = await fetchJson('/v1/predict', {
      method: 'POST',
      headers: { 'Content-Type': 'application/json', Accept: 'application/json' },
      body: JSON.stringify(body),
    });
    if (run !== state.run) return;
    // A full queue: wait as told and try again (a person would), at most a few times.
    for (let i = 0; r.resp.status === 503 && i < 5; i++) {
      const after = Math.min(30, Number(r.resp.headers.get('Retry-After')) || 2);
      $('progress-text').dataset.base = `Server busy; retrying in ${after} s`;
      await sleep(after * 1000);
      if (run !== state.run) return;
      r = await fetchJson('/v1/predict', {
        method: 'POST', headers: { 'Content-Type': 'application/json' }, body: JSON.stringify(body),
      });
    }
    if (r.resp.status === 202) {
      const loc = r.resp.headers.get('Location') || jobUrl(r.body);
      if (!loc) throw new Error('the server accepted the query (202) but named no job to follow');
      const result = await pollJob(loc, run, r.body);
      if (run !== state.run || !result) return;
      renderResult(result, q);
    } else if (r.resp.ok) {
      renderResult(r.body, q);
    } else {
      failRun(r.body, r.resp.status);
    }
  } catch (e) {
    if (run === state.run) {
      showFormError(`Could not reach the server: ${e.message}`);
      noResult('No result: the server did not answer.');
      document.body.dataset.state = 'error';
    }
  } finally {
    if (run === state.run) { setBusy(false); clearInterval(ticker); }
  }
}
function failRun(problem, status) {
  showProblem(problem, status);
  noResult('No result for this query: see the message in the form.');
  document.body.dataset.state = 'error';
}
// Clears the panel so an earlier answer is never taken for this query's.
function noResult(message) {
  for (const id of ['verdict', 'numbers', 'powder', 'warnings', 'details', 'hist', 'map', 'map-links', 'map-keys']) $(id).hidden = true;
  $('map-readout').textContent = '';
  $('map-status').textContent = 'No map without a result.';
  $('result-empty').textContent = message;
  $('result-empty').hidden = false;
  $('answer').classList.remove('stale');
  $('map-card').classList.remove('stale');
}
function jobUrl(b) {
  const id = pick(b || {}, 'job_id', 'job.id', 'id');
  return id ? `/v1/jobs/${encodeURIComponent(id)}` : pick(b || {}, 'location', 'href', 'job.href');
}

// Follows a job until it is done; shows its state and progress. Returns the prediction or null.
async function pollJob(url, run, first) {
  state.job = url;
  let job = first || {};
  for (let i = 0; ; i++) {
    showJob(job);
    const st = String(pick(job, 'state', 'status') || '').toLowerCase();
    if (/^(done|succeeded|success|complete|completed|finished)$/.test(st)) return pick(job, 'result', 'prediction') || job;
    if (/^(failed|error)$/.test(st)) {
      const e = pick(job, 'error', 'problem');
      failRun(typeof e === 'object' ? e : { title: 'The solve failed', detail: e || `the job ${st}` }, 500);
      return null;
    }
    if (/^(cancel+ed|canceled)$/.test(st)) {
      showFormError('The solve was cancelled.');
      noResult('Cancelled: no result.');
      document.body.dataset.state = 'cancelled';
      return null;
    }
    await sleep(POLL_MS[Math.min(i, POLL_MS.length - 1)]);
    if (run !== state.run) return null;
    const r = await fetchJson(url);
    if (run !== state.run) return null;
    if (!r.resp.ok) { failRun(r.body, r.resp.status); return null; }
    job = r.body || {};
  }
}
function showJob(job) {
  const st = pick(job, 'state', 'status') || 'queued';
  let p = pick(job, 'progress', 'progress.fraction');
  if (p && typeof p === 'object') {
    const done = pick(p, 'done', 'completed'), total = pick(p, 'total');
    p = isNum(pick(p, 'fraction')) ? p.fraction : isNum(done) && isNum(total) && total > 0 ? done / total : undefined;
  }
  if (!isNum(p) && isNum(job.done) && isNum(job.total) && job.total > 0) p = job.done / job.total;
  if (isNum(p) && p > 1) p /= 100;
  if (isNum(p)) $('progress-bar').value = Math.max(0, Math.min(1, p)); else $('progress-bar').removeAttribute('value');
  $('progress').dataset.jobState = st;
  $('progress-text').dataset.base = `Job ${st}` + (isNum(p) ? ` (${(100 * p).toFixed(0)} %)` : '');
}
async function cancelJob() {
  const url = state.job;
  state.run++;
  setBusy(false);
  document.body.dataset.state = 'cancelled';
  showFormError('Cancelled.');
  noResult('Cancelled: no result.');
  if (url) { try { await fetch(url, { method: 'DELETE' }); } catch (e) { /* best effort */ } }
}

/* ---------- the result panel ---------- */

function renderResult(r, q) {
  state.lastResult = r;
  $('answer').classList.remove('stale');
  $('map-card').classList.remove('stale');
  const eta = pick(r, 'eta');
  const threshold = pick(r, 'threshold', 'eta_threshold', 'model.eta_threshold', 'model.threshold') ??
    substrateThreshold(q.substrate);
  let verdict = pick(r, 'verdict');
  if (!verdict && isNum(eta)) verdict = eta > threshold ? 'deposit' : 'rebound';
  const box = $('verdict');
  box.className = `verdict ${verdict === 'deposit' ? 'deposit' : verdict === 'rebound' ? 'rebound' : ''}`;
  box.dataset.verdict = verdict || '';
  const word = verdict === 'deposit' ? '✔ Deposits' : verdict === 'rebound' ? '✘ Rebounds' : String(verdict || '?');
  const cmp = isNum(eta) ? (eta > threshold ? '>' : '≤') : '';
  box.replaceChildren(el('strong', { text: word }),
    el('span', { text: isNum(eta) ? `η = ${eta.toFixed(3)} ${cmp} ${threshold} (the substrate's threshold): ` +
      (verdict === 'deposit' ? 'the particle is expected to stick.' : 'the particle is expected to bounce off.') : '' }));
  box.hidden = false;

  $('r-eta').textContent = fmt(eta, 3);
  const prob = pick(r, 'deposition_probability', 'deposition_probability.value');
  $('r-prob').textContent = isNum(prob) ? `${(100 * prob).toFixed(1)} %` : '—';
  const cov = pick(r, 'coverage_pct', 'coverage_pct.value', 'coverage.coverage_pct');
  $('r-coverage').textContent = isNum(cov) ? `${cov.toFixed(1)} %` : '—';
  const vr = pick(r, 'rebound_velocity_m_s');
  $('r-vr').textContent = isNum(vr) ? `${vr.toFixed(1)} m/s` : '—';
  const vin = impactVelocity(r, q);
  $('r-vin').textContent = isNum(vin) ? `${vin.toFixed(1)} m/s` : '—';
  const src = pick(r, 'source') || '—';
  const errEst = pick(r, 'interpolation.error_estimate', 'interpolation.eta_error', 'interpolation.error',
    'eta_error_estimate', 'eta_uncertainty');
  $('r-source').replaceChildren(String(src), ...(isNum(errEst) ? [el('small', { text: ` ± ${errEst.toFixed(3)}` })] : []));
  $('numbers').hidden = false;

  renderPowder(r);
  const warns = asList(pick(r, 'warnings') || []);
  $('warnings').replaceChildren(...warns.map((w) => el('li', {
    text: plainWords(typeof w === 'string' ? w : [w.field, w.message || w.detail || w.code].filter(Boolean).join(': ')),
  })));
  $('warnings').hidden = !warns.length;

  const body = $('details-body');
  body.replaceChildren();
  const sections = [
    ['Details', pick(r, 'details')], ['Interpolation', pick(r, 'interpolation')], ['Distribution', pick(r, 'distribution', 'psd')],
    ['Process', pick(r, 'process', 'velocities')], ['Model', pick(r, 'model')],
    ['Canonical inputs', pick(r, 'inputs', 'canonical', 'query')],
  ];
  for (const [title, v] of sections) if (v !== undefined) body.append(kvTable(title, v));
  $('details').hidden = !body.children.length;
  document.body.dataset.state = 'done';
  const rect = $('result').getBoundingClientRect();
  if (rect.top < 0 || rect.top > window.innerHeight * 0.6) $('result').scrollIntoView({ block: 'start' });
  loadMap(q, r, vin);
  if (typeof loadCritical === 'function') loadCritical(q).catch(() => { document.body.dataset.crit = 'none'; });
  if (typeof loadHistory === 'function') loadHistory(r).catch(() => { document.body.dataset.hist = 'none'; });
}
// A powder's answer on the main card: what share of the mass and of the particles deposits, which sizes do,
// and per size slice its velocity, eta, probability and verdict.
function renderPowder(r) {
  const d = pick(r, 'distribution');
  $('powder').hidden = !d || typeof d !== 'object';
  if ($('powder').hidden) return;
  const pct = (x) => (isNum(x) ? `${(100 * x).toFixed(1)} %` : '—');
  $('r-mass-dep').textContent = pct(d.mass_fraction_deposited);
  $('r-number-dep').textContent = pct(d.number_fraction_deposited);
  $('r-sizes-dep').textContent = isNum(d.deposit_d_min_um) && isNum(d.deposit_d_max_um)
    ? `${d.deposit_d_min_um.toFixed(1)}–${d.deposit_d_max_um.toFixed(1)} µm` : 'none';
  const rows = asList(d.sizes || []).map((s) => el('tr', {},
    el('td', { text: isNum(s.diameter_um) ? `${s.diameter_um.toFixed(1)} µm` : '—' }),
    el('td', { text: isNum(s.velocity_m_s) ? `${s.velocity_m_s.toFixed(0)} m/s` : '—' }),
    el('td', { text: fmt(s.eta, 3) }),
    el('td', { text: pct(s.deposition_probability) }),
    el('td', { text: s.verdict === 'deposit' ? 'deposits' : s.verdict === 'rebound' ? 'rebounds' : String(s.verdict || '—') })));
  $('sizes').tBodies[0].replaceChildren(...rows);
}
// The API's member names, in the words of the form, for warnings read by a process engineer.
const PLAIN = [[/\bpsd\.nodes\b/g, 'the number of size slices'], [/\bpsd\.powder\b/g, 'the paper\'s powder'],
  [/\bpsd\b/g, 'powder'], [/\bnumber_fraction_deposited\b/g, 'the share of particles that deposit'],
  [/\bmass_fraction_deposited\b/g, 'the share of mass that deposits'], [/\bpowder_mass_g_m2\b/g, 'powder dose'],
  [/\bvelocity_m_s\b/g, 'impact velocity'], [/\bdiameter_um\b/g, 'diameter'], [/\bmode "?exact"?/g, 'mode exact']];
function plainWords(text) {
  let t = String(text);
  for (const [re, words] of PLAIN) t = t.replace(re, words);
  return t.charAt(0).toUpperCase() + t.slice(1);
}
function impactVelocity(r, q) {
  const v = pick(r, 'velocity_m_s', 'inputs.velocity_m_s', 'canonical.velocity_m_s', 'process.velocity_m_s',
    'velocities.d50_m_s', 'process.velocity_d50_m_s');
  if (isNum(v)) return v;
  return q.velocity_by === 'velocity' ? Number(q.velocity) : undefined;
}
// "contact_time_s" -> "contact time (s)": the unit suffixes of the API's names, written out.
const UNITS = [['_g_cm3', 'g/cm³'], ['_m_s', 'm/s'], ['_kg_m2', 'kg/m²'], ['_g_m2', 'g/m²'], ['_kg_s', 'kg/s'],
  ['_um', 'µm'], ['_mm', 'mm'], ['_mpa', 'MPa'], ['_pct', '%'], ['_c', '°C'], ['_k', 'K'], ['_j', 'J'],
  ['_ms', 'ms'], ['_s', 's'], ['_m3', 'm³'], ['_m', 'm'], ['_kg', 'kg'], ['_pa', 'Pa'], ['_frac', 'fraction']];
function label(k) {
  for (const [suffix, unit] of UNITS)
    if (k.toLowerCase().endsWith(suffix) && k.length > suffix.length) return `${k.slice(0, -suffix.length).replace(/_/g, ' ')} (${unit})`;
  return k.replace(/_/g, ' ');
}
// A value with the scale an engineer reads next to its SI number: 1.5e-5 m is "15.0 µm".
function scaled(k, v) {
  if (!isNum(v) || v === 0) return '';
  const a = Math.abs(v);
  if (/_m$/.test(k) && a < 1e-2) return `${(v * 1e6).toPrecision(3)} µm`;
  if (/_m3$/.test(k) && a < 1e-6) return `${(v * 1e18).toPrecision(3)} µm³`;
  if (/_s$/.test(k) && a < 1e-3) return a < 1e-6 ? `${(v * 1e9).toPrecision(3)} ns` : `${(v * 1e6).toPrecision(3)} µs`;
  if (/_j$/.test(k) && a < 1e-3) return `${(v * 1e6).toPrecision(3)} µJ`;
  if (/_frac$/.test(k) || /_over_/.test(k)) return `${(v * 100).toPrecision(3)} %`;
  return '';
}
function cellText(v, k = '') {
  const sc = scaled(k, v);
  if (sc) return `${sc}  (${cellText(v)})`;
  if (isNum(v)) return Math.abs(v) >= 1e5 || (v !== 0 && Math.abs(v) < 1e-3) ? v.toExponential(3) : String(+v.toPrecision(6));
  if (Array.isArray(v) && v.every((x) => !x || typeof x !== 'object')) return v.map(cellText).join(', ');
  return v === null ? 'null' : String(v);
}
// A nested object as a table (energy balance, crater, model ...), read-only and keyboard-reachable.
function kvTable(title, v, depth = 0) {
  const t = el('table', { class: 'kv' });
  if (title) t.append(el('caption', { text: title }));
  const rows = Array.isArray(v) ? v.map((x, i) => [String(i + 1), x]) :
    v && typeof v === 'object' ? Object.entries(v) : [['value', v]];
  for (const [k, x] of rows) {
    const td = el('td');
    if (x && typeof x === 'object' && !(Array.isArray(x) && x.every((y) => !y || typeof y !== 'object')) && depth < 3)
      td.append(kvTable('', x, depth + 1));
    else td.textContent = x && typeof x === 'object' ? JSON.stringify(x) : cellText(x, k);
    t.append(el('tr', {}, el('th', { scope: 'row', text: label(k) }), td));
  }
  return t;
}

/* ---------- the eta map ---------- */

// The map that belongs to the query: for spray settings the settings' map (each cell at the impact
// velocity the nozzle gives it), else the map at the impact velocity.
function mapQuery(q, vin) {
  if (q.velocity_by === 'process') {
    const p = new URLSearchParams({ gas: q.gas, pressure_mpa: q.pressure, temperature_c: q.temperature,
      nozzle: q.nozzle, standoff_mm: q.standoff });
    return { args: p.toString(), title: `for ${q.gas} at ${q.pressure} MPa, ${q.temperature} °C, ${q.standoff} mm` };
  }
  const v = Math.round(vin);
  return { args: `velocity_m_s=${v}`, title: `at ${v} m/s` };
}
async function loadMap(q, r, vin) {
  const status = $('map-status');
  const sub = q.substrate;
  if (q.velocity_by !== 'process' && !isNum(vin)) { status.textContent = 'No impact velocity to draw a map for.'; return; }
  const mq = mapQuery(q, vin);
  $('map-sub').textContent = `${mq.title} on ${sub.toUpperCase()}`;
  status.textContent = 'Loading the map…';
  const run = state.run;
  try {
    const { resp, body } = await fetchJson(`/v1/maps/${encodeURIComponent(sub)}?${mq.args}&format=json`);
    if (run !== state.run) return;
    if (!resp.ok) {
      $('map').hidden = true;
      $('map-links').hidden = true;
      $('map-keys').hidden = true;
      $('map-readout').textContent = '';
      status.textContent = `No map: ${(body && (body.detail || body.title)) || `HTTP ${resp.status}`}`;
      document.body.dataset.map = 'none';
      return;
    }
    const grid = parseMap(body);
    if (!grid) { status.textContent = 'The map came in a shape this page does not read.'; return; }
    const density = pick(r, 'inputs.particle.density_g_cm3', 'inputs.density_g_cm3', 'canonical.density_g_cm3',
      'particle.density_g_cm3', 'density_g_cm3') ??
      (q.particle_by === 'density' ? Number(q.density) : particleDensity(q.material));
    const diameter = pick(r, 'inputs.diameter_um', 'canonical.diameter_um', 'diameter_um', 'inputs.psd.d50_um') ??
      Number(q.size_by === 'psd' ? q.d50 : q.diameter);
    const threshold = pick(body, 'eta_threshold', 'threshold') ?? pick(r, 'threshold', 'eta_threshold') ??
      substrateThreshold(sub);
    const drawn = drawMap(grid, { density, diameter, eta: pick(r, 'eta') }, threshold);
    const base = `/v1/maps/${encodeURIComponent(sub)}?${mq.args}&format=`;
    $('map-json').href = `${base}json`; $('map-csv').href = `${base}csv`; $('map-svg-link').href = `${base}svg`;
    $('map-links').hidden = false;
    const missing = grid.eta.flat().filter((x) => !isNum(x)).length;
    status.textContent = `${grid.x.length} densities × ${grid.y.length} diameters` +
      (missing ? `, ${missing} cell${missing > 1 ? 's' : ''} missing (hatched, not computed yet)` : '') +
      (drawn.segments ? `. Dashed line: η = ${threshold}.` : !drawn.known ? '.' : drawn.above === drawn.known
        ? `. Every computed cell is above η = ${threshold} (deposit): no threshold line.`
        : drawn.above === 0 ? `. No computed cell reaches η = ${threshold} (all rebound): no threshold line.`
          : `. Too few neighbouring cells to draw the η = ${threshold} line.`) + ' Ring: this query.';
    document.body.dataset.map = 'drawn';
  } catch (e) {
    if (run === state.run) status.textContent = `Could not load the map: ${e.message}`;
  }
}

// Reads the map JSON into {x: densities, y: diameters, eta[ix][iy] (null = missing)}. Accepts a grid
// (axes + 2-D eta) or a list of points.
function parseMap(m) {
  if (!m || typeof m !== 'object') return null;
  const findKey = (re) => Object.keys(m).find((k) => re.test(k) && Array.isArray(m[k]) && m[k].every(isNum));
  const pts = pick(m, 'points', 'cells', 'grid.points');
  if (Array.isArray(pts) && pts.length && typeof pts[0] === 'object' && !Array.isArray(pts[0])) {
    const dx = (p) => pick(p, 'density_g_cm3', 'density'), dy = (p) => pick(p, 'diameter_um', 'diameter');
    const x = [...new Set(pts.map(dx).filter(isNum))].sort((a, b) => a - b);
    const y = [...new Set(pts.map(dy).filter(isNum))].sort((a, b) => a - b);
    const eta = x.map(() => y.map(() => null));
    for (const p of pts) {
      const i = x.indexOf(dx(p)), j = y.indexOf(dy(p));
      const e = pick(p, 'eta');
      if (i >= 0 && j >= 0) eta[i][j] = isNum(e) && !p.missing ? e : null;
    }
    return x.length && y.length ? { x, y, eta } : null;
  }
  const axes = m.axes || m;
  const xk = Object.keys(axes).find((k) => /densit/i.test(k) && Array.isArray(axes[k]));
  const yk = Object.keys(axes).find((k) => /diam|size/i.test(k) && Array.isArray(axes[k]));
  const x = xk ? axes[xk] : m[findKey(/densit/i)], y = yk ? axes[yk] : m[findKey(/diam/i)];
  const g = pick(m, 'eta', 'grid.eta', 'values');
  if (!Array.isArray(x) || !Array.isArray(y) || !Array.isArray(g)) return null;
  const layout = String(pick(m, 'eta_layout', 'layout', 'eta_index', 'order') || '');
  const val = (e) => (isNum(e) ? e : null);
  let eta;
  // Rows by diameter when the document says so or when only that reading fits the sizes.
  const rowsAreDiam = /^(diam|y)/i.test(layout) || /^eta\[i?_?(diam|size|y)/i.test(layout) ||
    (g.length === y.length && g.length !== x.length);
  if (rowsAreDiam) eta = x.map((_, i) => y.map((_, j) => val((g[j] || [])[i])));
  else eta = x.map((_, i) => y.map((_, j) => val((g[i] || [])[j])));
  return { x, y, eta };
}

// Perceptual sequential colour scale (viridis stops) for t in [0, 1]; the map maps eta from [lo, 1] onto it.
const STOPS = [[68, 1, 84], [59, 82, 139], [33, 145, 140], [94, 201, 98], [253, 231, 37]];
function color(t) {
  t = Math.max(0, Math.min(1, t)) * (STOPS.length - 1);
  const i = Math.min(STOPS.length - 2, Math.floor(t)), f = t - i;
  const c = STOPS[i].map((a, k) => Math.round(a + f * (STOPS[i + 1][k] - a)));
  return `rgb(${c[0]},${c[1]},${c[2]})`;
}
// Cell edges halfway between grid points, so uneven grids draw right.
function edges(v) {
  if (v.length === 1) return [v[0] - 0.5, v[0] + 0.5];
  const e = [v[0] - (v[1] - v[0]) / 2];
  for (let i = 0; i + 1 < v.length; i++) e.push((v[i] + v[i + 1]) / 2);
  e.push(v[v.length - 1] + (v[v.length - 1] - v[v.length - 2]) / 2);
  return e;
}
// Marching squares on the cell centres: segments of the level-`lvl` contour, skipping squares with a
// missing corner. Returns [[x0, y0, x1, y1] ...] in data units.
function contour(grid, lvl) {
  const { x, y, eta } = grid, segs = [];
  const at = (a, b, fa, fb) => a + (b - a) * ((lvl - fa) / (fb - fa));
  for (let i = 0; i + 1 < x.length; i++) {
    for (let j = 0; j + 1 < y.length; j++) {
      const f = [eta[i][j], eta[i + 1][j], eta[i + 1][j + 1], eta[i][j + 1]];
      if (!f.every(isNum)) continue;
      const c = [[x[i], y[j]], [x[i + 1], y[j]], [x[i + 1], y[j + 1]], [x[i], y[j + 1]]];
      const pts = [];
      for (let k = 0; k < 4; k++) {
        const a = k, b = (k + 1) % 4;
        if ((f[a] > lvl) !== (f[b] > lvl))
          pts.push([at(c[a][0], c[b][0], f[a], f[b]), at(c[a][1], c[b][1], f[a], f[b])]);
      }
      if (pts.length === 2) segs.push([...pts[0], ...pts[1]]);
      else if (pts.length === 4) { // saddle: pair by the centre value
        const centre = (f[0] + f[1] + f[2] + f[3]) / 4 > lvl;
        const above0 = f[0] > lvl;
        if (centre === above0) { segs.push([...pts[0], ...pts[1]]); segs.push([...pts[2], ...pts[3]]); }
        else { segs.push([...pts[0], ...pts[3]]); segs.push([...pts[1], ...pts[2]]); }
      }
    }
  }
  return segs;
}

function drawMap(grid, query, threshold) {
  const W = 640, H = 430, L = 62, R = 96, T = 14, B = 52;
  const pw = W - L - R, ph = H - T - B;
  const ex = edges(grid.x), ey = edges(grid.y);
  const sx = (v) => L + ((v - ex[0]) / (ex[ex.length - 1] - ex[0])) * pw;
  const sy = (v) => T + ph - ((v - ey[0]) / (ey[ey.length - 1] - ey[0])) * ph;
  // Colours span [lo, hi]: the computed values rounded out to 0.1, widened to reach at least 0.1 past the
  // threshold on both sides, so the range that matters is not squeezed into one hue and the threshold is
  // always on the colour bar.
  const known = grid.eta.flat().filter(isNum);
  const lo = Math.max(0, Math.min(Math.floor(10 * Math.min(...known, 1) + 1e-9) / 10, Math.round(10 * (threshold - 0.1)) / 10));
  const hi = Math.min(1, Math.max(Math.ceil(10 * Math.max(...known, 0) - 1e-9) / 10, Math.round(10 * (threshold + 0.1)) / 10));
  const tone = (e) => color((e - lo) / (hi - lo));
  const s = svg('svg', {
    viewBox: `0 0 ${W} ${H}`, role: 'img', tabindex: '0', id: 'map-svg',
    'aria-label': `eta map over particle density ${grid.x[0]} to ${grid.x[grid.x.length - 1]} g/cm3 and ` +
      `diameter ${grid.y[0]} to ${grid.y[grid.y.length - 1]} um; arrow keys move between cells`,
  });
  const defs = svg('defs');
  const pat = svg('pattern', { id: 'missing', width: 8, height: 8, patternUnits: 'userSpaceOnUse', patternTransform: 'rotate(45)' });
  pat.append(svg('rect', { width: 8, height: 8, fill: '#e9ecef' }), svg('line', { x1: 0, y1: 0, x2: 0, y2: 8, stroke: '#8c959f', 'stroke-width': 3 }));
  const lg = svg('linearGradient', { id: 'bar', x1: 0, y1: 1, x2: 0, y2: 0 });
  for (let k = 0; k <= 10; k++) lg.append(svg('stop', { offset: k / 10, 'stop-color': color(k / 10) }));
  defs.append(pat, lg);
  s.append(defs);

  const cells = svg('g', { class: 'cells' });
  const cellAt = [];
  for (let i = 0; i < grid.x.length; i++) {
    cellAt.push([]);
    for (let j = 0; j < grid.y.length; j++) {
      const e = grid.eta[i][j];
      const x0 = sx(ex[i]), x1 = sx(ex[i + 1]), y0 = sy(ey[j + 1]), y1 = sy(ey[j]);
      const rect = svg('rect', {
        x: x0.toFixed(2), y: y0.toFixed(2), width: (x1 - x0).toFixed(2), height: (y1 - y0).toFixed(2),
        fill: isNum(e) ? tone(e) : 'url(#missing)', class: `cell${isNum(e) ? '' : ' missing'}`,
        stroke: '#fff', 'stroke-opacity': isNum(e) ? 0.25 : 0.9, 'stroke-width': 1,
        'data-i': i, 'data-j': j, 'data-eta': isNum(e) ? e : 'missing',
      });
      cells.append(rect);
      cellAt[i].push(rect);
    }
  }
  s.append(cells);
  s.append(svg('rect', { class: 'frame', x: L, y: T, width: pw, height: ph, fill: 'none', stroke: '#57606a' }));

  // The threshold contour: a white casing under a dark line, visible on every colour.
  const segs = contour(grid, threshold);
  const d = segs.map((g) => `M${sx(g[0]).toFixed(1)},${sy(g[1]).toFixed(1)}L${sx(g[2]).toFixed(1)},${sy(g[3]).toFixed(1)}`).join('');
  if (d) {
    s.append(svg('path', { d, stroke: '#fff', 'stroke-width': 5, fill: 'none', 'stroke-linecap': 'round' }));
    s.append(svg('path', { d, stroke: '#111', 'stroke-width': 2.2, fill: 'none', 'stroke-dasharray': '7 4',
      'stroke-linecap': 'round', class: 'contour', 'data-segments': segs.length }));
    let top = null; // label the line where it is highest on the plot
    for (const g of segs) for (const [x, y] of [[g[0], g[1]], [g[2], g[3]]]) if (!top || sy(y) < top[1]) top = [sx(x), sy(y)];
    const t = svg('text', { x: top[0] + 6, y: Math.max(T + 12, top[1] - 6), 'font-size': 12, fill: '#111',
      stroke: '#fff', 'stroke-width': 3, 'paint-order': 'stroke', class: 'contour-label' });
    t.textContent = `η = ${threshold}`;
    s.append(t);
  }

  // Axes: ticks at the grid points (every other one when crowded).
  const axis = svg('g', { 'font-size': 12, fill: '#1b1f24' });
  const stepX = Math.ceil(grid.x.length / 9), stepY = Math.ceil(grid.y.length / 9);
  grid.x.forEach((v, i) => {
    if (i % stepX) return;
    axis.append(svg('line', { x1: sx(v), x2: sx(v), y1: T + ph, y2: T + ph + 5, stroke: '#57606a' }));
    const t = svg('text', { x: sx(v), y: T + ph + 18, 'text-anchor': 'middle' }); t.textContent = +v.toFixed(2); axis.append(t);
  });
  grid.y.forEach((v, j) => {
    if (j % stepY) return;
    axis.append(svg('line', { x1: L - 5, x2: L, y1: sy(v), y2: sy(v), stroke: '#57606a' }));
    const t = svg('text', { x: L - 8, y: sy(v) + 4, 'text-anchor': 'end' }); t.textContent = +v.toFixed(1); axis.append(t);
  });
  const xl = svg('text', { x: L + pw / 2, y: H - 10, 'text-anchor': 'middle', 'font-size': 13 });
  xl.textContent = 'particle density (g/cm³)';
  const yl = svg('text', { x: 16, y: T + ph / 2, 'text-anchor': 'middle', 'font-size': 13, transform: `rotate(-90 16 ${T + ph / 2})` });
  yl.textContent = 'particle diameter (µm)';
  axis.append(xl, yl);

  // Colour bar with the threshold marked.
  const bx = W - R + 26, bw = 16;
  axis.append(svg('rect', { x: bx, y: T, width: bw, height: ph, fill: 'url(#bar)', stroke: '#57606a' }));
  const ticks = [];
  for (let v = lo; v <= hi + 1e-4; v += (hi - lo) > 0.5 ? 0.2 : 0.1) ticks.push(+v.toFixed(1));
  for (const v of ticks) {
    const yy = T + ph - ((v - lo) / (hi - lo)) * ph;
    axis.append(svg('line', { x1: bx + bw, x2: bx + bw + 4, y1: yy, y2: yy, stroke: '#57606a' }));
    const t = svg('text', { x: bx + bw + 7, y: yy + 4 }); t.textContent = v.toFixed(1); axis.append(t);
  }
  const ty = T + ph - ((Math.max(lo, Math.min(hi, threshold)) - lo) / (hi - lo)) * ph;
  axis.append(svg('line', { x1: bx - 4, x2: bx + bw + 4, y1: ty, y2: ty, stroke: '#111', 'stroke-width': 2, 'stroke-dasharray': '4 2' }));
  const bl = svg('text', { x: bx - 6, y: T + ph + 18, 'font-size': 12 }); bl.textContent = 'η';
  const miss = svg('rect', { x: bx, y: T + ph + 26, width: bw, height: 12, fill: 'url(#missing)', stroke: '#57606a' });
  const mt = svg('text', { x: bx + bw + 5, y: T + ph + 36, 'font-size': 11 }); mt.textContent = 'missing';
  axis.append(bl, miss, mt);
  s.append(axis);

  // The query: a ring with a cross, clamped to the frame (and said so) when it lies outside the map.
  if (isNum(query.density) && isNum(query.diameter)) {
    const inside = query.density >= ex[0] && query.density <= ex[ex.length - 1] &&
      query.diameter >= ey[0] && query.diameter <= ey[ey.length - 1];
    const qx = Math.max(L, Math.min(L + pw, sx(query.density))), qy = Math.max(T, Math.min(T + ph, sy(query.diameter)));
    const mk = svg('g', { class: 'query', 'data-inside': inside ? '1' : '0' });
    mk.append(svg('circle', { cx: qx, cy: qy, r: 9, fill: 'none', stroke: '#fff', 'stroke-width': 5 }));
    mk.append(svg('circle', { cx: qx, cy: qy, r: 9, fill: 'none', stroke: '#d6336c', 'stroke-width': 2.5 }));
    mk.append(svg('path', { d: `M${qx - 14},${qy}h8m12,0h8M${qx},${qy - 14}v8m0,12v8`, stroke: '#d6336c', 'stroke-width': 2 }));
    const t = svg('text', { x: qx + 13, y: qy - 11, 'font-size': 12, fill: '#111', stroke: '#fff', 'stroke-width': 3, 'paint-order': 'stroke' });
    t.textContent = inside ? `query${isNum(query.eta) ? ` η=${query.eta.toFixed(2)}` : ''}` : 'query (outside the map)';
    mk.append(t);
    s.append(mk);
  }

  const box = $('map');
  const tip = el('div', { class: 'tip', hidden: '' });
  box.replaceChildren(s, tip);
  box.hidden = false;
  $('map-keys').hidden = false;

  // Hover and keyboard both drive one readout; the tooltip follows the pointer or the cursor cell.
  let cursor = null;
  const describe = (i, j) => {
    const e = grid.eta[i][j];
    return `ρ = ${grid.x[i]} g/cm³, d = ${grid.y[j]} µm: ` +
      (isNum(e) ? `η = ${e.toFixed(3)} (${e > threshold ? 'deposit' : 'rebound'})` : 'missing — not computed');
  };
  const show = (i, j, viaKey) => {
    if (cursor) cursor.classList.remove('cursor');
    cursor = cellAt[i][j];
    cursor.classList.add('cursor');
    const text = describe(i, j);
    $('map-readout').textContent = text;
    tip.textContent = text;
    const br = box.getBoundingClientRect(), cr = cursor.getBoundingClientRect();
    tip.style.left = `${cr.left - br.left + cr.width / 2}px`;
    tip.style.top = `${cr.top - br.top}px`;
    tip.hidden = false;
    tip.dataset.via = viaKey ? 'key' : 'pointer';
  };
  cells.addEventListener('mouseover', (ev) => {
    const c = ev.target.closest('.cell');
    if (c) show(+c.dataset.i, +c.dataset.j, false);
  });
  s.addEventListener('mouseleave', () => { tip.hidden = true; });
  s.addEventListener('blur', () => { tip.hidden = true; });
  s.addEventListener('keydown', (ev) => {
    const moves = { ArrowLeft: [-1, 0], ArrowRight: [1, 0], ArrowUp: [0, 1], ArrowDown: [0, -1] };
    const mv = moves[ev.key];
    if (!mv && ev.key !== 'Home') return;
    ev.preventDefault();
    let i = cursor ? +cursor.dataset.i : 0, j = cursor ? +cursor.dataset.j : 0;
    if (mv && cursor) { i = Math.max(0, Math.min(grid.x.length - 1, i + mv[0])); j = Math.max(0, Math.min(grid.y.length - 1, j + mv[1])); }
    show(i, j, true);
  });
  s.addEventListener('focus', () => { if (!cursor) show(0, 0, true); });
  return { segments: segs.length, known: known.length, above: known.filter((e) => e > threshold).length };
}

/* ---------- start ---------- */

async function loadVersion() {
  try {
    const { resp, body } = await fetchJson('/v1/version');
    if (resp.ok && body) $('version').textContent =
      `${body.name || 'polydep'} ${body.version || ''} · solver ${body.solver_model_version || '?'} · ${body.git_revision || ''}`;
  } catch (e) { /* the page works without it */ }
}

function resetForm() {
  writeForm(DEFAULTS);
  clearErrors();
  history.pushState(null, '', location.pathname);
}

async function copyLink() {
  const q = readForm();
  const url = `${location.origin}${location.pathname}?${toParams(q)}`;
  history.replaceState(q, '', url);
  try { await navigator.clipboard.writeText(url); $('copy-link').textContent = 'Link copied'; }
  catch (e) { $('copy-link').textContent = 'Link is in the address bar'; }
  setTimeout(() => { $('copy-link').textContent = 'Copy link'; }, 2500);
}

async function main() {
  writeForm(DEFAULTS);
  for (const name of RADIOS)
    for (const r of document.querySelectorAll(`input[name="${name}"]`)) r.addEventListener('change', syncVisibility);
  $('mode').addEventListener('change', syncVisibility);
  $('substrate').addEventListener('change', substrateTitle);
  // Picking a material shows its density in the density box, a handy starting point for "density".
  $('material').addEventListener('change', () => {
    const d = particleDensity($('material').value);
    if (isNum(d)) $('density').value = String(d);
  });
  for (const i of document.querySelectorAll('[data-field]')) i.addEventListener('input', () => {
    i.removeAttribute('aria-invalid');
    const box = $(`${i.id}-err`);
    if (box) box.textContent = '';
  });
  $('query').addEventListener('submit', (ev) => { ev.preventDefault(); submit(true); });
  $('cancel').addEventListener('click', cancelJob);
  $('reset').addEventListener('click', resetForm);
  $('copy-link').addEventListener('click', copyLink);
  window.addEventListener('popstate', () => {
    writeForm(Object.assign({}, DEFAULTS, fromParams(new URLSearchParams(location.search))));
    if (location.search) submit(false);
  });
  loadVersion();
  await loadMaterials();
  const fromUrl = fromParams(new URLSearchParams(location.search));
  writeForm(Object.assign({}, DEFAULTS, fromUrl));
  document.body.dataset.ready = '1';
  if (Object.keys(fromUrl).length) submit(false); // a shared link reproduces its query
}

main();
