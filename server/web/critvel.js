// polydep web page, critical velocity: eta against impact velocity for the query's particle with the
// substrate's threshold and the critical velocity marked (POST /v1/critical-velocity), and the window of
// deposition (GET /v1/window/{substrate}?format=svg). Both read the cache and map interpolation only
// (docs/critical-velocity.md). Uses app.js's helpers ($, el, svg, isNum, fetchJson, state).
'use strict';

// The plot's frame in SVG units (the drawing scales with the card).
const CV_PLOT = { w: 480, h: 260, x0: 50, y0: 20, pw: 400, ph: 200, etaLo: 0.4, etaHi: 1.0 };

// x from velocity over [vLo, vHi], y from eta over [etaLo, etaHi].
function cvScale(vLo, vHi) {
  const P = CV_PLOT;
  return {
    x: (v) => P.x0 + ((v - vLo) / (vHi - vLo)) * P.pw,
    y: (e) => P.y0 + P.ph - ((Math.min(Math.max(e, P.etaLo), P.etaHi) - P.etaLo) / (P.etaHi - P.etaLo)) * P.ph,
  };
}

function drawCritical(doc) {
  const P = CV_PLOT;
  const pts = (doc.evaluations || []).filter((p) => isNum(p.velocity_m_s) && isNum(p.eta))
    .sort((a, b) => a.velocity_m_s - b.velocity_m_s);
  const box = $('crit-plot');
  if (pts.length < 2) { box.replaceChildren(); box.hidden = true; return; }
  const vLo = pts[0].velocity_m_s, vHi = pts[pts.length - 1].velocity_m_s, s = cvScale(vLo, vHi);
  const thr = isNum(doc.eta_threshold) ? doc.eta_threshold : 0.8, vc = doc.critical_velocity_m_s;
  const root = svg('svg', { viewBox: `0 0 ${P.w} ${P.h + 30}`, role: 'img',
    'aria-label': `eta against impact velocity; threshold ${thr}` + (isNum(vc) ? `; critical velocity ${vc.toFixed(0)} m/s` : '') });
  root.append(svg('rect', { x: P.x0, y: P.y0, width: P.pw, height: P.ph, fill: 'none', stroke: '#888' }));
  root.append(svg('polyline', { class: 'eta-line', fill: 'none', stroke: '#1a5fb4', 'stroke-width': 2,
    points: pts.map((p) => `${s.x(p.velocity_m_s).toFixed(2)},${s.y(p.eta).toFixed(2)}`).join(' ') }));
  for (const p of pts) {
    const c = svg('circle', { class: 'eta-point', cx: s.x(p.velocity_m_s).toFixed(2), cy: s.y(p.eta).toFixed(2), r: 3, fill: '#1a5fb4' });
    const t = svg('title', {});
    t.textContent = `${p.velocity_m_s.toFixed(1)} m/s: η = ${p.eta.toFixed(3)}`;
    c.append(t);
    root.append(c);
  }
  root.append(svg('line', { class: 'threshold', x1: P.x0, x2: P.x0 + P.pw, y1: s.y(thr).toFixed(2), y2: s.y(thr).toFixed(2),
    stroke: '#c01c28', 'stroke-dasharray': '6 3' }));
  if (isNum(vc)) {
    root.append(svg('line', { class: 'vcr', x1: s.x(vc).toFixed(2), x2: s.x(vc).toFixed(2), y1: P.y0, y2: P.y0 + P.ph,
      stroke: '#26a269', 'stroke-width': 2 }));
    const lab = svg('text', { x: (s.x(vc) + 4).toFixed(2), y: P.y0 + 14, fill: '#26a269' });
    lab.textContent = `v_cr ≈ ${vc.toFixed(0)} m/s`;
    root.append(lab);
  }
  for (const [v, anchor] of [[vLo, 'start'], [vHi, 'end']]) {
    const t = svg('text', { x: s.x(v).toFixed(2), y: P.y0 + P.ph + 16, 'text-anchor': anchor });
    t.textContent = `${v.toFixed(0)} m/s`;
    root.append(t);
  }
  for (const e of [P.etaLo, thr, P.etaHi]) {
    const t = svg('text', { x: P.x0 - 6, y: (s.y(e) + 4).toFixed(2), 'text-anchor': 'end' });
    t.textContent = e.toFixed(2);
    root.append(t);
  }
  const cap = svg('text', { x: P.x0, y: P.h + 26 });
  cap.textContent = 'η against impact velocity (cache and map interpolation); dashed: threshold';
  root.append(cap);
  box.replaceChildren(root);
  box.hidden = false;
}

