// polydep web page, a solved case: the energy history of the impact (kinetic, plastic, strain, friction,
// artificial, like Abaqus's energy output) and the final crater profile, from the result's stored history
// (GET /v1/results/{result_id}/history, docs/service.md "Result histories"). An interpolated answer has no
// result_id and no history. Uses app.js's helpers ($, svg, isNum, fetchJson, state).
'use strict';

// The plots' frame in SVG units (the drawing scales with the card).
const H_PLOT = { w: 480, h: 250, x0: 60, y0: 16, pw: 300, ph: 200 };

// The curves drawn, from the stored columns (J, the whole ring); kinetic is the particle's and the substrate's.
const H_CURVES = [
  { name: 'kinetic', color: '#1a5fb4', of: (e, i) => e.kinetic_particle_j[i] + e.kinetic_substrate_j[i] },
  { name: 'plastic', color: '#c01c28', of: (e, i) => e.plastic_j[i] },
  { name: 'strain', color: '#26a269', of: (e, i) => e.strain_j[i] },
  { name: 'friction', color: '#a05a00', of: (e, i) => e.friction_j[i] },
  { name: 'artificial', color: '#613583', of: (e, i) => e.artificial_j[i] },
];

function hAxisText(root, x, y, text, anchor = 'middle', cls = '') {
  const t = svg('text', { x: x.toFixed(2), y: y.toFixed(2), 'text-anchor': anchor, class: cls });
  t.textContent = text;
  root.append(t);
  return t;
}

// Energies (µJ) against time (ns), one polyline per curve with its label at the right.
function drawEnergy(en) {
  const P = H_PLOT, n = en.t_s.length;
  const tEnd = en.t_s[n - 1] || 1;
  let eMax = 0;
  for (const c of H_CURVES) for (let i = 0; i < n; i++) eMax = Math.max(eMax, c.of(en, i));
  if (!(eMax > 0)) eMax = 1;
  const x = (t) => P.x0 + (t / tEnd) * P.pw, y = (e) => P.y0 + P.ph - (e / eMax) * P.ph;
  const root = svg('svg', { viewBox: `0 0 ${P.w} ${P.h + 20}`, role: 'img', id: 'energy-svg',
    'aria-label': `energy history: ${H_CURVES.map((c) => c.name).join(', ')} against time` });
  root.append(svg('rect', { x: P.x0, y: P.y0, width: P.pw, height: P.ph, fill: 'none', stroke: '#888' }));
  H_CURVES.forEach((c, k) => {
    const pts = [];
    for (let i = 0; i < n; i++) pts.push(`${x(en.t_s[i]).toFixed(2)},${y(c.of(en, i)).toFixed(2)}`);
    root.append(svg('polyline', { class: 'energy-curve', 'data-name': c.name, fill: 'none', stroke: c.color,
      'stroke-width': 2, points: pts.join(' ') }));
    const ly = P.y0 + 14 + 18 * k;
    root.append(svg('line', { x1: P.x0 + P.pw + 10, x2: P.x0 + P.pw + 28, y1: ly - 4, y2: ly - 4, stroke: c.color, 'stroke-width': 2 }));
    hAxisText(root, P.x0 + P.pw + 32, ly, c.name, 'start', 'energy-label');
  });
  hAxisText(root, P.x0, P.y0 + P.ph + 16, '0', 'start');
  hAxisText(root, P.x0 + P.pw, P.y0 + P.ph + 16, `${(1e9 * tEnd).toFixed(0)} ns`, 'end');
  hAxisText(root, P.x0 - 6, P.y0 + P.ph + 4, '0', 'end');
  hAxisText(root, P.x0 - 6, P.y0 + 10, `${(1e6 * eMax).toPrecision(3)} µJ`, 'end');
  hAxisText(root, P.x0, P.h + 16, 'energies of the whole model (Abaqus ALLKE, ALLPD, ALLSE, ALLFD, ALLAE)', 'start', 'caption');
  return root;
}

