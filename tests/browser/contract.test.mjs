// The contract between the dashboard's client, api/openapi.yaml and the mock server. It fails
// when one of the three drifts from the others:
//   - every endpoint web/src/api.js declares (ENDPOINTS) exists in the document with that
//     method and operationId, its path and query parameters and the request headers it sends
//     are declared there, the response headers it reads are the 2xx answer's, and every
//     response field the client reads is in the response's schema (likewise the error fields
//     ApiError reads, the event fields web/src/events.js EVENT_READS lists, the job states);
//   - the control bodies the live session panel builds (web/src/lib/session.js) are Controls;
//   - web/src builds no API path by hand (everything goes through apiPath and the table);
//   - the mock server's answers to those endpoints validate against the schemas (types, enums,
//     required fields, no undocumented fields) and carry every field the client reads.

import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { createRequire } from 'node:module';
import { fileURLToPath } from 'node:url';
import { ENDPOINTS, PROBLEM_READS, apiPath } from '../../web/src/api.js';
import { EVENT_READS, EVENT_TYPES } from '../../web/src/events.js';
import { axisAngleControl, quaternionControl, speedControl, stepControl, viewControl } from '../../web/src/lib/session.js';
import {
  KNOWN_STATES, RESUMABLE_STATES, TERMINAL_STATES, normalizeArtifacts, normalizeJob, normalizeJobList, normalizeMetrics,
  normalizePresets, normalizeSnapshotList,
} from '../../web/src/lib/jobs.js';
import { startMockServer } from './mock_server.mjs';

const HERE = path.dirname(fileURLToPath(import.meta.url));
const REPO = path.resolve(HERE, '..', '..');
const require = createRequire(path.join(REPO, 'web', 'package.json'));
const YAML = require('yaml');

const DOC = YAML.parse(fs.readFileSync(path.join(REPO, 'api', 'openapi.yaml'), 'utf8'));

// ---- reading the document --------------------------------------------------------------------

function deref(schema) {
  let s = schema;
  for (let i = 0; s && s.$ref; i++) {
    assert.ok(i < 20, `a $ref cycle at ${schema.$ref}`);
    const m = /^#\/components\/schemas\/(.+)$/.exec(s.$ref);
    assert.ok(m, `unsupported $ref ${s.$ref}`);
    s = DOC.components.schemas[m[1]];
    assert.ok(s, `no schema ${m[1]}`);
  }
  return s;
}

/** The schema with $refs followed and allOf parts merged (properties, required). */
function flat(schema) {
  const s = deref(schema);
  if (!s || !s.allOf) return s;
  const out = { ...s, allOf: undefined, type: 'object', properties: { ...(s.properties ?? {}) }, required: [...(s.required ?? [])] };
  for (const part of s.allOf) {
    const p = flat(part);
    Object.assign(out.properties, p.properties ?? {});
    out.required.push(...(p.required ?? []));
  }
  return out;
}

/** `a[].b.c` → ['a', '[]', 'b', 'c']; `[].kind` → ['[]', 'kind']. */
const steps = (field) => field.split('.').flatMap((part) => {
  const m = /^(\w*)((?:\[\])*)$/.exec(part);
  assert.ok(m, `malformed field path ${field}`);
  return [...(m[1] ? [m[1]] : []), ...Array(m[2].length / 2).fill('[]')];
});

/** The sub-schema at a field path, or the reason there is none. */
function schemaAt(schema, field) {
  let s = schema;
  let at = '';
  for (const step of steps(field)) {
    s = flat(s);
    if (step === '[]') {
      if (s?.type !== 'array' || !s.items) return { error: `${at || 'the response'} is not an array` };
      s = s.items;
      at += '[]';
    } else {
      if (!s?.properties || !(step in s.properties)) return { error: `${at ? `${at}.` : ''}${step} is not in the schema` };
      s = s.properties[step];
      at += at ? `.${step}` : step;
    }
  }
  return { schema: flat(s) };
}

