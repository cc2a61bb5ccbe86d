// The web page in Firefox: Debian's firefox-esr driven over WebDriver BiDi (the standard protocol that stock
// Firefox speaks; playwright-core drives only its own patched Firefox builds). A smaller set than
// test.mjs: the page loads without script errors, the materials come from the API, a link fills the form,
// a real prediction shows the API's verdict and numbers and the map, a bad diameter shows the API's detail
// next to the field, hover shows a cell, and no sideways scroll at tablet width.
// Usage: node firefox.mjs BASE_URL SCRATCH_DIR. Ends with "firefox: N passed, N failed" (run.sh adds it up).
import { spawn } from 'node:child_process';
import fs from 'node:fs';
import path from 'node:path';

const BASE = process.argv[2];
const SCRATCH = process.argv[3] || fs.mkdtempSync('/tmp/pd-firefox-');
const FIREFOX = process.env.PD_FIREFOX || '/usr/bin/firefox-esr';
const SOLVE_TIMEOUT_MS = Number(process.env.PD_BROWSER_SOLVE_TIMEOUT_MS || 240000);

function expect(cond, what) { if (!cond) throw new Error(what); }
const sleep = (ms) => new Promise((res) => setTimeout(res, ms));

/* ---------- a minimal WebDriver BiDi client ---------- */

// A fresh profile that keeps Firefox off the network (remote.prefs.recommended adds the automation prefs).
function makeProfile() {
  const dir = fs.mkdtempSync(path.join(SCRATCH, 'firefox-'));
  const prefs = {
    'remote.prefs.recommended': true, 'app.update.enabled': false, 'app.update.auto': false,
    'browser.shell.checkDefaultBrowser': false, 'browser.startup.page': 0, 'browser.startup.homepage': 'about:blank',
    'datareporting.policy.dataSubmissionEnabled': false, 'toolkit.telemetry.enabled': false,
    'network.captive-portal-service.enabled': false, 'network.connectivity-service.enabled': false,
    'browser.safebrowsing.malware.enabled': false, 'browser.safebrowsing.phishing.enabled': false,
    'extensions.update.enabled': false, 'extensions.getAddons.cache.enabled': false,
    'browser.newtabpage.enabled': false, 'network.dns.disablePrefetch': true, 'network.prefetch-next': false,
    'services.settings.server': 'http://127.0.0.1:9/', 'network.proxy.type': 0,
  };
  fs.writeFileSync(path.join(dir, 'user.js'),
    Object.entries(prefs).map(([k, v]) => `user_pref(${JSON.stringify(k)}, ${JSON.stringify(v)});`).join('\n') + '\n');
  return dir;
}

async function launch() {
  const proc = spawn(FIREFOX, ['--headless', '--no-remote', '--profile', makeProfile(), '--remote-debugging-port', '0',
    '--width', '1366', '--height', '900', 'about:blank'], { stdio: ['ignore', 'pipe', 'pipe'] });
  const url = await new Promise((resolve, reject) => {
    let buf = '';
    const t = setTimeout(() => reject(new Error(`firefox did not open its BiDi port: ${buf.slice(-400)}`)), 60000);
    const on = (d) => {
      buf += d;
      const m = buf.match(/WebDriver BiDi listening on (ws:\/\/[^\s]+)/);
      if (m) { clearTimeout(t); resolve(m[1]); }
    };
    proc.stderr.on('data', on);
    proc.stdout.on('data', on);
    proc.on('exit', (code) => reject(new Error(`firefox exited (${code}): ${buf.slice(-400)}`)));
  });
  const ws = new WebSocket(`${url.replace(/\/$/, '')}/session`);
  await new Promise((res, rej) => { ws.onopen = res; ws.onerror = () => rej(new Error('BiDi websocket failed')); });
  const pending = new Map();
  const events = [];
  let next = 1;
  ws.onmessage = (ev) => {
    const msg = JSON.parse(ev.data);
    if (msg.id && pending.has(msg.id)) {
      const { res, rej } = pending.get(msg.id);
      pending.delete(msg.id);
      if (msg.type === 'error') rej(new Error(`${msg.error}: ${msg.message}`)); else res(msg.result);
    } else if (msg.type === 'event') events.push(msg);
  };
  const send = (method, params = {}) => new Promise((res, rej) => {
    const id = next++;
    pending.set(id, { res, rej });
    ws.send(JSON.stringify({ id, method, params }));
  });
  await send('session.new', { capabilities: {} });
  await send('session.subscribe', { events: ['log.entryAdded'] });
  const tree = await send('browsingContext.getTree', {});
  const context = tree.contexts[0].context;
  const close = async () => {
    try { await send('session.end', {}); } catch (e) { /* closing anyway */ }
    ws.close();
    proc.kill('SIGTERM');
    await new Promise((res) => { const t = setTimeout(() => { proc.kill('SIGKILL'); res(); }, 5000); proc.on('exit', () => { clearTimeout(t); res(); }); });
  };
  return { send, context, events, close };
}