// The substrate's top surface at the end (µm, r from the axis out to 1.5 diameters; z up), the deepest point
// marked and labelled, and the deepest the particle got during the impact (max_penetration_m) dashed.
function drawCrater(cr, diameterUm, maxPenM) {
  const P = H_PLOT;
  const pts = cr.r_m.map((r, i) => [1e6 * r, 1e6 * cr.z_m[i]]).filter((p) => p[0] <= 1.5 * diameterUm);
  let deep = pts[0];
  for (const p of pts) if (p[1] < deep[1]) deep = p;
  const pen = isNum(maxPenM) ? 1e6 * maxPenM : -deep[1];
  const zLo = -1.15 * Math.max(pen, -deep[1]), zHi = Math.max(0.15 * -zLo, ...pts.map((p) => p[1]));
  const rHi = pts[pts.length - 1][0] || 1;
  const x = (r) => P.x0 + (r / rHi) * P.pw, y = (z) => P.y0 + ((zHi - z) / (zHi - zLo)) * P.ph;
  const root = svg('svg', { viewBox: `0 0 ${P.w} ${P.h + 20}`, role: 'img', id: 'crater-svg',
    'aria-label': `final crater profile; deepest ${(-deep[1]).toFixed(2)} µm` });
  root.append(svg('rect', { x: P.x0, y: P.y0, width: P.pw, height: P.ph, fill: 'none', stroke: '#888' }));
  root.append(svg('line', { class: 'surface0', x1: P.x0, x2: P.x0 + P.pw, y1: y(0).toFixed(2), y2: y(0).toFixed(2), stroke: '#888', 'stroke-dasharray': '2 3' }));
  root.append(svg('line', { class: 'max-pen', x1: P.x0, x2: P.x0 + P.pw, y1: y(-pen).toFixed(2), y2: y(-pen).toFixed(2), stroke: '#c01c28', 'stroke-dasharray': '6 3' }));
  hAxisText(root, P.x0 + P.pw - 4, y(-pen) + 14, `max penetration ${pen.toFixed(2)} µm`, 'end', 'max-pen-label');
  root.append(svg('polyline', { class: 'crater-line', fill: 'none', stroke: '#1a5fb4', 'stroke-width': 2,
    points: pts.map((p) => `${x(p[0]).toFixed(2)},${y(p[1]).toFixed(2)}`).join(' ') }));
  root.append(svg('circle', { class: 'crater-deepest', cx: x(deep[0]).toFixed(2), cy: y(deep[1]).toFixed(2), r: 3.5,
    fill: '#1a5fb4', 'data-depth-um': (-deep[1]).toFixed(3) }));
  hAxisText(root, x(deep[0]) + 8, y(deep[1]) - 6, `deepest ${(-deep[1]).toFixed(2)} µm`, 'start', 'crater-deepest-label');
  hAxisText(root, P.x0, P.y0 + P.ph + 16, 'axis', 'start');
  hAxisText(root, P.x0 + P.pw, P.y0 + P.ph + 16, `r = ${rHi.toFixed(1)} µm`, 'end');
  hAxisText(root, P.x0 - 6, y(0) + 4, '0', 'end');
  hAxisText(root, P.x0, P.h + 16, 'the surface after the rebound, axis to 1.5 diameters', 'start', 'caption');
  return root;
}

// After a result: its history when the answer names a result_id; else the section stays hidden.
async function loadHistory(r) {
  const box = $('hist'), status = $('hist-status'), run = state.run, id = r && r.result_id;
  $('hist-energy').replaceChildren();
  $('hist-crater').replaceChildren();
  if (!id) { box.hidden = true; document.body.dataset.hist = 'none'; return; }
  box.hidden = false;
  status.textContent = 'Loading the impact\'s energy history and crater…';
  const { resp, body } = await fetchJson(`/v1/results/${encodeURIComponent(id)}/history`);
  if (run !== state.run) return;
  const en = body && body.energy, cr = body && body.crater_profile;
  if (!resp.ok || !en || !Array.isArray(en.t_s) || en.t_s.length < 2 || !cr || !Array.isArray(cr.r_m) || !cr.r_m.length) {
    status.textContent = `No stored history for this result: ${(body && (body.detail || body.title)) || `HTTP ${resp.status}`}`;
    document.body.dataset.hist = 'none';
    return;
  }
  const d = (r.inputs && r.inputs.diameter_um) || (body.inputs && body.inputs.diameter_um) || 30;
  $('hist-energy').replaceChildren(drawEnergy(en));
  $('hist-crater').replaceChildren(drawCrater(cr, d, r.details && r.details.max_penetration_m));
  $('hist-csv').href = `/v1/results/${encodeURIComponent(id)}/history?format=csv`;
  $('hist-crater-csv').href = `/v1/results/${encodeURIComponent(id)}/history?format=csv&part=crater`;
  status.textContent = `The solved impact (${en.t_s.length} instants):`;
  document.body.dataset.hist = 'drawn';
}