// After a result: the critical velocity of the query's particle and its substrate's window, from the cache
// (mode cached); when it is not cached, a button queues the five velocities it needs (mode auto, 202 + job),
// follows the job and asks again. Nothing is solved without the click.
async function loadCritical(q, solve = false) {
  const status = $('crit-status'), run = state.run, btn = $('crit-solve');
  btn.hidden = true;
  const particle = q.particle_by === 'density' ? { density_g_cm3: Number(q.density) } : { material: q.material };
  const win = $('window-img');
  if (q.size_by === 'psd') {
    status.textContent = 'The critical velocity is given for one diameter; choose a diameter instead of a PSD.';
    $('crit-plot').hidden = true;
    win.hidden = true;
    document.body.dataset.crit = 'none';
    return;
  }
  const wq = q.particle_by === 'density' ? `density_g_cm3=${encodeURIComponent(q.density)}` : `material=${encodeURIComponent(q.material)}`;
  win.src = `/v1/window/${encodeURIComponent(q.substrate)}?${wq}&format=svg`;
  win.hidden = false;
  status.textContent = 'Looking up the critical velocity…';
  const post = (mode) => fetchJson('/v1/critical-velocity', {
    method: 'POST', headers: { 'Content-Type': 'application/json', Accept: 'application/json' },
    body: JSON.stringify({ substrate: q.substrate, particle, diameter_um: Number(q.diameter), mode }),
  });
  let { resp, body } = await post(solve ? 'auto' : 'cached');
  if (run !== state.run) return;
  if (resp.status === 202 && body && body.location) {
    document.body.dataset.crit = 'solving';
    for (let i = 0; ; i++) {
      status.textContent = `Solving the velocities this needs… ${Math.round(100 * (body.progress || 0))} %`;
      await new Promise((res) => setTimeout(res, POLL_MS[Math.min(i, POLL_MS.length - 1)]));
      if (run !== state.run) return;
      const job = await fetchJson(body.location);
      if (run !== state.run) return;
      if (!job.resp.ok || !job.body) break;
      body.progress = job.body.progress;
      if (!['queued', 'running'].includes(job.body.state)) break;
    }
    ({ resp, body } = await post('cached'));
    if (run !== state.run) return;
  }
  if (!resp.ok || resp.status === 202 || !body) {
    status.textContent = `No critical velocity: ${(body && (body.detail || body.title)) || `HTTP ${resp.status}`}`;
    $('crit-plot').hidden = true;
    if (resp.status === 404 && !solve) {
      btn.hidden = false;
      btn.onclick = () => { loadCritical(q, true).catch(() => { document.body.dataset.crit = 'none'; }); };
    }
    document.body.dataset.crit = 'none';
    return;
  }
  const vc = body.critical_velocity_m_s, iv = body.interval_m_s;
  status.textContent = isNum(vc)
    ? `Critical velocity ${vc.toFixed(0)} m/s` + (Array.isArray(iv) ? ` (between ${iv[0].toFixed(0)} and ${iv[1].toFixed(0)} m/s)` : '') +
      `: above it η exceeds ${body.eta_threshold}.`
    : (body.warnings && body.warnings[0]) || 'No crossing in the searched range.';
  drawCritical(body);
  document.body.dataset.crit = 'drawn';
}