/* ---------- page helpers over BiDi ---------- */

let ff;
async function evaluate(expr) { // expr: a JS expression (may be a promise); returns its JSON value
  const r = await ff.send('script.evaluate', {
    expression: `(async () => JSON.stringify(await (${expr})))()`, target: { context: ff.context },
    awaitPromise: true, resultOwnership: 'none',
  });
  if (r.type === 'exception') throw new Error(`in the page: ${r.exceptionDetails.text}`);
  const v = r.result.value;
  return v === undefined ? undefined : JSON.parse(v);
}
async function waitFor(expr, timeoutMs = 15000, what = expr) {
  const t0 = Date.now();
  for (;;) {
    if (await evaluate(expr)) return;
    if (Date.now() - t0 > timeoutMs) throw new Error(`timed out waiting for ${what}`);
    await sleep(200);
  }
}
async function open(url) {
  await ff.send('browsingContext.navigate', { context: ff.context, url: BASE + url, wait: 'complete' });
  await waitFor("document.body.dataset.ready === '1'", 15000, 'the page to be ready');
}
// Set a control as a person would: value, then the input and change events the page listens to.
const setValue = (id, v) => evaluate(`(() => { const e = document.getElementById(${JSON.stringify(id)});
  e.value = ${JSON.stringify(v)}; e.dispatchEvent(new Event('input', { bubbles: true }));
  e.dispatchEvent(new Event('change', { bubbles: true })); return true; })()`);
const click = (sel) => evaluate(`(document.querySelector(${JSON.stringify(sel)}).click(), true)`);
const text = (sel) => evaluate(`document.querySelector(${JSON.stringify(sel)}).textContent`);
function scriptErrors() {
  return ff.events.filter((e) => e.method === 'log.entryAdded' && (e.params.type === 'javascript' ||
    (e.params.level === 'error' && !/4\d\d/.test(e.params.text || '')))).map((e) => e.params.text);
}

async function api(method, p, body) {
  const r = await fetch(BASE + p, { method, headers: body ? { 'Content-Type': 'application/json' } : {}, body: body ? JSON.stringify(body) : undefined });
  const t = await r.text();
  let json = null;
  try { json = JSON.parse(t); } catch (e) { /* not JSON */ }
  return { status: r.status, json, text: t };
}

/* ---------- tests ---------- */

const tests = [];
const test = (name, fn) => tests.push({ name, fn });

test('firefox: the page loads without script errors; materials from /v1/materials; defaults', async () => {
  await open('/');
  expect(await evaluate('document.body.dataset.materials') === 'api', 'materials not from the API');
  expect(await evaluate("document.getElementById('material').value") === 'Cu', 'default material');
  expect(await evaluate("document.getElementById('diameter').value") === '30', 'default diameter');
  expect(await evaluate("document.getElementById('velocity').value") === '300', 'default velocity');
  const errs = scriptErrors();
  expect(errs.length === 0, `script errors: ${errs.join('; ')}`);
});