function operation(ep) {
  const item = DOC.paths[ep.path];
  return { item, op: item?.[ep.method.toLowerCase()] };
}

/** The JSON schemas of an operation's 2xx answers. */
function jsonSchemas(op) {
  return Object.entries(op.responses ?? {}).filter(([code]) => /^2\d\d$/.test(code))
    .map(([, r]) => r.content?.['application/json']?.schema).filter(Boolean);
}

/** The fields the Event description gives each event type: {type: {fields, optional, marked}}
 * (marked: optional by a `?`; a Snapshot's fields are optional, as in its schema). */
function eventFields() {
  const text = DOC.components.schemas.Event.description.replace(/\s+/g, ' ');
  const out = {};
  for (const m of text.matchAll(/(\w+) \{([^}]*)\}/g)) {
    const list = m[2].split(',').map((f) => f.trim()).filter(Boolean);
    const marked = list.filter((f) => f.endsWith('?')).map((f) => f.slice(0, -1));
    out[m[1]] = { fields: list.map((f) => f.replace(/\?$/, '')), optional: marked, marked };
  }
  for (const m of text.matchAll(/(\w+) \(an? (\w+) \+ ([\w, ]+)\)/g)) {
    const props = Object.keys(flat({ $ref: `#/components/schemas/${m[2]}` }).properties);
    const extra = m[3].split(',').map((f) => f.trim());
    out[m[1]] = { fields: [...props, ...extra], optional: props, marked: [] };
  }
  return out;
}

// ---- the client against the document ---------------------------------------------------------

test('every endpoint the client declares is in api/openapi.yaml, with its parameters', () => {
  for (const [name, ep] of Object.entries(ENDPOINTS)) {
    const { item, op } = operation(ep);
    assert.ok(item, `${name}: no path ${ep.path} in openapi.yaml`);
    assert.ok(op, `${name}: no ${ep.method} ${ep.path} in openapi.yaml`);
    assert.equal(op.operationId, name, `${ep.method} ${ep.path} is operationId ${op.operationId}, not ${name}`);
    const params = [...(item.parameters ?? []), ...(op.parameters ?? [])].map((p) => (p.$ref ? DOC.components.parameters[p.$ref.split('/').pop()] : p));
    for (const [, p] of ep.path.matchAll(/\{(\w+)\}/g)) {
      assert.ok(params.some((x) => x.in === 'path' && x.name === p), `${name}: path parameter ${p} is not declared`);
    }
    for (const q of ep.query ?? []) {
      assert.ok(params.some((x) => x.in === 'query' && x.name === q), `${name}: query parameter ${q} is not in openapi.yaml`);
    }
    for (const hd of ep.headers ?? []) {
      assert.ok(params.some((x) => x.in === 'header' && x.name === hd), `${name}: request header ${hd} is not in openapi.yaml`);
    }
    for (const hd of ep.readHeaders ?? []) {
      const ok = Object.entries(op.responses ?? {}).filter(([code]) => /^2\d\d$/.test(code))
        .some(([, r]) => Object.keys(r.headers ?? {}).some((k) => k.toLowerCase() === hd.toLowerCase()));
      assert.ok(ok, `${name}: the client reads the response header ${hd}, which no 2xx answer of openapi.yaml declares`);
    }
  }
});

test('every response field the client reads is in the response schema', () => {
  for (const [name, ep] of Object.entries(ENDPOINTS)) {
    const { op } = operation(ep);
    assert.ok(op, `${name}: not in openapi.yaml`);
    const schemas = jsonSchemas(op);
    if (ep.reads.length) assert.ok(schemas.length, `${name} reads ${ep.reads.join(', ')} but openapi.yaml gives it no JSON answer`);
    for (const s of schemas) {
      for (const field of ep.reads) {
        const r = schemaAt(s, field);
        assert.ok(!r.error, `${name} (${ep.method} ${ep.path}) reads ${field}: ${r.error}`);
      }
    }
  }
  const problem = DOC.components.schemas.Problem;
  for (const f of PROBLEM_READS) assert.ok(f in problem.properties, `ApiError reads ${f}, which Problem lacks`);
});

