// conform.mjs — every recorded API response checked against schema/openapi.json.
//
// Usage: node conform.mjs OPENAPI_JSON RECORD_JSONL
// RECORD_JSONL holds one line per response the API tests received ({method, path, status, content_type,
// allow, body}; tests/api/daemon.c writes it when PD_TEST_RECORD is set). For each response whose path
// matches a documented path template:
//   - the status must be documented for that operation (no catch-all "default");
//   - its media type must be one the document lists for that status, and a JSON body must validate
//     (ajv, JSON Schema 2020-12, the dialect of OpenAPI 3.1) against the listed schema;
//   - a 405 carries Allow (RFC 9110 sec. 15.5.6);
//   - a problem document with type about:blank has the status phrase as its title (RFC 9457 sec. 4.2.1).
// Undocumented paths (the web page's files, probes for unknown resources) are checked only for the problem
// rules. Ends with "N passed, N failed" (one per response) and exits non-zero on any failure.
import { readFileSync } from 'node:fs';
import Ajv2020 from 'ajv/dist/2020.js';
import addFormats from 'ajv-formats';

const [docPath, recordPath] = process.argv.slice(2);
if (!docPath || !recordPath) {
  console.error('usage: node conform.mjs OPENAPI_JSON RECORD_JSONL');
  process.exit(2);
}
const doc = JSON.parse(readFileSync(docPath, 'utf8'));
const ajv = new Ajv2020({ strict: false, allErrors: false });
addFormats(ajv);
ajv.addSchema(doc, 'openapi.json');

// RFC 9110 sec. 15 reason phrases for the codes the daemon answers (and a few it might).
const phrases = {
  400: 'Bad Request', 401: 'Unauthorized', 403: 'Forbidden', 404: 'Not Found', 405: 'Method Not Allowed',
  406: 'Not Acceptable', 408: 'Request Timeout', 409: 'Conflict', 411: 'Length Required',
  413: 'Content Too Large', 414: 'URI Too Long', 415: 'Unsupported Media Type', 422: 'Unprocessable Content',
  429: 'Too Many Requests', 431: 'Request Header Fields Too Large', 500: 'Internal Server Error',
  501: 'Not Implemented', 503: 'Service Unavailable',
};

const pointer = (parts) => parts.map((p) => String(p).replace(/~/g, '~0').replace(/\//g, '~1')).join('/');
const templates = Object.keys(doc.paths).map((t) => ({
  template: t,
  re: new RegExp('^' + t.replace(/[.]/g, '\\.').replace(/\{[^}]+\}/g, '[^/]+') + '$'),
}));
const compiled = new Map();
function validatorFor(ref) {
  if (!compiled.has(ref)) compiled.set(ref, ajv.getSchema(ref) || ajv.compile({ $ref: ref }));
  return compiled.get(ref);
}
// A response object, following one $ref to components/responses; returns [object, JSON pointer].
function resolveResponse(resp, ptr) {
  if (resp && resp.$ref) {
    const parts = resp.$ref.replace(/^#\//, '').split('/');
    let o = doc;
    for (const p of parts) o = o[p.replace(/~1/g, '/').replace(/~0/g, '~')];
    return [o, resp.$ref.replace(/^#/, '')];
  }
  return [resp, ptr];
}

function problemRules(rec, body, errors) {
  if (!rec.content_type.startsWith('application/problem+json') || !body || typeof body !== 'object') return;
  if (body.status !== rec.status) errors.push(`problem status ${body.status} differs from HTTP ${rec.status}`);
  if ((body.type === undefined || body.type === 'about:blank') && phrases[rec.status] &&
      body.title !== phrases[rec.status])
    errors.push(`about:blank problem title "${body.title}", RFC 9110 phrase is "${phrases[rec.status]}"`);
}

function check(rec) {
  const errors = [];
  const path = rec.path.split('?')[0];
  const method = (rec.method === 'HEAD' ? 'get' : rec.method.toLowerCase());
  const mediaType = (rec.content_type || '').split(';')[0].trim();
  let body;
  if (/json/.test(mediaType) && rec.method !== 'HEAD') {
    try { body = JSON.parse(rec.body); } catch { errors.push('body is not JSON although ' + mediaType); }
  }
  if (rec.status === 405 && !rec.allow) errors.push('405 without an Allow header');
  problemRules(rec, body, errors);
  const t = templates.find((x) => x.re.test(path));
  if (!t) {
    if (mediaType === 'application/problem+json' && body !== undefined) {
      const v = validatorFor('openapi.json#/components/schemas/Problem');
      if (!v(body)) errors.push('problem: ' + ajv.errorsText(v.errors));
    }
    return { key: `${rec.method} (undocumented path) ${rec.status}`, errors };
  }
  const key = `${rec.method} ${t.template} ${rec.status}`;
  const op = doc.paths[t.template][method];
  if (!op) {
    // an undocumented method on a documented path: must be the 405 that names the allowed ones
    if (rec.status !== 405) errors.push(`method ${rec.method} not in the document and the answer is not 405`);
    return { key, errors };
  }
  const raw = op.responses[String(rec.status)];
  if (!raw) {
    errors.push(`status ${rec.status} not documented for ${rec.method} ${t.template}`);
    return { key, errors };
  }
  const [resp, respPtr] = resolveResponse(raw, '/' + pointer(['paths', t.template, method, 'responses', String(rec.status)]));
  if (resp.content && rec.method !== 'HEAD' && rec.body.length) {
    const media = resp.content[mediaType];
    if (!media) errors.push(`media type "${mediaType}" not documented (documented: ${Object.keys(resp.content).join(', ')})`);
    else if (media.schema && body !== undefined) {
      const v = validatorFor('openapi.json#' + respPtr + '/' + pointer(['content', mediaType, 'schema']));
      if (!v(body)) errors.push(ajv.errorsText(v.errors, { dataVar: 'body' }));
    }
  }
  return { key, errors };
}

const lines = readFileSync(recordPath, 'utf8').split('\n').filter((l) => l.trim());
let passed = 0;
let failed = 0;
const byKey = new Map();
for (const line of lines) {
  let rec;
  try { rec = JSON.parse(line); } catch { failed++; continue; }
  if (!rec.status) continue; // transport errors are the API tests' business
  const { key, errors } = check(rec);
  const k = byKey.get(key) || { n: 0, bad: 0, first: null };
  k.n++;
  if (errors.length) {
    failed++;
    k.bad++;
    if (!k.first) k.first = `${errors.join('; ')}  [${rec.method} ${rec.path}: ${rec.body.slice(0, 300)}]`;
  } else passed++;
  byKey.set(key, k);
}
for (const [key, k] of [...byKey].sort()) {
  console.log(`${k.bad ? 'FAIL' : 'ok  '} ${key}  (${k.n} responses${k.bad ? `, ${k.bad} not conforming` : ''})`);
  if (k.first) console.log('     ' + k.first);
}
console.log(`${passed} passed, ${failed} failed`);
process.exit(failed ? 1 : 0);