test('firefox: a link fills the form (density, diameter, velocity, mode)', async () => {
  // mode=cached: the auto-submit of the link never starts a solve here.
  await open('/?substrate=pa6&density_g_cm3=5.5&diameter_um=20&velocity_m_s=400&mode=cached');
  expect(await evaluate("document.querySelector('input[name=particle_by][value=density]').checked"), 'density radio');
  expect(await evaluate("document.getElementById('density').value") === '5.5', 'density');
  expect(await evaluate("document.getElementById('diameter').value") === '20', 'diameter');
  expect(await evaluate("document.getElementById('velocity').value") === '400', 'velocity');
  expect(await evaluate("document.getElementById('mode').value") === 'cached', 'mode');
});

test('firefox: Cu on PA6, 30 um, 300 m/s: verdict, numbers and map as the API answers them; hover shows a cell', async () => {
  // One map point solved first (8.95 g/cm3, 30 um), so the map has a computed cell to compare and hover.
  const seed = { substrate: 'pa6', particle: { density_g_cm3: 8.95 }, diameter_um: 30, velocity_m_s: 300, mode: 'exact', wait_s: 60 };
  const sr = await api('POST', '/v1/predict', seed);
  expect(sr.status === 200, `seeding the map point: ${sr.status} ${sr.text.slice(0, 200)}`);
  await open('/');
  await setValue('material', 'Cu');
  await setValue('diameter', '30');
  await setValue('velocity', '300');
  await setValue('mode', 'auto');
  await click('#submit');
  await waitFor("['done', 'error'].includes(document.body.dataset.state)", SOLVE_TIMEOUT_MS, 'the result');
  expect(await evaluate('document.body.dataset.state') === 'done', `no result: ${await text('#form-error')}`);
  const r = await api('POST', '/v1/predict', { substrate: 'pa6', particle: { material: 'Cu' }, diameter_um: 30, velocity_m_s: 300, wait_s: 60 });
  expect(r.status === 200, `API: ${r.status} ${r.text.slice(0, 200)}`);
  expect(await text('#r-eta') === r.json.eta.toFixed(3), `eta ${await text('#r-eta')} vs API ${r.json.eta}`);
  expect(await evaluate("document.getElementById('verdict').dataset.verdict") === r.json.verdict, 'verdict');
  expect(new RegExp(r.json.verdict === 'deposit' ? 'Deposits' : 'Rebounds').test(await text('#verdict')), 'verdict wording');
  const bg = await evaluate("getComputedStyle(document.getElementById('verdict')).backgroundColor");
  expect(bg === (r.json.verdict === 'deposit' ? 'rgb(220, 245, 227)' : 'rgb(253, 226, 225)'), `verdict colour ${bg}`);
  expect(await text('#r-vr') === `${r.json.rebound_velocity_m_s.toFixed(1)} m/s`, 'rebound velocity');
  await waitFor("['drawn', 'none'].includes(document.body.dataset.map)", 30000, 'the map');
  const m = (await api('GET', '/v1/maps/pa6?velocity_m_s=300&format=json')).json;
  expect(await evaluate('document.body.dataset.map') === 'drawn', 'map not drawn');
  const cells = await evaluate("[...document.querySelectorAll('#map .cell')].map((c) => [+c.dataset.i, +c.dataset.j, c.dataset.eta])");
  expect(cells.length === m.densities_g_cm3.length * m.diameters_um.length, `${cells.length} cells`);
  for (const [i, j, e] of cells) {
    const want = m.eta[j][i];
    expect(want === null ? e === 'missing' : Math.abs(Number(e) - want) < 1e-9, `cell ${i},${j}: page ${e}, API ${want}`);
  }
  const hit = cells.find((c) => c[2] !== 'missing');
  expect(hit, 'no computed cell on the map after seeding one');
  {
    await evaluate(`(document.querySelector('#map .cell[data-i="${hit[0]}"][data-j="${hit[1]}"]')
      .dispatchEvent(new MouseEvent('mouseover', { bubbles: true })), true)`);
    const tip = await text('#map .tip');
    expect(tip.includes(`η = ${Number(hit[2]).toFixed(3)}`), `hover tip: ${tip}`);
  }
  expect(await evaluate("!!document.querySelector('#map .query circle')"), 'query not marked');
  const shot = await ff.send('browsingContext.captureScreenshot', { context: ff.context, origin: 'document' });
  fs.writeFileSync(process.env.PD_FIREFOX_SCREENSHOT || path.join(SCRATCH, 'firefox.png'), Buffer.from(shot.data, 'base64'));
  const errs = scriptErrors();
  expect(errs.length === 0, `script errors: ${errs.join('; ')}`);
});