test('the event types and fields the client reads are those of the event stream', () => {
  const stream = DOC.paths['/api/jobs/{id}/events'].get.description.replace(/\s+/g, ' ');
  const m = /`event:` ([\w |]+),/.exec(stream);
  assert.ok(m, 'the stream description lists the event types');
  assert.deepEqual([...EVENT_TYPES].sort(), m[1].split('|').map((t) => t.trim()).sort());
  const described = eventFields();
  assert.deepEqual(Object.keys(EVENT_READS).sort(), [...EVENT_TYPES].sort());
  for (const [type, fields] of Object.entries(EVENT_READS)) {
    assert.ok(described[type], `the Event description gives no fields of ${type}`);
    for (const f of fields) assert.ok(described[type].fields.includes(f), `a ${type} event has no ${f} (Event: ${described[type].fields.join(', ')})`);
  }
});

test('the job states the client knows are the State enum', () => {
  const states = DOC.components.schemas.State.enum;
  assert.deepEqual([...KNOWN_STATES].sort(), [...states].sort());
  for (const s of [...TERMINAL_STATES, ...RESUMABLE_STATES]) assert.ok(states.includes(s), `state ${s} is not in State`);
});

test('web/src builds no API path outside the ENDPOINTS table', () => {
  const offenders = [];
  const walk = (dir) => {
    for (const e of fs.readdirSync(dir, { withFileTypes: true })) {
      const p = path.join(dir, e.name);
      if (e.isDirectory()) walk(p);
      else if (/\.js$/.test(e.name) && p !== path.join(REPO, 'web', 'src', 'api.js') && /['"`]\/api\//.test(fs.readFileSync(p, 'utf8'))) offenders.push(path.relative(REPO, p));
    }
  };
  walk(path.join(REPO, 'web', 'src'));
  assert.deepEqual(offenders, [], 'these files write /api/ paths themselves; use apiPath');
  assert.equal(apiPath('getArtifact', { id: 3, path: 'a b/c.json' }), '/api/jobs/3/artifacts/a%20b/c.json');
  assert.equal(apiPath('getMetrics', { id: 3 }, { after_id: null }), '/api/jobs/3/metrics');
  assert.equal(apiPath('getMetrics', { id: 3 }, { after_id: 17 }), '/api/jobs/3/metrics?after_id=17');
  assert.throws(() => apiPath('getMetrics', { id: 3 }, { since: 1 }), /undeclared query parameter/);
  assert.throws(() => apiPath('getJob', {}), /no id/);
});

// ---- the mock server against the document -----------------------------------------------------

const typeOf = (v) => (v === null ? 'null' : Array.isArray(v) ? 'array' : Number.isInteger(v) ? 'integer' : typeof v);

/** Errors of `value` against `schema` (types, nullable, enum, required, no undocumented keys). */
function validate(schema, value, at, errors) {
  const s = flat(schema);
  if (!s) return errors;
  if (s.oneOf) {
    const fits = s.oneOf.map((part) => validate(part, value, at, []));
    const n = fits.filter((e) => e.length === 0).length;
    if (n !== 1) {
      errors.push(n === 0
        ? `${at || 'the value'}: matches none of oneOf (${fits.map((e) => e[0]).join(' | ')})`
        : `${at || 'the value'}: matches ${n} parts of oneOf`);
    }
    return errors;
  }
  if (value === null) {
    if (!s.nullable && s.type) errors.push(`${at}: null, but not nullable`);
    return errors;
  }
  const t = typeOf(value);
  if (s.type && !(s.type === t || (s.type === 'number' && t === 'integer'))) {
    errors.push(`${at}: ${t}, expected ${s.type}`);
    return errors;
  }
  if (s.enum && !s.enum.includes(value)) errors.push(`${at}: ${JSON.stringify(value)} is not one of ${s.enum.join(', ')}`);
  if (t === 'array' && s.items) value.forEach((x, i) => validate(s.items, x, `${at}[${i}]`, errors));
  if (t === 'array' && typeof s.minItems === 'number' && value.length < s.minItems) errors.push(`${at}: ${value.length} items, at least ${s.minItems}`);
  if (t === 'array' && typeof s.maxItems === 'number' && value.length > s.maxItems) errors.push(`${at}: ${value.length} items, at most ${s.maxItems}`);
  if (typeof value === 'number' && typeof s.minimum === 'number' && value < s.minimum) errors.push(`${at}: ${value} < ${s.minimum}`);
  if (typeof value === 'number' && typeof s.maximum === 'number' && value > s.maximum) errors.push(`${at}: ${value} > ${s.maximum}`);
  if (typeof value === 'string' && s.pattern && !new RegExp(s.pattern).test(value)) errors.push(`${at}: ${JSON.stringify(value)} does not match ${s.pattern}`);
  if (t === 'object') {
    for (const r of s.required ?? []) if (!(r in value)) errors.push(`${at}: required ${r} is missing`);
    if (s.properties) {
      for (const [k, v] of Object.entries(value)) {
        if (k in s.properties) validate(s.properties[k], v, at ? `${at}.${k}` : k, errors);
        else if (s.additionalProperties !== true && typeof s.additionalProperties !== 'object') errors.push(`${at ? `${at}.` : ''}${k} is not in the schema`);
      }
    }
  }
  return errors;
}

/** Whether the document has the field (for an array step: in at least one item). */
function has(value, stepsLeft) {
  if (stepsLeft.length === 0) return value !== undefined;
  const [step, ...rest] = stepsLeft;
  if (step === '[]') return Array.isArray(value) && value.some((x) => has(x, rest));
  return value !== null && typeof value === 'object' && !Array.isArray(value) && step in value && has(value[step], rest);
}

let mock;
let session; // the live session's submission answer
const seen = {}; // operationId -> {status, type, headers, body}

/** A raw request to the mock: {status, type, headers, body}. */
async function send(name, params = {}, opts = {}) {
  const ep = ENDPOINTS[name];
  const res = await fetch(new URL(apiPath(name, params, opts.query ?? {}), mock.url), {
    method: ep.method,
    headers: { ...(opts.body !== undefined ? { 'Content-Type': 'application/json' } : {}), ...(opts.headers ?? {}) },
    body: opts.body !== undefined ? JSON.stringify(opts.body) : undefined,
    signal: AbortSignal.timeout(5000),
  });
  const type = res.headers.get('Content-Type') ?? '';
  const body = type.includes('json') ? await res.json() : Buffer.from(await res.arrayBuffer());
  return { status: res.status, ok: res.ok, type, headers: res.headers, body };
}

async function call(name, params = {}, opts = {}) {
  const r = await send(name, params, opts);
  assert.ok(r.ok, `${name}: ${r.status} ${r.type.includes('json') ? JSON.stringify(r.body) : ''}`);
  seen[name] = { status: r.status, type: r.type, headers: r.headers, body: r.body };
  return r.body;
}

async function waitFor(id, pred, what) {
  const deadline = Date.now() + 10000;
  for (;;) {
    const job = await (await fetch(new URL(`api/jobs/${id}`, mock.url))).json();
    if (pred(job)) return job;
    assert.ok(Date.now() < deadline, `job ${id} never ${what} (${job.state})`);
    await new Promise((r) => setTimeout(r, 20));
  }
}

before(async () => {
  mock = await startMockServer({ speed: 4, metricsPage: 5 });
  // a finished sampling job (metrics, clouds, frames, artifacts, log), a training job cancelled
  // while it runs and then resumed, one cancelled while queued and deleted
  const done = await call('submitJob', {}, { body: { kind: 'assets.sample', name: 'contract', config: { num_points: 300 } } });
  const train = await call('submitJob', {}, { body: { kind: 'encoder.train', name: 'contract train', config: {} } });
  const gone = await call('submitJob', {}, { body: { kind: 'assets.sample', config: {} } });
  await waitFor(train.id, (j) => j.state === 'running', 'ran');
  await call('cancelJob', { id: train.id });
  await waitFor(train.id, (j) => j.state === 'cancelled', 'was cancelled');
  await call('resumeJob', { id: train.id });
  const doneJob = await waitFor(done.id, (j) => j.state === 'succeeded', 'succeeded');
  await waitFor(gone.id, (j) => j.state === 'succeeded', 'succeeded');
  await call('deleteJob', { id: gone.id });
  // a live session (the last submission: its answer carries the control token) and a control
  session = await call('submitJob', {}, { body: { kind: 'sim.interactive', name: 'contract session', config: { frame_rate: 10, cloud_rate: 1 } } });
  await waitFor(session.id, (j) => j.state === 'running', 'ran');
  await call('sendControl', { id: session.id }, { headers: { 'X-Control-Token': session.control_token }, body: { action: 'set_goal', axis: [0, 0, 2], angle: 0.3, relative: true } });
  const id = doneJob.id;
  await call('getVersion');
  await call('listKinds');
  await call('listPresets');
  await call('listJobs', {}, { query: { limit: 200 } });
  await call('getJob', { id });
  await call('getMetrics', { id });
  await call('listArtifacts', { id });
  const snaps = await call('listSnapshots', { id });
  await call('getLog', { id }, { query: { tail: 10 } });
  await call('getArtifact', { id, path: seen.listArtifacts.body.artifacts[0].path });
  await call('getCloud', { id, sid: snaps.snapshots.find((s) => s.kind === 'cloud').sid });
  await call('getLatestFrame', { id });
  await call('streamEvents', { id }); // the job is over: the stream sends its events and ends
  // the session's live frame, then the same one again: 304
  let liveFrame;
  for (const deadline = Date.now() + 10000; ;) {
    liveFrame = await send('getLatestFrame', { id: session.id }, { query: { name: 'live' } });
    if (liveFrame.status === 200 || Date.now() > deadline) break;
    await new Promise((r) => setTimeout(r, 50));
  }
  assert.equal(liveFrame.status, 200, 'the session published a live frame');
  seen.liveFrame = liveFrame;
  seen.liveFrameAgain = await send('getLatestFrame', { id: session.id }, { query: { name: 'live' }, headers: { 'If-None-Match': liveFrame.headers.get('ETag') } });
  await call('cancelJob', { id: train.id }); // the resumed run: the last answer seen is a running job's
});

after(async () => {
  if (mock) await mock.close();
});

test('the mock answers every declared endpoint as openapi.yaml says, with every field the client reads', () => {
  for (const [name, ep] of Object.entries(ENDPOINTS)) {
    const got = seen[name];
    assert.ok(got, `the test calls ${name}`);
    const { op } = operation(ep);
    const response = op.responses[String(got.status)];
    assert.ok(response, `${name}: the mock answers ${got.status}, which openapi.yaml does not list`);
    const media = Object.keys(response.content ?? {});
    const mime = got.type.split(';')[0].trim();
    assert.ok(media.includes(mime), `${name}: the mock answers ${mime}, openapi.yaml ${media.join(' or ')}`);
    if (mime !== 'application/json') continue;
    const errors = validate(response.content[mime].schema, got.body, '', []);
    assert.deepEqual(errors, [], `${name}: the mock's answer does not match openapi.yaml`);
    for (const field of ep.reads) assert.ok(has(got.body, steps(field)), `${name}: the mock's answer has no ${field}, which the client reads`);
  }
});

test('a frame answer carries the headers the client reads; an unchanged frame is a 304', () => {
  const { liveFrame, liveFrameAgain } = seen;
  for (const hd of ENDPOINTS.getLatestFrame.readHeaders) assert.ok(liveFrame.headers.get(hd), `the frame answer has ${hd}`);
  assert.match(liveFrame.headers.get('ETag'), /^"\d+"$/);
  assert.ok(Number.isInteger(Number(liveFrame.headers.get('X-Snapshot-Step'))));
  assert.equal(liveFrameAgain.status, 304, 'If-None-Match with the ETag shown: 304');
  assert.ok(DOC.paths['/api/jobs/{id}/frames/latest'].get.responses['304'], 'openapi.yaml lists the 304');
});

test('the control bodies the session panel builds are Controls of openapi.yaml', () => {
  const control = { $ref: '#/components/schemas/Control' };
  const built = [
    axisAngleControl({ axis: ['0', '0', '1'], angle: '0.3', relative: true }).body,
    axisAngleControl({ axis: ['1', '0', '0'], angle: '-1.5', relative: false }).body,
    quaternionControl({ quaternion: ['1', '0', '0', '0'] }).body,
    stepControl('5').body,
    speedControl('0.25').body,
    viewControl('top').body,
    // the panel's own: the gizmo's goals (absolute and relative), random, reset, pause, resume
    { action: 'set_goal', quaternion: [0.988771, 0, 0, 0.149438] },
    { action: 'set_goal', quaternion: [0.988771, 0, 0, 0.149438], relative: true },
    { action: 'set_goal', random: true },
    { action: 'reset' }, { action: 'pause' }, { action: 'resume' },
  ];
  for (const b of built) assert.deepEqual(validate(control, b, 'control', []), [], JSON.stringify(b));
  // and what is not a Control is not
  for (const b of [{ action: 'set_goal' }, { action: 'set_goal', random: true, quaternion: [1, 0, 0, 0] }, { action: 'step', steps: 0 },
    { action: 'speed', factor: 9 }, { action: 'view', name: 'back' }, { action: 'pause', extra: 1 }, { action: 'jump' }]) {
    assert.notDeepEqual(validate(control, b, 'control', []), [], `${JSON.stringify(b)} is not a Control`);
  }
});

test('the mock\'s control answers: 202 as openapi.yaml says, each refusal a Problem with its status', async () => {
  const op = DOC.paths['/api/jobs/{id}/controls'].post;
  const accepted = seen.sendControl.body;
  assert.equal(accepted.job_id, session.id);
  assert.deepEqual(accepted.control.axis, [0, 0, 1], 'the axis comes back unit');
  assert.equal(accepted.control.relative, true);
  const token = { 'X-Control-Token': session.control_token };
  const other = (await send('listJobs', {}, { query: { limit: 200 } })).body.jobs.find((j) => j.kind === 'assets.sample');
  const cases = [
    [422, { id: session.id }, { headers: token, body: { action: 'set_goal', quaternion: [3, 0, 0, 0] } }, 'quaternion'],
    [422, { id: session.id }, { headers: token, body: { action: 'set_goal', axis: [0, 0, 0], angle: 1 } }, 'axis'],
    [422, { id: session.id }, { headers: token, body: { action: 'pause', now: true } }, 'now'],
    [422, { id: session.id }, { headers: token, body: { action: 'fly' } }, 'action'],
    [401, { id: session.id }, { body: { action: 'pause' } }],
    [403, { id: session.id }, { headers: { 'X-Control-Token': '0'.repeat(32) }, body: { action: 'pause' } }],
    [404, { id: 999999 }, { headers: token, body: { action: 'pause' } }],
    [409, { id: other.id }, { headers: token, body: { action: 'pause' } }],
  ];
  for (const [status, params, opts, field] of cases) {
    const r = await send('sendControl', params, opts);
    assert.equal(r.status, status, `${JSON.stringify(opts.body)}: ${r.status} ${JSON.stringify(r.body)}`);
    assert.ok(op.responses[String(status)], `openapi.yaml lists ${status}`);
    assert.equal(r.type, 'application/problem+json');
    assert.deepEqual(validate({ $ref: '#/components/schemas/Problem' }, r.body, '', []), []);
    if (field) assert.equal(r.body.field, field, `the 422 names ${field}: ${JSON.stringify(r.body)}`);
  }
  // an ended session: 409
  await send('cancelJob', { id: session.id });
  await waitFor(session.id, (j) => j.state === 'cancelled', 'was cancelled');
  const ended = await send('sendControl', { id: session.id }, { headers: token, body: { action: 'pause' } });
  assert.equal(ended.status, 409);
  assert.match(ended.body.detail, /already ended \(cancelled\)/);
  // GET never returns the token
  const job = (await send('getJob', { id: session.id })).body;
  assert.ok(!JSON.stringify(job).includes(session.control_token), 'the job document does not carry the token');
});

test('the mock\'s error answers are Problem documents', async () => {
  const res = await fetch(new URL('api/jobs/999999', mock.url));
  assert.equal(res.status, 404);
  assert.equal(res.headers.get('Content-Type'), 'application/problem+json');
  assert.deepEqual(validate({ $ref: '#/components/schemas/Problem' }, await res.json(), '', []), []);
});

test('the mock\'s events carry the fields of the Event description', () => {
  const described = eventFields();
  const events = seen.streamEvents.body.toString('utf8').split('\n\n').map((block) => {
    const type = /^event: (.*)$/m.exec(block)?.[1];
    const data = /^data: (.*)$/m.exec(block)?.[1];
    return type ? { type, data: JSON.parse(data) } : null;
  }).filter(Boolean);
  assert.ok(events.length > 10, `the stream sent events (${events.length})`);
  const types = new Set(events.map((e) => e.type));
  for (const t of EVENT_TYPES) assert.ok(types.has(t), `the finished job's stream has a ${t} event`);
  for (const { type, data } of events) {
    const d = described[type];
    assert.ok(d, `event type ${type} is not described`);
    for (const k of Object.keys(data)) assert.ok(d.fields.includes(k), `a ${type} event carries ${k}, which the Event description does not list`);
    for (const k of d.fields) if (!d.optional.includes(k)) assert.ok(k in data, `a ${type} event lacks ${k}`);
    for (const k of EVENT_READS[type]) if (!d.marked.includes(k)) assert.ok(k in data, `a ${type} event lacks ${k}, which the client reads`);
    if (type === 'snapshot') assert.deepEqual(validate({ $ref: '#/components/schemas/Snapshot' }, data, 'snapshot', []), []);
  }
});

test('the client\'s readers take the mock\'s answers whole', () => {
  const job = seen.getJob.body;
  const j = normalizeJob(job);
  assert.deepEqual([j.id, j.kind, j.name, j.state, j.fraction], [String(job.id), job.kind, job.name, 'succeeded', 1]);
  assert.equal(j.created.getTime(), job.created_at * 1000);
  assert.deepEqual(j.config, job.spec.config);
  const list = normalizeJobList(seen.listJobs.body);
  assert.equal(list.jobs.length, seen.listJobs.body.jobs.length);
  assert.equal(list.total, seen.listJobs.body.total);
  assert.equal(normalizeMetrics(seen.getMetrics.body).length, seen.getMetrics.body.metrics.length);
  assert.ok(seen.getMetrics.body.metrics.length > 0);
  assert.deepEqual(normalizeArtifacts(seen.listArtifacts.body).map((a) => a.path), seen.listArtifacts.body.artifacts.map((a) => a.path));
  assert.deepEqual(normalizeSnapshotList(seen.listSnapshots.body).map((s) => s.sid), seen.listSnapshots.body.snapshots.map((s) => String(s.sid)));
  assert.equal(normalizePresets(seen.listPresets.body).length, seen.listPresets.body.presets.filter((p) => p.spec).length);
});
