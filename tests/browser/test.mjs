// Browser tests of polydep's web page, against a real polydepd (started by run.sh), in Debian's Chromium
// driven by playwright-core. Usage: node test.mjs BASE_URL SCRATCH_DIR. Ends with "chromium: N passed, N failed"
// (run.sh adds it to the Firefox run's and prints the total).
//
// Two kinds of test: "real" ones talk to the daemon's own API (the page as a user sees it), and "page"
// ones replace one API answer with a known document (page.route) to check the drawing and the job
// polling against values worked out by hand.
import { chromium } from 'playwright-core';
import fs from 'node:fs';
import path from 'node:path';

const BASE = process.argv[2];
const SCRATCH = process.argv[3] || fs.mkdtempSync('/tmp/pd-browser-');
const CHROMIUM = process.env.PD_CHROMIUM || '/usr/bin/chromium';
const SCREENSHOT = process.env.PD_SCREENSHOT || '';
const SOLVE_TIMEOUT_MS = Number(process.env.PD_BROWSER_SOLVE_TIMEOUT_MS || 240000);
const FLAGS = ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
  '--disable-background-networking', '--disable-component-update', '--disable-sync'];

const tests = [];
const test = (name, fn) => tests.push({ name, fn });
function expect(cond, what) { if (!cond) throw new Error(what); }
function near(got, want, tol, what) {
  if (!(Math.abs(got - want) <= tol)) throw new Error(`${what}: expected ${want} ± ${tol}, got ${got}`);
}

async function api(method, p, body) {
  const r = await fetch(BASE + p, {
    method, headers: body ? { 'Content-Type': 'application/json' } : {}, body: body ? JSON.stringify(body) : undefined,
  });
  const text = await r.text();
  let json = null;
  try { json = JSON.parse(text); } catch (e) { /* not JSON */ }
  return { status: r.status, headers: r.headers, text, json };
}
// Does the daemon answer predictions yet? (A 404 for the route means the API is not in this build.)
async function hasRoute(method, p, body) {
  const r = await api(method, p, body);
  return !(r.status === 404 && r.json && /no resource/.test(r.json.detail || ''));
}

let ctx;
async function freshPage(viewport = { width: 1366, height: 900 }) {
  const page = await ctx.newPage();
  await page.setViewportSize(viewport);
  page.problems = [];
  page.on('pageerror', (e) => page.problems.push(`page error: ${e.message}`));
  page.on('console', (m) => { if (m.type() === 'error' && !/status of 4\d\d|404|422|400/.test(m.text())) page.problems.push(`console: ${m.text()}`); });
  page.on('request', (req) => {
    const u = new URL(req.url());
    if (!['127.0.0.1', 'localhost'].includes(u.hostname) && u.protocol !== 'data:')
      page.problems.push(`request off the machine: ${req.url()}`);
  });
  return page;
}
async function ready(page, url = '/') {
  await page.goto(BASE + url);
  await page.waitForFunction(() => document.body.dataset.ready === '1', null, { timeout: 10000 });
}

/* ---------------- static serving and loading ---------------- */