test('firefox: a solved point (Cu 30 um, 300 m/s) draws its five energy curves and its crater from the stored history', async () => {
  const r = await api('POST', '/v1/predict', { substrate: 'pa6', particle: { material: 'Cu' }, diameter_um: 30, velocity_m_s: 300, mode: 'exact', wait_s: 60 });
  expect(r.status === 200 && /^[0-9a-f]{16}$/.test(r.json.result_id || ''), `API: ${r.status} ${r.text.slice(0, 200)}`);
  const h = (await api('GET', `/v1/results/${r.json.result_id}/history`)).json;
  await open('/?substrate=pa6&material=Cu&diameter_um=30&velocity_m_s=300&mode=exact');
  await waitFor("['drawn', 'none'].includes(document.body.dataset.hist)", SOLVE_TIMEOUT_MS, 'the history');
  expect(await evaluate('document.body.dataset.hist') === 'drawn', `not drawn: ${await text('#hist-status')}`);
  const names = await evaluate("[...document.querySelectorAll('#hist-energy .energy-curve')].map((c) => c.dataset.name).join()");
  expect(names === 'kinetic,plastic,strain,friction,artificial', `curves: ${names}`);
  const n = await evaluate("document.querySelector('#hist-energy .energy-curve').getAttribute('points').trim().split(/\\s+/).length");
  expect(n === h.energy.t_s.length, `${n} points, API ${h.energy.t_s.length} instants`);
  const depth = Number(await evaluate("document.querySelector('#hist-crater .crater-deepest').dataset.depthUm"));
  const pen = 1e6 * r.json.details.max_penetration_m;
  expect(depth > 0 && depth <= pen * 1.001, `crater depth ${depth} µm vs max penetration ${pen} µm`);
  const errs = scriptErrors();
  expect(errs.length === 0, `script errors: ${errs.join('; ')}`);
});

test('firefox: a 5000 um diameter shows the API\'s detail next to the diameter field', async () => {
  const r = await api('POST', '/v1/predict', { substrate: 'pa6', particle: { material: 'Cu' }, diameter_um: 5000, velocity_m_s: 300 });
  expect(r.status >= 400 && r.json && r.json.field === 'diameter_um', `API: ${r.status} ${r.text.slice(0, 200)}`);
  await open('/');
  await setValue('diameter', '5000');
  await click('#submit');
  await waitFor("document.body.dataset.state === 'error'", 15000, 'the error');
  const msg = await text('#diameter-err');
  expect(msg.includes(r.json.detail), `next to the diameter: "${msg}", API: "${r.json.detail}"`);
  expect(await evaluate("document.getElementById('diameter').getAttribute('aria-invalid')") === 'true', 'aria-invalid');
});

test('firefox: no sideways scrolling at tablet portrait width (768 px)', async () => {
  await ff.send('browsingContext.setViewport', { context: ff.context, viewport: { width: 768, height: 1024 } });
  await open('/');
  const over = await evaluate('document.documentElement.scrollWidth - document.documentElement.clientWidth');
  expect(over <= 0, `scrolls sideways by ${over}px`);
});

async function main() {
  let passed = 0, failed = 0;
  ff = await launch();
  try {
    for (const t of tests) {
      const t0 = Date.now();
      try { await t.fn(); passed++; console.log(`PASS ${t.name} (${Date.now() - t0} ms)`); }
      catch (e) { failed++; console.log(`FAIL ${t.name}: ${e.message.split('\n')[0]}`); }
    }
  } finally { await ff.close(); }
  console.log(`firefox: ${passed} passed, ${failed} failed`);
  process.exit(failed ? 1 : 0);
}
main().catch((e) => { console.log(`FAIL firefox: ${e.message}`); console.log('firefox: 0 passed, 1 failed'); process.exit(1); });