test('page: /, /app.js, /style.css are served with their content types and a strict CSP', async () => {
  const want = { '/': 'text/html', '/app.js': 'text/javascript', '/style.css': 'text/css' };
  for (const [p, type] of Object.entries(want)) {
    const r = await api('GET', p);
    expect(r.status === 200, `${p}: status ${r.status}`);
    expect((r.headers.get('content-type') || '').startsWith(type), `${p}: content type ${r.headers.get('content-type')}`);
    expect(/default-src 'self'/.test(r.headers.get('content-security-policy') || ''), `${p}: no CSP`);
  }
  const html = (await api('GET', '/')).text;
  expect(!/https?:\/\//.test(html.replace(/<a [^>]*>/g, '')), 'index.html names an external resource');
  const etag = (await api('GET', '/app.js')).headers.get('etag');
  const again = await fetch(BASE + '/app.js', { headers: { 'If-None-Match': etag } });
  expect(again.status === 304, `If-None-Match with the ETag: want 304, got ${again.status}`);
});

test('page: loads with no script error and no request off the machine; defaults are Cu on PA6, 30 um, 300 m/s', async () => {
  const page = await freshPage();
  await ready(page);
  expect(await page.inputValue('#substrate') === 'pa6', 'substrate default');
  expect(await page.inputValue('#material') === 'Cu', 'material default');
  expect(await page.inputValue('#diameter') === '30', 'diameter default');
  expect(await page.inputValue('#velocity') === '300', 'velocity default');
  expect(await page.inputValue('#mode') === 'auto', 'mode default');
  expect(await page.isVisible('#diameter') && !(await page.isVisible('#d50')), 'one diameter shown, PSD hidden');
  expect(page.problems.length === 0, page.problems.join('; '));
  await page.close();
});

test('form: the materials list comes from /v1/materials, or the built-in presets when it does not answer', async () => {
  const page = await freshPage();
  await ready(page);
  const opts = await page.$$eval('#material option', (os) => os.map((o) => o.value));
  const source = await page.evaluate(() => document.body.dataset.materials);
  const r = await api('GET', '/v1/materials');
  if (r.status === 200) {
    expect(source === 'api', `the API answered /v1/materials but the page used ${source}`);
    const text = r.text;
    for (const o of opts) expect(text.includes(`"${o}"`), `option ${o} is not in the API's list`);
  } else {
    expect(source === 'fallback', `no /v1/materials (HTTP ${r.status}) but the page says ${source}`);
    for (const m of ['Cu', 'Sn', 'Al', 'Zn', 'Ni', 'Ti', 'Ag', 'Fe', 'W', 'Mg'])
      expect(opts.includes(m), `built-in list lacks ${m}`);
  }
  expect(opts.includes('Cu') && opts.includes('Sn'), 'Cu and Sn (the paper\'s powders) are offered');
  // The list with the API unreachable: the built-in presets.
  await page.route('**/v1/materials', (route) => route.fulfill({ status: 503, body: '' }));
  await ready(page);
  expect(await page.evaluate(() => document.body.dataset.materials) === 'fallback', 'fallback not used on 503');
  expect((await page.$$eval('#material option', (os) => os.length)) === 10, 'fallback has the 10 presets');
  await page.close();
});

test('url: a link fills the form (density, PSD, spray settings, mode)', async () => {
  const page = await freshPage();
  // Keep the auto-submit of a shared link from reaching the solver: this test is about the form only.
  await page.route('**/v1/predict', (route) => route.fulfill({ status: 503, headers: { 'Retry-After': '30' }, body: '' }));
  await ready(page, '/?substrate=pa6&density_g_cm3=5.5&d10_um=18&d50_um=27&d90_um=39' +
    '&gas=nitrogen&pressure_mpa=0.6&temperature_c=200&nozzle=generic-high-pressure&standoff_mm=25&mode=cached');
  expect(await page.isChecked('input[name=particle_by][value=density]'), 'density radio not checked');
  expect(await page.inputValue('#density') === '5.5', 'density');
  expect(await page.isChecked('input[name=size_by][value=psd]'), 'PSD radio not checked');
  expect(await page.inputValue('#d10') === '18' && await page.inputValue('#d50') === '27' &&
    await page.inputValue('#d90') === '39', 'D10/D50/D90');
  expect(await page.isChecked('input[name=velocity_by][value=process]'), 'spray settings radio not checked');
  expect(await page.inputValue('#gas') === 'nitrogen' && await page.inputValue('#pressure') === '0.6' &&
    await page.inputValue('#temperature') === '200' && await page.inputValue('#nozzle') === 'generic-high-pressure' &&
    await page.inputValue('#standoff') === '25', 'spray settings');
  expect(await page.inputValue('#mode') === 'cached', 'mode');
  expect(!(await page.isVisible('#diameter')) && await page.isVisible('#d50'), 'PSD inputs shown, diameter hidden');
  // The link also started the query (a shared link reproduces the answer, not only the form).
  await page.waitForFunction(() => document.body.dataset.busy === '1', null, { timeout: 5000 });
  await page.close();
});

test('url: submitting puts exactly the query into the URL; reloading that URL reproduces it; Back restores', async () => {
  const page = await freshPage();
  const bodies = [];
  await page.route('**/v1/predict', async (route) => {
    bodies.push(JSON.parse(route.request().postData()));
    await route.fulfill({ status: 422, contentType: 'application/problem+json',
      body: JSON.stringify({ type: 'about:blank', title: 'Unprocessable Content', status: 422, detail: 'stub', field: 'body' }) });
  });
  await ready(page);
  await page.check('input[name=particle_by][value=density]');
  await page.fill('#density', '4.5');
  await page.fill('#diameter', '42');
  await page.fill('#velocity', '350');
  await page.selectOption('#mode', 'exact');
  await page.click('#submit');
  await page.waitForFunction(() => document.body.dataset.state === 'error');
  const q = new URL(page.url()).searchParams;
  expect(q.get('density_g_cm3') === '4.5' && q.get('diameter_um') === '42' && q.get('velocity_m_s') === '350' &&
    q.get('mode') === 'exact' && q.get('substrate') === 'pa6', `URL ${page.url()}`);
  expect(!q.has('material') && !q.has('d50_um') && !q.has('pressure_mpa'), `unused inputs in the URL: ${page.url()}`);
  const b = bodies[0];
  expect(b && b.particle.density_g_cm3 === 4.5 && b.diameter_um === 42 && b.velocity_m_s === 350 && b.mode === 'exact' &&
    b.substrate === 'pa6' && !('material' in b.particle) && !('psd' in b), `request body ${JSON.stringify(b)}`);
  const shared = page.url();
  const page2 = await freshPage();
  await page2.route('**/v1/predict', (route) => route.fulfill({ status: 503, headers: { 'Retry-After': '30' }, body: '' }));
  await page2.goto(shared);
  await page2.waitForFunction(() => document.body.dataset.ready === '1');
  expect(await page2.inputValue('#density') === '4.5' && await page2.inputValue('#diameter') === '42' &&
    await page2.inputValue('#velocity') === '350' && await page2.inputValue('#mode') === 'exact', 'reloaded link');
  await page2.close();
  await page.fill('#velocity', '250');
  await page.click('#submit');
  await page.waitForFunction(() => new URL(location.href).searchParams.get('velocity_m_s') === '250');
  await page.goBack();
  await page.waitForFunction(() => document.getElementById('velocity').value === '350', null, { timeout: 5000 });
  await page.close();
});

test('keyboard: Tab reaches every input and Predict; Enter submits; arrow keys walk the map', async () => {
  const page = await freshPage();
  let posted = 0;
  await page.route('**/v1/predict', (route) => { posted++; return route.fulfill({ status: 200, contentType: 'application/json', body: JSON.stringify(fakeResult(0.9)) }); });
  await page.route('**/v1/maps/**', (route) => route.fulfill({ status: 200, contentType: 'application/json', body: JSON.stringify(fakeMap()) }));
  await ready(page);
  const seen = new Set();
  await page.focus('#substrate');
  for (let i = 0; i < 40; i++) {
    seen.add(await page.evaluate(() => document.activeElement.id || document.activeElement.name || document.activeElement.tagName));
    await page.keyboard.press('Tab');
  }
  for (const id of ['substrate', 'material', 'diameter', 'velocity', 'mode', 'submit'])
    expect(seen.has(id), `Tab never reached #${id} (reached: ${[...seen].join(', ')})`);
  await page.focus('#velocity');
  await page.keyboard.press('Enter');
  await page.waitForFunction(() => document.body.dataset.map === 'drawn');
  expect(posted === 1, `Enter posted ${posted} queries`);
  await page.focus('#map-svg');
  await page.keyboard.press('ArrowRight');
  await page.keyboard.press('ArrowUp');
  const readout = await page.textContent('#map-readout');
  // Cursor starts at cell (0,0) on focus; right then up is density 4, diameter 20 (the fake map below).
  expect(/ρ = 4 g\/cm³, d = 20 µm: η = 0\.400 \(rebound\)/.test(readout), `readout after arrows: ${readout}`);
  await page.close();
});

/* ---------------- drawing and polling against known documents ---------------- */

// eta = 0.1 * density - 0.1 + 0.01 * (diameter - 10), so eta = 0.8 where density = 9 - 0.1 * (diameter - 10).
function fakeMap() {
  const densities = [2, 4, 6, 8, 10, 12], diameters = [10, 20, 30, 40, 50];
  const eta = densities.map((r) => diameters.map((d) => +(0.1 * r - 0.1 + 0.01 * (d - 10)).toFixed(4)));
  eta[0][4] = null; // one missing cell: density 2, diameter 50
  return { substrate: 'pa6', velocity_m_s: 300, eta_threshold: 0.8, densities_g_cm3: densities, diameters_um: diameters, eta };
}
function fakeResult(eta) {
  return {
    eta, verdict: eta > 0.8 ? 'deposit' : 'rebound', deposition_probability: 0.75, coverage_pct: 63.2,
    rebound_velocity_m_s: 300 * Math.sqrt(1 - eta), source: 'solver', warnings: ['density outside the validated range'],
    inputs: { substrate: 'pa6', particle: { material: 'Cu', density_g_cm3: 8.96 }, diameter_um: 30, velocity_m_s: 300 },
    model: { solver_version: 'test', failure_strain: 1.0, friction: 0.25, mesh_level: 1 },
    details: { penetration_um: 12.5, crater_diameter_um: 28.1, contact_time_s: 1.2e-7, energy: { kinetic_j: 1e-6, plastic_j: 2e-6 } },
  };
}

test('map: cells, the missing cell, the 0.8 contour, the query marker and hover, from a known grid', async () => {
  const page = await freshPage();
  await page.route('**/v1/predict', (route) => route.fulfill({ status: 200, contentType: 'application/json', body: JSON.stringify(fakeResult(0.86)) }));
  await page.route('**/v1/maps/**', (route) => route.fulfill({ status: 200, contentType: 'application/json', body: JSON.stringify(fakeMap()) }));
  await ready(page);
  await page.click('#submit');
  await page.waitForFunction(() => document.body.dataset.map === 'drawn');
  expect(await page.$$eval('#map .cell', (c) => c.length) === 30, 'want 6 x 5 cells');
  const missing = await page.$$eval('#map .cell.missing', (c) => c.map((x) => [x.dataset.i, x.dataset.j, x.getAttribute('fill')]));
  expect(missing.length === 1 && missing[0][0] === '0' && missing[0][1] === '4' && missing[0][2] === 'url(#missing)',
    `missing cells: ${JSON.stringify(missing)}`);
  // The contour crosses diameter 30 um at density 7: check the path's points against the axes' scale.
  const geo = await page.evaluate(() => {
    const cells = [...document.querySelectorAll('#map .cell')];
    const c = (i, j) => cells.find((x) => x.dataset.i === String(i) && x.dataset.j === String(j));
    const cx = (r) => +r.getAttribute('x') + +r.getAttribute('width') / 2, cy = (r) => +r.getAttribute('y') + +r.getAttribute('height') / 2;
    const d = document.querySelector('#map .contour').getAttribute('d');
    const pts = [...d.matchAll(/[ML](-?[\d.]+),(-?[\d.]+)/g)].map((m) => [+m[1], +m[2]]);
    const q = document.querySelector('#map .query circle');
    return { x6: cx(c(2, 0)), x8: cx(c(3, 0)), y20: cy(c(0, 1)), y30: cy(c(0, 2)), y40: cy(c(0, 3)), pts,
      qx: +q.getAttribute('cx'), qy: +q.getAttribute('cy'), inside: document.querySelector('#map .query').dataset.inside };
  });
  const dens = (x) => 6 + 2 * (x - geo.x6) / (geo.x8 - geo.x6), diam = (y) => 20 + 10 * (y - geo.y20) / (geo.y30 - geo.y20);
  expect(geo.pts.length >= 4, `contour has ${geo.pts.length} points`);
  for (const [x, y] of geo.pts) near(dens(x), 9 - 0.1 * (diam(y) - 10), 0.05, `contour point at d=${diam(y).toFixed(1)} um`);
  near(dens(geo.qx), 8.96, 0.02, 'query marker density');
  near(diam(geo.qy), 30, 0.05, 'query marker diameter');
  expect(geo.inside === '1', 'query marked as outside');
  // Hover: a computed cell and the missing one.
  await page.hover('#map .cell[data-i="3"][data-j="2"]');
  let tip = await page.textContent('#map .tip');
  expect(/ρ = 8 g\/cm³, d = 30 µm: η = 0\.900 \(deposit\)/.test(tip), `hover tip: ${tip}`);
  await page.hover('#map .cell[data-i="0"][data-j="4"]');
  tip = await page.textContent('#map .tip');
  expect(/missing/.test(tip), `hover on the missing cell: ${tip}`);
  expect(page.problems.length === 0, page.problems.join('; '));
  await page.close();
});

// eta rises 0.1 per 50 m/s from 0.6 at 200 m/s, so it reaches 0.8 at 300 m/s; the plot maps velocity over
// [200, 350] onto x = 50..450 and eta over [0.4, 1.0] onto y = 220..20 (critvel.js CV_PLOT).
function fakeCritical() {
  return {
    substrate: 'pa6', particle: { material: 'Cu', density_g_cm3: 8.96 }, eta_threshold: 0.8, diameter_um: 30,
    outcome: 'found', critical_velocity_m_s: 300, bracket_m_s: [299.5, 300], interval_m_s: [295, 305], source: 'interpolated',
    evaluations: [{ velocity_m_s: 200, eta: 0.6 }, { velocity_m_s: 250, eta: 0.7 }, { velocity_m_s: 300, eta: 0.8 },
      { velocity_m_s: 350, eta: 0.9 }, { velocity_m_s: 320, eta: 0.84 }],
    warnings: [],
  };
}

test('critical velocity: eta against velocity with the threshold and v_cr marked, and the window image from the API', async () => {
  const page = await freshPage();
  await page.route('**/v1/predict', (route) => route.fulfill({ status: 200, contentType: 'application/json', body: JSON.stringify(fakeResult(0.86)) }));
  await page.route('**/v1/maps/**', (route) => route.fulfill({ status: 200, contentType: 'application/json', body: JSON.stringify(fakeMap()) }));
  await page.route('**/v1/critical-velocity', (route) => route.fulfill({ status: 200, contentType: 'application/json', body: JSON.stringify(fakeCritical()) }));
  await ready(page);
  await page.click('#submit');
  await page.waitForFunction(() => document.body.dataset.crit === 'drawn');
  const g = await page.evaluate(() => {
    const line = document.querySelector('#crit-plot .eta-line').getAttribute('points').trim().split(/\s+/).map((p) => p.split(',').map(Number));
    const thr = document.querySelector('#crit-plot .threshold'), vcr = document.querySelector('#crit-plot .vcr');
    return { line, thrY: +thr.getAttribute('y1'), vcrX: +vcr.getAttribute('x1'), status: document.getElementById('crit-status').textContent };
  });
  expect(g.line.length === 5, `polyline has ${g.line.length} points, want 5`);
  const xs = g.line.map((p) => p[0]);
  expect(xs.every((x, i) => i === 0 || x > xs[i - 1]), `points not in velocity order: ${xs}`);
  near(g.line[0][0], 50, 0.01, 'x of 200 m/s');
  near(g.line[0][1], 220 - (0.2 / 0.6) * 200, 0.01, 'y of eta 0.6');
  near(g.thrY, 220 - (0.4 / 0.6) * 200, 0.01, 'threshold line at eta 0.8');
  near(g.vcrX, 50 + (100 / 150) * 400, 0.01, 'v_cr line at 300 m/s');
  expect(/Critical velocity 300 m\/s \(between 295 and 305 m\/s\)/.test(g.status), `status: ${g.status}`);
  // The window is the daemon's own SVG (its empty cache gives missing rows, still an image).
  await page.waitForFunction(() => { const i = document.getElementById('window-img'); return i.complete && i.naturalWidth > 0; });
  const img = await page.evaluate(() => { const i = document.getElementById('window-img'); return { src: i.getAttribute('src'), w: i.naturalWidth, hidden: i.hidden }; });
  expect(img.src === '/v1/window/pa6?material=Cu&format=svg' && img.w === 640 && !img.hidden, `window image: ${JSON.stringify(img)}`);
  expect(page.problems.length === 0, page.problems.join('; '));
  await page.close();
});

test('critical velocity (real API): not cached, the page offers to solve; the click follows the job, then draws', async () => {
  const page = await freshPage();
  await page.route('**/v1/predict', (route) => route.fulfill({ status: 200, contentType: 'application/json', body: JSON.stringify(fakeResult(0.86)) }));
  await page.route('**/v1/maps/**', (route) => route.fulfill({ status: 200, contentType: 'application/json', body: JSON.stringify(fakeMap()) }));
  await ready(page);
  // Sn 25 um, so its samples do not pre-fill the point the real predict test below expects to miss (Cu 30 um)
  await page.selectOption('#material', 'Sn');
  await page.fill('#diameter', '25');
  const posted = [];
  page.on('request', (req) => { if (req.url().endsWith('/v1/critical-velocity')) posted.push(req.postData()); });
  await page.click('#submit');
  await page.waitForFunction(() => document.body.dataset.crit === 'none');
  const before = await page.textContent('#crit-status');
  expect(/No critical velocity: .*POST \/v1\/maps/.test(before) && await page.isVisible('#crit-solve'), `before: ${before}`);
  await page.click('#crit-solve');
  await page.waitForFunction(() => document.body.dataset.crit === 'drawn', null, { timeout: SOLVE_TIMEOUT_MS });
  const st = await page.textContent('#crit-status');
  const drawn = await page.evaluate(() => document.body.dataset.crit);
  const pts = await page.$$eval('#crit-plot .eta-point', (c) => c.length);
  // five solved samples (200..400 m/s) and the Brent points between them
  const modes = posted.map((b) => JSON.parse(b || '{}').mode).join(',');
  const first = JSON.parse(posted[0] || '{}');
  expect(first.diameter_um === 25 && first.particle && first.particle.material === 'Sn', `posted ${posted[0]}`);
  expect(modes === 'cached,auto,cached', `POST modes: ${modes} (want cached, then auto on the click, then cached)`);
  expect(drawn === 'drawn' && /Critical velocity \d+ m\/s/.test(st) && pts >= 4, `status: ${st} (${drawn}, ${pts} points)`);
  expect(page.problems.length === 0, page.problems.join('; '));
  await page.close();
});

test('job: a 202 shows progress from polling /v1/jobs/{id}, the page stays usable, then the result appears', async () => {
  const page = await freshPage();
  let polls = 0;
  await page.route('**/v1/predict', (route) => route.fulfill({ status: 202, contentType: 'application/json',
    headers: { Location: '/v1/jobs/j42' }, body: JSON.stringify({ job_id: 'j42', state: 'queued', progress: 0 }) }));
  await page.route('**/v1/jobs/j42', (route) => {
    polls++;
    const body = polls < 4 ? { id: 'j42', state: 'running', progress: polls / 4 }
      : { id: 'j42', state: 'done', progress: 1, result: fakeResult(0.42) };
    return route.fulfill({ status: 200, contentType: 'application/json', body: JSON.stringify(body) });
  });
  await page.route('**/v1/maps/**', (route) => route.fulfill({ status: 404, contentType: 'application/problem+json',
    body: JSON.stringify({ status: 404, title: 'Not Found', detail: 'no map at 300 m/s yet' }) }));
  await ready(page);
  await page.click('#submit');
  await page.waitForFunction(() => document.getElementById('progress-bar').value >= 0.5 &&
    !document.getElementById('progress').hidden, null, { timeout: 10000 });
  expect(/Job running/.test(await page.textContent('#progress-text')), 'progress text');
  // Not frozen: the form still takes input while the job runs.
  await page.fill('#diameter', '31');
  expect(await page.inputValue('#diameter') === '31', 'form did not take input during the job');
  await page.waitForFunction(() => document.body.dataset.state === 'done', null, { timeout: 15000 });
  expect(await page.isHidden('#progress'), 'progress still shown after the result');
  expect(await page.getAttribute('#verdict', 'data-verdict') === 'rebound', 'verdict');
  expect(/Rebounds/.test(await page.textContent('#verdict')), 'verdict wording');
  expect(await page.textContent('#r-eta') === '0.420', 'eta shown');
  expect(/no map at 300 m\/s yet/.test(await page.textContent('#map-status')), 'map 404 detail shown');
  expect(polls >= 4, `polled ${polls} times`);
  // A later query that fails must not leave this answer on screen as if it were the new one's.
  await page.route('**/v1/predict', (route) => route.fulfill({ status: 422, contentType: 'application/problem+json',
    body: JSON.stringify({ status: 422, title: 'Unprocessable Content', detail: 'must be in [1, 200], got 500', field: 'diameter_um' }) }));
  await page.fill('#diameter', '500');
  await page.click('#submit');
  await page.waitForFunction(() => document.body.dataset.state === 'error');
  expect(await page.isHidden('#verdict') && await page.isHidden('#numbers'), 'the old verdict stays after a failed query');
  expect(/No result/.test(await page.textContent('#result-empty')), 'no "no result" note');
  expect(await page.textContent('#diameter-err') === 'must be in [1, 200], got 500', 'field error');
  await page.close();
});

test('job: Cancel stops polling and sends DELETE /v1/jobs/{id}', async () => {
  const page = await freshPage();
  let deleted = 0;
  await page.route('**/v1/predict', (route) => route.fulfill({ status: 202, headers: { Location: '/v1/jobs/j7' },
    contentType: 'application/json', body: '{"job_id":"j7","state":"queued"}' }));
  await page.route('**/v1/jobs/j7', (route) => {
    if (route.request().method() === 'DELETE') { deleted++; return route.fulfill({ status: 204, body: '' }); }
    return route.fulfill({ status: 200, contentType: 'application/json', body: '{"id":"j7","state":"running","progress":0.1}' });
  });
  await ready(page);
  await page.click('#submit');
  await page.waitForSelector('#progress:not([hidden])');
  await page.click('#cancel');
  await page.waitForFunction(() => document.body.dataset.state === 'cancelled');
  await page.waitForTimeout(300);
  expect(deleted === 1, `DELETE sent ${deleted} times`);
  expect(await page.isHidden('#progress') && !(await page.isDisabled('#submit')), 'page not usable after cancel');
  await page.close();
});

test('layout: no horizontal scrolling at laptop (1366), tablet landscape (1024) and portrait (768) widths', async () => {
  for (const [width, height] of [[1366, 768], [1024, 768], [768, 1024]]) {
    const page = await freshPage({ width, height });
    await page.route('**/v1/predict', (route) => route.fulfill({ status: 200, contentType: 'application/json', body: JSON.stringify(fakeResult(0.86)) }));
    await page.route('**/v1/maps/**', (route) => route.fulfill({ status: 200, contentType: 'application/json', body: JSON.stringify(fakeMap()) }));
    await ready(page);
    await page.click('#submit');
    await page.waitForFunction(() => document.body.dataset.map === 'drawn');
    const over = await page.evaluate(() => document.documentElement.scrollWidth - document.documentElement.clientWidth);
    expect(over <= 0, `${width}px wide: page scrolls sideways by ${over}px`);
    const mapW = await page.evaluate(() => document.getElementById('map-svg').getBoundingClientRect().width);
    expect(mapW >= 300, `${width}px wide: map only ${mapW}px wide`);
    await page.close();
  }
});

/* ---------------- against the real API ---------------- */

const QUERY = { substrate: 'pa6', particle: { material: 'Cu' }, diameter_um: 30, velocity_m_s: 300 };

// Solve a few points of the 300 m/s map through the batch API (the whole grid for the screenshot), and wait
// until the map has them, so the page's map can be checked cell by cell against the API's.
async function seedMap() {
  const dens = SCREENSHOT ? [2.95, 3.95, 4.95, 5.95, 6.95, 7.95, 8.95, 9.95, 10.95] : [7.95, 8.95, 9.95];
  const diam = SCREENSHOT ? [10, 15, 20, 25, 30, 35, 40, 45, 50] : [25, 30, 35];
  const queries = dens.flatMap((r) => diam.map((d) => [r, d]));
  // a precomputed grid (POST /v1/maps, bearer token from run.sh): the box interpolation may use
  const b = await fetch(BASE + '/v1/maps', { method: 'POST', headers: { 'Content-Type': 'application/json',
    Authorization: `Bearer ${process.env.PD_TOKEN || ''}` },
  body: JSON.stringify({ substrate: 'pa6', velocities_m_s: [300], densities_g_cm3: dens, diameters_um: diam }) });
  expect(b.status === 202, `POST /v1/maps: ${b.status} ${(await b.text()).slice(0, 200)}`);
  const t0 = Date.now();
  for (;;) {
    const m = await api('GET', '/v1/maps/pa6?velocity_m_s=300&format=json');
    expect(m.status === 200, `map: ${m.status} ${m.text.slice(0, 200)}`);
    const computed = m.json.eta.flat().filter((x) => typeof x === 'number').length;
    if (computed >= queries.length) return m.json;
    expect(Date.now() - t0 < SOLVE_TIMEOUT_MS, `map has ${computed} of ${queries.length} seeded points after ${SOLVE_TIMEOUT_MS} ms`);
    await new Promise((res) => setTimeout(res, 500));
  }
}

test('predict (real API): fill the form (Cu, PA6, 30 um, 300 m/s), submit, follow the 202 job; verdict, numbers and map match the API', async () => {
  if (!(await hasRoute('POST', '/v1/predict', Object.assign({ mode: 'cached' }, QUERY))))
    return 'skip: this build has no POST /v1/predict';
  const map = await seedMap();
  const page = await freshPage({ width: 1366, height: 1000 });
  const seen = [];
  page.on('response', (resp) => { const u = new URL(resp.url()); seen.push(`${resp.request().method()} ${u.pathname} ${resp.status()}`); });
  // wait_s=0 in the URL: the daemon answers 202 at once, so the test goes through the job and its polling.
  await ready(page, '/?wait_s=0');
  await page.selectOption('#substrate', 'pa6');
  await page.check('input[name=particle_by][value=material]');
  await page.selectOption('#material', 'Cu');
  await page.fill('#diameter', '30');
  await page.fill('#velocity', '300');
  // exact: this very point, solved (auto would interpolate it from the seeded map cell around it)
  await page.selectOption('#mode', 'exact');
  await page.click('#submit');
  await page.waitForFunction(() => ['done', 'error', 'cancelled'].includes(document.body.dataset.state),
    null, { timeout: SOLVE_TIMEOUT_MS, polling: 250 });
  const formError = await page.textContent('#form-error');
  expect(await page.evaluate(() => document.body.dataset.state) === 'done', `no result: ${formError}`);
  expect(seen.includes('POST /v1/predict 202'), `no 202 from POST /v1/predict: ${seen.join(', ')}`);
  expect(seen.some((x) => /^GET \/v1\/jobs\/[0-9a-f]+ 200$/.test(x)), `the job was not polled: ${seen.join(', ')}`);
  // The same query again, now answered from the cache straight from the API: the page must show its numbers.
  const r = await api('POST', '/v1/predict', Object.assign({ mode: 'auto', wait_s: 60 }, QUERY));
  expect(r.status === 200 && r.json, `API answered ${r.status}: ${r.text.slice(0, 200)}`);
  const want = r.json;
  expect(want.eta >= 0 && want.eta <= 1, `eta out of [0,1]: ${want.eta}`);
  expect(await page.textContent('#r-eta') === want.eta.toFixed(3), `page eta ${await page.textContent('#r-eta')} vs API ${want.eta}`);
  const verdict = await page.getAttribute('#verdict', 'data-verdict');
  expect(verdict === want.verdict, `page verdict ${verdict} vs API ${want.verdict}`);
  const threshold = want.eta_threshold ?? 0.8;
  expect((want.eta > threshold) === (verdict === 'deposit'), `verdict ${verdict} for eta ${want.eta} and threshold ${threshold}`);
  const vtext = await page.textContent('#verdict');
  expect(verdict === 'deposit' ? /Deposits/.test(vtext) : /Rebounds/.test(vtext), `verdict wording: ${vtext}`);
  const bg = await page.$eval('#verdict', (e) => getComputedStyle(e).backgroundColor);
  expect(bg === (verdict === 'deposit' ? 'rgb(220, 245, 227)' : 'rgb(253, 226, 225)'), `verdict colour ${bg}`);
  expect(await page.textContent('#r-vr') === `${want.rebound_velocity_m_s.toFixed(1)} m/s`, 'rebound velocity shown');
  // eta = (Vin^2 - Vr^2) / Vin^2 (paper Eq. 4)
  near(want.eta, 1 - (want.rebound_velocity_m_s / 300) ** 2, 2e-3, 'API eta vs its rebound velocity');
  expect(await page.textContent('#r-prob') === `${(100 * want.deposition_probability).toFixed(1)} %`, 'probability shown');
  expect(await page.textContent('#r-coverage') ===
    (typeof want.coverage_pct === 'number' ? `${want.coverage_pct.toFixed(1)} %` : '—'), 'coverage shown');
  expect((await page.textContent('#r-source')).startsWith('solver'), `source: ${await page.textContent('#r-source')}`);
  expect(await page.isHidden('#progress'), 'progress still shown');
  // The map at 300 m/s, cell by cell: the API's eta[i_diameter][i_density] is the page's cell (density, diameter).
  await page.waitForFunction(() => document.body.dataset.map === 'drawn' || document.body.dataset.map === 'none',
    null, { timeout: 30000 });
  expect(await page.evaluate(() => document.body.dataset.map) === 'drawn', `map not drawn: ${await page.textContent('#map-status')}`);
  const m = (await api('GET', '/v1/maps/pa6?velocity_m_s=300&format=json')).json;
  const cells = await page.$$eval('#map .cell', (cs) => cs.map((c) => [+c.dataset.i, +c.dataset.j, c.dataset.eta]));
  expect(cells.length === m.densities_g_cm3.length * m.diameters_um.length, `${cells.length} cells drawn`);
  let computed = 0;
  for (const [i, j, e] of cells) {
    const apiEta = m.eta[j][i];
    if (apiEta === null) expect(e === 'missing', `cell ${m.densities_g_cm3[i]} g/cm3, ${m.diameters_um[j]} um: API null, page ${e}`);
    else { computed++; near(Number(e), apiEta, 1e-9, `cell ${m.densities_g_cm3[i]} g/cm3, ${m.diameters_um[j]} um`); }
  }
  expect(computed >= 9 && computed === m.points - m.missing, `${computed} computed cells, API says ${m.points - m.missing}`);
  const i895 = m.densities_g_cm3.indexOf(8.95), j30 = m.diameters_um.indexOf(30);
  await page.hover(`#map .cell[data-i="${i895}"][data-j="${j30}"]`);
  const tip = await page.textContent('#map .tip');
  expect(tip.includes(`η = ${m.eta[j30][i895].toFixed(3)}`) && tip.includes('8.95 g/cm³') && tip.includes('30 µm'), `hover: ${tip}`);
  const marker = await page.$('#map .query[data-inside="1"] circle');
  expect(marker, 'query not marked inside the map');
  // A point inside the seeded cells, in auto mode: interpolated, with its error estimate shown.
  await page.check('input[name=particle_by][value=density]');
  await page.fill('#density', '8.45');
  await page.fill('#diameter', '27');
  await page.selectOption('#mode', 'auto');
  await page.click('#submit');
  await page.waitForFunction(() => document.body.dataset.state === 'done' && document.getElementById('r-source').textContent.startsWith('interpolated'),
    null, { timeout: 30000 });
  const ip = await api('POST', '/v1/predict', { substrate: 'pa6', particle: { density_g_cm3: 8.45 }, diameter_um: 27, velocity_m_s: 300 });
  expect(ip.json.source === 'interpolated', `API source for 8.45/27: ${ip.json.source}`);
  expect(await page.textContent('#r-eta') === ip.json.eta.toFixed(3), 'interpolated eta shown');
  expect(await page.textContent('#r-source') === `interpolated ± ${ip.json.interpolation.error_estimate.toFixed(3)}`,
    `source with error: ${await page.textContent('#r-source')}`);
  if (SCREENSHOT) {
    // The picture for the docs: the paper's default query (Cu, 30 um, 300 m/s) over the full map.
    await page.goto(`${BASE}/?substrate=pa6&material=Cu&diameter_um=30&velocity_m_s=300&mode=auto`);
    await page.waitForFunction(() => document.body.dataset.map === 'drawn', null, { timeout: 30000 });
    await page.mouse.move(0, 0);
    await page.screenshot({ path: SCREENSHOT, fullPage: true });
  }
  expect(page.problems.length === 0, page.problems.join('; '));
  await page.close();
});

// A history worked out by hand: five instants over 40 ns, the particle's kinetic energy the largest (1 µJ at
// t = 0), so the energy plot maps t over [0, 40 ns] onto x = 60..360 and energy over [0, 1 µJ] onto y = 216..16
// (history.js H_PLOT); the crater's deepest node is 8 µm deep on the axis, the answer's max penetration 10 µm.
function fakeHistory() {
  const z = [0, 0, 0, 0, 0];
  return {
    result_id: '0123456789abcdef', inputs: { substrate: 'pa6', density_g_cm3: 8.96, diameter_um: 30, velocity_m_s: 300, mesh: 'coarse', cache_key: 'k' },
    energy: { t_s: [0, 10e-9, 20e-9, 30e-9, 40e-9], kinetic_particle_j: [1e-6, 0.5e-6, 0.1e-6, 0.2e-6, 0.3e-6], kinetic_substrate_j: z,
      strain_j: [0, 0.2e-6, 0.3e-6, 0.1e-6, 0.05e-6], plastic_j: [0, 0.3e-6, 0.6e-6, 0.6e-6, 0.6e-6], artificial_j: [0, 1e-9, 2e-9, 2e-9, 2e-9],
      viscous_j: z, friction_j: [0, 1e-8, 2e-8, 3e-8, 3e-8], contact_j: z, remap_j: z, total_j: [1e-6, 1e-6, 1e-6, 1e-6, 1e-6] },
    crater_profile: { r_m: [0, 5e-6, 10e-6, 15e-6, 20e-6, 60e-6], z_m: [-8e-6, -7e-6, -4e-6, -1e-6, 0.5e-6, 0] },
  };
}

test('history: the energy curves and the crater of a solved result, from its stored history', async () => {
  const page = await freshPage();
  const res = Object.assign(fakeResult(0.86), { result_id: '0123456789abcdef' });
  res.details = Object.assign({}, res.details, { max_penetration_m: 10e-6 });
  await page.route('**/v1/predict', (route) => route.fulfill({ status: 200, contentType: 'application/json', body: JSON.stringify(res) }));
  await page.route('**/v1/maps/**', (route) => route.fulfill({ status: 200, contentType: 'application/json', body: JSON.stringify(fakeMap()) }));
  const asked = [];
  await page.route('**/v1/results/*/history', (route) => { asked.push(new URL(route.request().url()).pathname); route.fulfill({ status: 200, contentType: 'application/json', body: JSON.stringify(fakeHistory()) }); });
  await ready(page);
  await page.click('#submit');
  await page.waitForFunction(() => document.body.dataset.hist === 'drawn');
  expect(asked.join() === '/v1/results/0123456789abcdef/history', `asked for ${asked.join()}`);
  const g = await page.evaluate(() => {
    const curves = [...document.querySelectorAll('#hist-energy .energy-curve')].map((c) => ({ name: c.dataset.name,
      pts: c.getAttribute('points').trim().split(/\s+/).map((p) => p.split(',').map(Number)) }));
    const labels = [...document.querySelectorAll('#hist-energy .energy-label')].map((t) => t.textContent);
    const deep = document.querySelector('#hist-crater .crater-deepest');
    return { curves, labels, deepX: +deep.getAttribute('cx'), deepY: +deep.getAttribute('cy'),
      deepLabel: document.querySelector('#hist-crater .crater-deepest-label').textContent,
      penLabel: document.querySelector('#hist-crater .max-pen-label').textContent,
      craterPts: document.querySelector('#hist-crater .crater-line').getAttribute('points').trim().split(/\s+/).length };
  });
  expect(g.curves.map((c) => c.name).join() === 'kinetic,plastic,strain,friction,artificial', `curves: ${g.curves.map((c) => c.name)}`);
  expect(g.labels.join() === 'kinetic,plastic,strain,friction,artificial', `labels: ${g.labels}`);
  expect(g.curves.every((c) => c.pts.length === 5), 'five instants per curve');
  near(g.curves[0].pts[0][0], 60, 0.01, 'x of t = 0');
  near(g.curves[0].pts[0][1], 16, 0.01, 'y of the initial kinetic energy (the largest)');
  near(g.curves[0].pts[4][0], 360, 0.01, 'x of t = 40 ns');
  near(g.curves[1].pts[2][1], 216 - 0.6 * 200, 0.01, 'y of plastic 0.6 µJ at 20 ns');
  // r up to 1.5 diameters (45 µm): five of the six nodes; z over [-11.5, 1.725] µm onto y = 216..16
  expect(g.craterPts === 5, `crater polyline has ${g.craterPts} points, want 5`);
  near(g.deepX, 60, 0.01, 'deepest point on the axis');
  near(g.deepY, 16 + ((1.725 + 8) / 13.225) * 200, 0.01, 'deepest point at z = -8 µm');
  expect(g.deepLabel === 'deepest 8.00 µm' && g.penLabel === 'max penetration 10.00 µm', `labels: ${g.deepLabel} / ${g.penLabel}`);
  // an interpolated answer names no result: the section hides
  await page.unroute('**/v1/predict');
  await page.route('**/v1/predict', (route) => route.fulfill({ status: 200, contentType: 'application/json', body: JSON.stringify(Object.assign(fakeResult(0.7), { source: 'interpolated' })) }));
  await page.click('#submit');
  await page.waitForFunction(() => document.body.dataset.hist === 'none');
  expect(await page.isHidden('#hist'), 'the history section stays for an answer without result_id');
  expect(page.problems.length === 0, page.problems.join('; '));
  await page.close();
});

test('history (real API): a solved Cu 30 um point draws its five energy curves and a crater no deeper than its max penetration', async () => {
  const page = await freshPage();
  await page.route('**/v1/maps/**', (route) => route.fulfill({ status: 200, contentType: 'application/json', body: JSON.stringify(fakeMap()) }));
  const r = await api('POST', '/v1/predict', Object.assign({ mode: 'exact', wait_s: 60 }, QUERY));
  expect(r.status === 200 && /^[0-9a-f]{16}$/.test(r.json.result_id || ''), `API answered ${r.status}: ${r.text.slice(0, 200)}`);
  const h = (await api('GET', `/v1/results/${r.json.result_id}/history`)).json;
  await ready(page, '/?substrate=pa6&material=Cu&diameter_um=30&velocity_m_s=300&mode=exact');
  await page.waitForFunction(() => ['drawn', 'none'].includes(document.body.dataset.hist), null, { timeout: SOLVE_TIMEOUT_MS });
  expect(await page.evaluate(() => document.body.dataset.hist) === 'drawn', `not drawn: ${await page.textContent('#hist-status')}`);
  const g = await page.evaluate(() => ({
    names: [...document.querySelectorAll('#hist-energy .energy-curve')].map((c) => c.dataset.name),
    n: [...document.querySelectorAll('#hist-energy .energy-curve')].map((c) => c.getAttribute('points').trim().split(/\s+/).length),
    depth: +document.querySelector('#hist-crater .crater-deepest').dataset.depthUm,
    deepLabel: document.querySelector('#hist-crater .crater-deepest-label').textContent,
    penLabel: document.querySelector('#hist-crater .max-pen-label').textContent,
  }));
  expect(g.names.join() === 'kinetic,plastic,strain,friction,artificial', `curves: ${g.names}`);
  expect(g.n.every((k) => k === h.energy.t_s.length), `points per curve ${g.n}, API instants ${h.energy.t_s.length}`);
  // the deepest node of the API's profile (r <= 1.5 D) is the one marked; it lies at or above the deepest the
  // particle reached during the impact (the crater recovers elastically after it)
  let zmin = 0;
  h.crater_profile.r_m.forEach((rr, i) => { if (rr <= 45e-6) zmin = Math.min(zmin, h.crater_profile.z_m[i]); });
  near(g.depth, -1e6 * zmin, 1e-3, 'deepest point of the drawn crater vs the API profile');
  const pen = 1e6 * r.json.details.max_penetration_m;
  expect(g.depth > 0 && g.depth <= pen * 1.001, `crater depth ${g.depth} µm vs max penetration ${pen} µm`);
  expect(g.deepLabel === `deepest ${g.depth.toFixed(2)} µm` && g.penLabel === `max penetration ${pen.toFixed(2)} µm`,
    `labels: ${g.deepLabel} / ${g.penLabel}`);
  expect(page.problems.length === 0, page.problems.join('; '));
  await page.close();
});

test('invalid (real API): a diameter of 5000 um shows the API\'s problem detail next to the diameter field', async () => {
  const bad = Object.assign({}, QUERY, { diameter_um: 5000, mode: 'cached' });
  if (!(await hasRoute('POST', '/v1/predict', bad))) return 'skip: this build has no POST /v1/predict';
  const r = await api('POST', '/v1/predict', bad);
  expect(r.status >= 400 && r.status < 500 && r.json && r.json.field, `API answered ${r.status} ${r.text.slice(0, 200)}`);
  const page = await freshPage();
  await ready(page);
  await page.fill('#diameter', '5000');
  await page.click('#submit');
  await page.waitForFunction(() => document.body.dataset.state === 'error', null, { timeout: 15000 });
  const msg = await page.textContent('#diameter-err');
  expect(msg.includes(r.json.detail), `next to the diameter: "${msg}", the API said "${r.json.detail}"`);
  expect(await page.getAttribute('#diameter', 'aria-invalid') === 'true', 'diameter not marked invalid');
  expect(await page.evaluate(() => document.activeElement.id) === 'diameter', 'focus not moved to the bad field');
  expect(await page.isHidden('#form-error'), 'error also shown on top of the form');
  // Fixing the value clears the message.
  await page.fill('#diameter', '30');
  expect((await page.textContent('#diameter-err')) === '', 'message stays after editing');
  await page.close();
});

test('invalid (real API): a nested field (particle.density_g_cm3) goes next to the density box; a cached miss goes on top', async () => {
  const bad = { substrate: 'pa6', particle: { density_g_cm3: 50 }, diameter_um: 30, velocity_m_s: 300, mode: 'cached' };
  if (!(await hasRoute('POST', '/v1/predict', bad))) return 'skip: this build has no POST /v1/predict';
  const r = await api('POST', '/v1/predict', bad);
  expect(r.status === 422 && r.json && /density_g_cm3/.test(r.json.field || ''), `API answered ${r.status} ${r.text.slice(0, 200)}`);
  const page = await freshPage();
  await ready(page, '/?substrate=pa6&density_g_cm3=50&diameter_um=30&velocity_m_s=300&mode=cached');
  await page.waitForFunction(() => document.body.dataset.state === 'error', null, { timeout: 15000 });
  const msg = await page.textContent('#density-err');
  expect(msg.includes(r.json.detail), `next to the density: "${msg}", the API said "${r.json.detail}"`);
  // A point that is neither cached nor interpolable, in cached mode: a problem without a field.
  const miss = { substrate: 'pa6', particle: { material: 'Sn' }, diameter_um: 44, velocity_m_s: 333, mode: 'cached' };
  const m = await api('POST', '/v1/predict', miss);
  expect(m.status === 404 && m.json && !m.json.field, `cached miss: ${m.status} ${m.text.slice(0, 200)}`);
  await ready(page, '/?substrate=pa6&material=Sn&diameter_um=44&velocity_m_s=333&mode=cached');
  await page.waitForFunction(() => document.body.dataset.state === 'error', null, { timeout: 15000 });
  const top = await page.textContent('#form-error');
  expect(await page.isVisible('#form-error') && top.includes(m.json.detail), `on top of the form: "${top}"`);
  expect((await page.$$eval('.err', (es) => es.filter((e) => e.textContent).length)) === 0, 'a field error for a fieldless problem');
  await page.close();
});

test('invalid (page): an empty velocity is flagged next to its field without a request', async () => {
  const page = await freshPage();
  let posted = 0;
  await page.route('**/v1/predict', (route) => { posted++; return route.fulfill({ status: 500, body: '' }); });
  await ready(page);
  await page.fill('#velocity', '');
  await page.click('#submit');
  expect(/Enter a number/.test(await page.textContent('#velocity-err')), 'no message next to velocity');
  expect(posted === 0, 'a request went out with an empty field');
  await page.close();
});

/* ---------------- accessibility, spray settings, powders ---------------- */

const AXE = fs.readFileSync(new URL('./node_modules/axe-core/axe.min.js', import.meta.url), 'utf8');
// axe-core's WCAG 2 A/AA rules on the page as it is now; the serious and critical violations.
async function axeSerious(page) {
  await page.evaluate(AXE); // through the DevTools protocol: the page's CSP does not apply
  const res = await page.evaluate(() => window.axe.run(document, { runOnly: ['wcag2a', 'wcag2aa'] }));
  return res.violations.filter((v) => v.impact === 'serious' || v.impact === 'critical')
    .map((v) => `${v.id}: ${v.nodes.slice(0, 3).map((n) => n.failureSummary.split('\n')[1] || n.target).join(' | ')}`);
}
function inView(box, vp) { return box && box.y >= 0 && box.x >= 0 && box.y + box.height <= vp.height && box.x + box.width <= vp.width; }

test('a11y: at 1366x768 a running solve keeps progress and Cancel in view, and axe finds nothing serious (contrast >= 4.5:1)', async () => {
  const vp = { width: 1366, height: 768 };
  const page = await freshPage(vp);
  await page.route('**/v1/predict', (route) => route.fulfill({ status: 200, contentType: 'application/json', body: JSON.stringify(fakeResult(0.86)) }));
  await page.route('**/v1/maps/**', (route) => route.fulfill({ status: 200, contentType: 'application/json', body: JSON.stringify(fakeMap()) }));
  await ready(page);
  await page.click('#submit');
  await page.waitForFunction(() => document.body.dataset.map === 'drawn');
  let bad = await axeSerious(page);
  expect(bad.length === 0, `axe on the page with a result: ${bad.join('; ')}`);
  // now a query that becomes a job, submitted from the bottom of the form as a user scrolls to Predict
  await page.route('**/v1/predict', (route) => route.fulfill({ status: 202, contentType: 'application/json',
    headers: { Location: '/v1/jobs/j9' }, body: JSON.stringify({ job_id: 'j9', state: 'queued', progress: 0 }) }));
  await page.route('**/v1/jobs/j9', (route) => route.fulfill({ status: 200, contentType: 'application/json',
    body: JSON.stringify({ job_id: 'j9', state: 'running', progress: 0.3 }) }));
  await page.locator('#submit').scrollIntoViewIfNeeded();
  await page.click('#submit');
  await page.waitForFunction(() => document.getElementById('progress-bar').value >= 0.3);
  expect(inView(await page.locator('#progress').boundingBox(), vp), 'the progress panel is in view');
  expect(inView(await page.locator('#cancel').boundingBox(), vp), 'Cancel is in view');
  bad = await axeSerious(page);
  expect(bad.length === 0, `axe while the job runs (old answer shown, progress over it): ${bad.join('; ')}`);
  const nozzle = await page.evaluate(() => { const s = document.getElementById('nozzle'); return [s.scrollWidth, s.clientWidth]; });
  await page.check('input[name=velocity_by][value=process]');
  const fits = await page.evaluate(() => {
    const s = document.getElementById('nozzle');
    const c = document.createElement('canvas').getContext('2d');
    c.font = getComputedStyle(s).font;
    return c.measureText(s.options[s.selectedIndex].text).width + 40 <= s.clientWidth;
  });
  expect(fits, `the nozzle's name fits its box (${nozzle})`);
  await page.click('#cancel');
  await page.close();
});

test('spray settings (real API): the answer is at the nozzle velocity and the map is the settings\' map', async () => {
  if (!(await hasRoute('POST', '/v1/predict', {}))) return 'skip: no /v1/predict';
  const page = await freshPage();
  const mapUrls = [];
  page.on('request', (req) => { if (/\/v1\/maps\//.test(req.url())) mapUrls.push(req.url()); });
  await ready(page, '/?wait_s=60');
  await page.check('input[name=velocity_by][value=process]');
  await page.selectOption('#gas', 'nitrogen');
  await page.selectOption('#mode', 'exact');
  await page.click('#submit');
  await page.waitForFunction(() => ['done', 'error'].includes(document.body.dataset.state), null, { timeout: SOLVE_TIMEOUT_MS });
  expect(await page.evaluate(() => document.body.dataset.state) === 'done', `no result: ${await page.textContent('#form-error')}`);
  const api = await (await fetch(BASE + '/v1/predict', { method: 'POST', headers: { 'Content-Type': 'application/json' },
    body: JSON.stringify({ substrate: 'pa6', particle: { material: 'Cu' }, diameter_um: 30, mode: 'cached',
      process: { gas: 'nitrogen', pressure_mpa: 0.7, temperature_c: 25, nozzle: 'generic-low-pressure', standoff_mm: 30 } }) })).json();
  expect((await page.textContent('#r-vin')) === `${api.velocity_m_s.toFixed(1)} m/s`, `impact velocity ${await page.textContent('#r-vin')} vs the API's ${api.velocity_m_s}`);
  await page.waitForFunction(() => ['drawn', 'none'].includes(document.body.dataset.map), null, { timeout: 15000 });
  const last = mapUrls[mapUrls.length - 1] || '';
  expect(/gas=nitrogen/.test(last) && /pressure_mpa=0\.7/.test(last) && !/velocity_m_s=/.test(last), `map asked: ${last}`);
  expect(await page.evaluate(() => document.body.dataset.map) === 'drawn', `map: ${await page.textContent('#map-status')}`);
  expect(/nitrogen/.test(await page.textContent('#map-sub')), 'the map title names the settings');
  expect(page.problems.length === 0, page.problems.join('; '));
  await page.close();
});

test('powder (real API): D10/D50/D90 gives the fractions and the sizes that deposit on the main card, warnings in words', async () => {
  if (!(await hasRoute('POST', '/v1/predict', {}))) return 'skip: no /v1/predict';
  const page = await freshPage();
  await ready(page, '/?wait_s=60');
  await page.check('input[name=size_by][value=psd]');
  await page.selectOption('#mode', 'exact'); // every size slice solved: the API's answer below is the same one
  await page.click('#submit');
  await page.waitForFunction(() => ['done', 'error'].includes(document.body.dataset.state), null, { timeout: SOLVE_TIMEOUT_MS });
  expect(await page.evaluate(() => document.body.dataset.state) === 'done', `no result: ${await page.textContent('#form-error')}`);
  expect(await page.isVisible('#powder'), 'the powder block is on the main card');
  const api = await (await fetch(BASE + '/v1/predict', { method: 'POST', headers: { 'Content-Type': 'application/json' },
    body: JSON.stringify({ substrate: 'pa6', particle: { material: 'Cu' }, psd: { d10_um: 22, d50_um: 32, d90_um: 41 },
      velocity_m_s: 300, mode: 'exact' }) })).json();
  const d = api.distribution;
  expect(await page.textContent('#r-mass-dep') === `${(100 * d.mass_fraction_deposited).toFixed(1)} %`, 'mass fraction');
  expect(await page.textContent('#r-number-dep') === `${(100 * d.number_fraction_deposited).toFixed(1)} %`, 'number fraction');
  expect(await page.locator('#sizes tbody tr').count() === d.sizes.length, 'one row per size slice');
  const warns = await page.locator('#warnings li').allTextContents();
  expect(warns.some((w) => /^PROVISIONAL material data/.test(w)), `the provisional warning is shown: ${warns.join(' | ')}`);
  expect(!warns.some((w) => /psd\.|_fraction_|_um\b|_m_s\b/.test(w)), `warnings name API members: ${warns.join(' | ')}`);
  expect(page.problems.length === 0, page.problems.join('; '));
  await page.close();
});

/* ---------------- runner ---------------- */

async function main() {
  const userDataDir = fs.mkdtempSync(path.join(SCRATCH, 'chromium-'));
  ctx = await chromium.launchPersistentContext(userDataDir, {
    executablePath: CHROMIUM, headless: true, args: FLAGS, timeout: 60000,
  });
  ctx.setDefaultTimeout(15000);
  let passed = 0, failed = 0, skipped = 0;
  const only = process.env.PD_BROWSER_ONLY || ''; // a name's substring: run just those (while working on them)
  for (const t of tests.filter((x) => x.name.includes(only))) {
    const t0 = Date.now();
    try {
      const r = await t.fn();
      if (typeof r === 'string' && r.startsWith('skip')) { skipped++; console.log(`SKIP ${t.name} (${r.slice(6)})`); }
      else { passed++; console.log(`PASS ${t.name} (${Date.now() - t0} ms)`); }
    } catch (e) {
      failed++;
      console.log(`FAIL ${t.name}: ${e.message.split('\n')[0]}`);
    }
  }
  await ctx.close();
  console.log(`chromium: ${passed} passed, ${failed} failed${skipped ? `, ${skipped} skipped` : ''}`);
  process.exit(failed ? 1 : 0);
}
main().catch((e) => { console.log(`FAIL chromium: ${e.message}`); console.log('chromium: 0 passed, 1 failed'); process.exit(1); });
