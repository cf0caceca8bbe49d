// A stand-in for `reorient serve`, for developing and testing the dashboard without the C++
// server: the HTTP interface of docs (design.md) with fake jobs that emit metrics, progress,
// logs, binary point clouds, PNG frames and artifacts on a timer, and a fake live session
// (`sim.interactive`, mock_session.mjs) that takes the controls of
// docs/interactive_contract.md. Test fixture only: nothing here is shipped with the dashboard.
//
//   node tests/browser/mock_server.mjs [--port 8090] [--host 127.0.0.1] [--web web/dist]
//                                      [--token T] [--speed 1]
//
// Prints "mock serving on http://HOST:PORT/" once listening. Also importable:
// startMockServer({port, host, webDir, token, speed, metricsPage}) -> {url, port, close()}
// (metricsPage: rows per page of GET .../metrics, to exercise the client's paging).

import http from 'node:http';
import fs from 'node:fs';
import path from 'node:path';
import zlib from 'node:zlib';
import { fileURLToPath } from 'node:url';
import crypto from 'node:crypto';
import { DIAGNOSTIC_KINDS, rng, runDiagnostic } from './mock_diagnostics.mjs';
import { ControlError, INTERACTIVE_KIND, MockSession, validateControl } from './mock_session.mjs';

const HERE = path.dirname(fileURLToPath(import.meta.url));
const REPO = path.resolve(HERE, '..', '..');

// ---- job kinds -------------------------------------------------------------------------------

const OBJECTS = ['peach', 'pear', 'rubiks_cube', 'tuna_can', 'medium_clamp', 'scissors', 'large_marker'];

const KINDS = [
  {
    kind: 'assets.sample',
    description: "Sample an object's coloured surface cloud at an orientation; write PLY + PNG preview",
    schema: {
      type: 'object', additionalProperties: false,
      // the real kind's schema (engine/assets/sample_job.h), as `reorient kinds` prints it
      properties: {
        object: { type: 'string', enum: OBJECTS, description: 'library object to sample (ignored when mesh_path is set)', default: 'rubiks_cube' },
        mesh_path: { type: 'string', minLength: 1, description: 'a Wavefront OBJ file to sample instead of the library object', default: null, nullable: true },
        orientation: { type: 'array', items: { type: 'number' }, minItems: 4, maxItems: 4, description: 'orientation (w, x, y, z) applied to the object; null = uniformly random from the seed', default: null, nullable: true },
        seed: { type: 'integer', minimum: 0, description: 'seed of the random orientation and of the surface sampling', default: 0 },
        num_points: { type: 'integer', minimum: 1, maximum: 1000000, description: 'points sampled on the surface (area-weighted)', default: 1024 },
        normalise: { type: 'boolean', description: 'centre on the centroid and scale into the unit sphere', default: false },
        ply_format: { type: 'string', enum: ['binary', 'ascii'], description: 'encoding of artifacts/cloud.ply', default: 'binary' },
        preview_size: { type: 'integer', minimum: 64, maximum: 2048, description: 'width and height of artifacts/preview.png (pixels)', default: 480 },
      },
    },
    steps: 12,
    stepMs: 120,
  },
  {
    kind: 'encoder.train',
    description: 'Train the rotation-aware encoder (mock: emits fake curves)',
    schema: {
      type: 'object', additionalProperties: false,
      properties: {
        object: { type: 'string', enum: OBJECTS, default: 'peach', description: 'training object' },
        epochs: { type: 'integer', minimum: 1, default: 40, description: 'training epochs' },
        batch_size: { type: 'integer', minimum: 1, maximum: 4096, default: 32 },
        use_colour: { type: 'boolean', default: true, description: 'feed rgb to the encoder' },
        init_checkpoint: { type: 'string', nullable: true, default: null, description: 'start from this checkpoint' },
        optimizer: {
          type: 'object', additionalProperties: false, description: 'Adam settings',
          properties: {
            lr: { type: 'number', exclusiveMinimum: 0, default: 0.001, description: 'learning rate' },
            betas: { type: 'array', items: { type: 'number', minimum: 0, exclusiveMaximum: 1 }, minItems: 2, maxItems: 2, default: [0.9, 0.999] },
            schedule: { type: 'string', enum: ['constant', 'cosine'], default: 'cosine' },
          },
        },
      },
    },
    steps: 60,
    stepMs: 150,
  },
  // diagnostics.sweep, .axis_cosine, .tsne, .symmetry, .calibration (mock_diagnostics.mjs)
  ...DIAGNOSTIC_KINDS,
  {
    // what the engine's policy.eval / sim.rollout of a vision policy publish: per step the
    // observed and the goal cloud (`obs_<object>_current`, `obs_<object>_goal`), the latent
    // distance |z_cur - z_goal| and the true geodesic distance d_R (rad); a scene cloud now and
    // then; rendered frames only when asked for
    kind: 'policy.eval',
    description: 'Evaluate a vision policy (mock: current/goal observation clouds, latent and geodesic distance per step)',
    schema: {
      type: 'object', additionalProperties: false,
      properties: {
        object: { type: 'string', enum: OBJECTS, default: 'rubiks_cube', description: 'object to reorient' },
        steps: { type: 'integer', minimum: 1, maximum: 100000, default: 40, description: 'policy steps (episodes of 20 steps)' },
        num_points: { type: 'integer', minimum: 16, maximum: 20000, default: 800, description: 'points of each observation cloud' },
        frames_from_step: { type: 'integer', minimum: 1, nullable: true, default: null, description: 'publish a rendered frame every 4 steps from this step on (null: no frames)' },
      },
    },
    steps: 40,
    stepMs: 250,
    vision: true,
  },
  // a live session steered by controls (mock_session.mjs)
  INTERACTIVE_KIND,
];

function defaultsOf(schema) {
  return resolve(schema, {}, 'config');
}

class ValidationError extends Error {
  constructor(field, message) {
    super(`${field}: ${message}`);
    this.field = field;
    this.detail = `${field}: ${message}`;
  }
}

const typeName = (v) => (v === null ? 'null' : Array.isArray(v) ? 'array' : typeof v === 'number' ? `number ${v}` : typeof v === 'string' ? `string ${JSON.stringify(v)}` : typeof v);

function checkNumber(s, v, p) {
  if (typeof s.minimum === 'number' && v < s.minimum) throw new ValidationError(p, `must be >= ${s.minimum}, got ${v}`);
  if (typeof s.exclusiveMinimum === 'number' && v <= s.exclusiveMinimum) throw new ValidationError(p, `must be > ${s.exclusiveMinimum}, got ${v}`);
  if (typeof s.maximum === 'number' && v > s.maximum) throw new ValidationError(p, `must be <= ${s.maximum}, got ${v}`);
  if (typeof s.exclusiveMaximum === 'number' && v >= s.exclusiveMaximum) throw new ValidationError(p, `must be < ${s.exclusiveMaximum}, got ${v}`);
}

/** Resolve a value against a schema (defaults filled in) or throw naming the field. */
function resolve(s, v, p) {
  if (s.type === 'object' && !s.properties) {
    // a free-form object (the engine's nested configs the mock does not model): kept as given
    if (v === undefined) return s.default ?? {};
    if (v === null || typeof v !== 'object' || Array.isArray(v)) throw new ValidationError(p, `expected object, got ${typeName(v)}`);
    return v;
  }
  if (v === undefined) {
    if (s.type === 'object' && s.properties) return resolve(s, {}, p);
    return s.nullable ? null : s.default; // an unset optional field stays empty, as in the engine
  }
  if (v === null) {
    if (s.nullable) return null;
    throw new ValidationError(p, `expected ${s.type}, got null`);
  }
  switch (s.type) {
    case 'object': {
      if (typeof v !== 'object' || Array.isArray(v)) throw new ValidationError(p, `expected object, got ${typeName(v)}`);
      for (const k of Object.keys(v)) {
        if (!(k in s.properties)) throw new ValidationError(`${p}.${k}`, `unknown key; valid keys: ${Object.keys(s.properties).join(', ')}`);
      }
      const out = {};
      for (const [k, sub] of Object.entries(s.properties)) out[k] = resolve(sub, v[k], `${p}.${k}`);
      return out;
    }
    case 'integer':
      if (typeof v !== 'number' || !Number.isInteger(v)) throw new ValidationError(p, `expected integer, got ${typeName(v)}`);
      checkNumber(s, v, p);
      return v;
    case 'number':
      if (typeof v !== 'number' || !Number.isFinite(v)) throw new ValidationError(p, `expected number, got ${typeName(v)}`);
      checkNumber(s, v, p);
      return v;
    case 'boolean':
      if (typeof v !== 'boolean') throw new ValidationError(p, `expected boolean, got ${typeName(v)}`);
      return v;
    case 'string':
      if (typeof v !== 'string') throw new ValidationError(p, `expected string, got ${typeName(v)}`);
      if (s.enum && !s.enum.includes(v)) throw new ValidationError(p, `must be one of ${s.enum.join(', ')}, got ${JSON.stringify(v)}`);
      if (s.minLength && v.length < s.minLength) throw new ValidationError(p, 'must not be empty');
      return v;
    case 'array':
      if (!Array.isArray(v)) throw new ValidationError(p, `expected array, got ${typeName(v)}`);
      if (s.minItems !== undefined && v.length < s.minItems) throw new ValidationError(p, `needs at least ${s.minItems} items, got ${v.length}`);
      if (s.maxItems !== undefined && v.length > s.maxItems) throw new ValidationError(p, `takes at most ${s.maxItems} items, got ${v.length}`);
      return v.map((x, i) => resolve(s.items, x, `${p}[${i}]`));
    default:
      return v;
  }
}

function validateSpec(spec) {
  if (!spec || typeof spec !== 'object' || Array.isArray(spec)) throw new ValidationError('spec', 'expected a JSON object');
  for (const k of Object.keys(spec)) if (!['kind', 'config', 'name', 'limits'].includes(k)) throw new ValidationError(k, 'unknown key; valid keys: kind, config, name, limits');
  const kind = KINDS.find((k) => k.kind === spec.kind);
  if (!kind) throw new ValidationError('kind', `unknown kind ${JSON.stringify(spec.kind)}; known: ${KINDS.map((k) => k.kind).join(', ')}`);
  if (spec.name !== undefined && typeof spec.name !== 'string') throw new ValidationError('name', 'expected string');
  return { kind, name: spec.name ?? '', config: resolve(kind.schema, spec.config ?? {}, 'config') };
}

// ---- fake payloads ---------------------------------------------------------------------------

/** RCLD v1: two clouds (a coloured cube shell and a ring), rotated by `angle` about z. */
export function encodeCloud(groups) {
  const count = groups.reduce((n, g) => n + g.length, 0);
  const header = 20 + 4 * groups.length;
  const buf = Buffer.alloc(header + 15 * count);
  buf.write('RCLD', 0, 'latin1');
  buf.writeUInt32LE(1, 4);
  buf.writeUInt32LE(count, 8);
  buf.writeUInt32LE(3, 12);
  buf.writeUInt32LE(groups.length, 16);
  groups.forEach((g, i) => buf.writeUInt32LE(g.length, 20 + 4 * i));
  let i = 0;
  for (const g of groups) {
    for (const p of g) {
      buf.writeFloatLE(p[0], header + 12 * i);
      buf.writeFloatLE(p[1], header + 12 * i + 4);
      buf.writeFloatLE(p[2], header + 12 * i + 8);
      buf.writeUInt8(p[3], header + 12 * count + 3 * i);
      buf.writeUInt8(p[4], header + 12 * count + 3 * i + 1);
      buf.writeUInt8(p[5], header + 12 * count + 3 * i + 2);
      i++;
    }
  }
  return buf;
}

function fakeClouds(n, angle, seed) {
  const r = rng(seed + 1);
  const c = Math.cos(angle);
  const sn = Math.sin(angle);
  const rot = (x, y, z) => [c * x - sn * y, sn * x + c * y, z];
  const cube = [];
  for (let i = 0; i < n; i++) {
    const face = Math.floor(r() * 6);
    const u = r() - 0.5;
    const v = r() - 0.5;
    const axis = face >> 1;
    const sign = face & 1 ? 0.5 : -0.5;
    const q = axis === 0 ? [sign, u, v] : axis === 1 ? [u, sign, v] : [u, v, sign];
    const colors = [[200, 40, 40], [240, 140, 20], [30, 150, 60], [30, 80, 200], [235, 220, 40], [245, 245, 245]];
    cube.push([...rot(q[0] * 0.06, q[1] * 0.06, q[2] * 0.06), ...colors[face]]);
  }
  const ring = [];
  for (let i = 0; i < Math.floor(n / 3); i++) {
    const t = (2 * Math.PI * i) / Math.floor(n / 3);
    ring.push([...rot(0.07 * Math.cos(t), 0.07 * Math.sin(t), -0.045 + 0.004 * r()), 120, 120, 130]);
  }
  return [cube, ring];
}

const CRC_TABLE = (() => {
  const t = new Uint32Array(256);
  for (let n = 0; n < 256; n++) {
    let c = n;
    for (let k = 0; k < 8; k++) c = c & 1 ? 0xedb88320 ^ (c >>> 1) : c >>> 1;
    t[n] = c >>> 0;
  }
  return t;
})();

function crc32(buf) {
  let c = 0xffffffff;
  for (const b of buf) c = CRC_TABLE[(c ^ b) & 0xff] ^ (c >>> 8);
  return (c ^ 0xffffffff) >>> 0;
}

function pngChunk(type, data) {
  const len = Buffer.alloc(4);
  len.writeUInt32BE(data.length);
  const td = Buffer.concat([Buffer.from(type, 'latin1'), data]);
  const crc = Buffer.alloc(4);
  crc.writeUInt32BE(crc32(td));
  return Buffer.concat([len, td, crc]);
}

/** An RGB PNG of the clouds seen from above. */
export function renderFramePng(groups, w = 160, hgt = 120) {
  const px = Buffer.alloc(w * hgt * 3, 236);
  for (const g of groups) {
    for (const p of g) {
      const x = Math.round(w / 2 + p[0] * 900);
      const y = Math.round(hgt / 2 - p[1] * 900);
      if (x < 0 || y < 0 || x >= w || y >= hgt) continue;
      const o = 3 * (y * w + x);
      px[o] = p[3];
      px[o + 1] = p[4];
      px[o + 2] = p[5];
    }
  }
  const raw = Buffer.alloc((w * 3 + 1) * hgt);
  for (let y = 0; y < hgt; y++) px.copy(raw, y * (w * 3 + 1) + 1, y * w * 3, (y + 1) * w * 3);
  const ihdr = Buffer.alloc(13);
  ihdr.writeUInt32BE(w, 0);
  ihdr.writeUInt32BE(hgt, 4);
  ihdr[8] = 8;
  ihdr[9] = 2;
  return Buffer.concat([Buffer.from([137, 80, 78, 71, 13, 10, 26, 10]), pngChunk('IHDR', ihdr),
    pngChunk('IDAT', zlib.deflateSync(raw)), pngChunk('IEND', Buffer.alloc(0))]);
}

// ---- the store -------------------------------------------------------------------------------

const TERMINAL = new Set(['succeeded', 'failed', 'cancelled', 'interrupted']);

class Job {
  static nextSnapshotId = 1;

  constructor(id, kind, name, config, speed) {
    this.id = id;
    this.kind = kind;
    this.name = name;
    this.config = config;
    this.speed = speed;
    this.state = 'queued';
    this.progress = 0;
    this.message = 'queued';
    this.created_at = new Date().toISOString();
    this.started_at = null;
    this.finished_at = null;
    this.error = null;
    this.summary = {};
    this.cancel_requested = false;
    this.step = 0;
    this.events = []; // {id, type, data}
    this.metrics = [];
    this.log = [];
    this.snapshots = new Map(); // sid -> {meta, bytes, mime}
    this.artifacts = new Map(); // path -> Buffer
    this.listeners = new Set();
    this.timer = null;
    this.nextEventId = 1;
    // a live session: the token returned once, at submission; its session while it runs
    this.controlToken = kind.interactive ? crypto.randomBytes(16).toString('hex') : null;
    this.session = null;
    this.byName = new Map(); // snapshot name -> sids, oldest first (a session prunes them)
  }

  /** Seconds left, extrapolated (null when unknown). */
  etaS() {
    return this.state === 'running' && this.progress > 0 && this.started_at
      ? ((Date.now() - Date.parse(this.started_at)) / 1000) * (1 - this.progress) / this.progress : null;
  }

  toJSON() {
    const eta = this.etaS();
    const secs = (iso) => (iso ? Date.parse(iso) / 1000 : null);
    // the shape of the real server's job document (server/store.cpp Job::to_json)
    return {
      id: Number(this.id), kind: this.kind.kind, name: this.name, state: this.state,
      created_at: secs(this.created_at), started_at: secs(this.started_at), finished_at: secs(this.finished_at),
      progress: { fraction: this.progress, message: this.message, eta_s: eta },
      error: this.error, spec: { kind: this.kind.kind, name: this.name, config: this.config },
      summary: this.summary, cancel_requested: this.cancel_requested,
    };
  }

  emit(type, data) {
    // like the real server (server/sse.cpp), every event but a metric carries its time
    const ev = { id: this.nextEventId++, type, data: type === 'metric' ? data : { ...data, time: Date.now() / 1000 } };
    this.events.push(ev);
    for (const l of this.listeners) l(ev);
  }

  setState(state, extra = {}) {
    this.state = state;
    Object.assign(this, extra);
    if (TERMINAL.has(state)) this.finished_at = new Date().toISOString();
    this.emit('state', { state, ...(this.error ? { error: this.error } : {}) });
    if (TERMINAL.has(state)) for (const l of this.listeners) l(null);
  }

  logLine(line) {
    const l = `${new Date().toISOString()} ${line}`;
    this.log.push(l);
    this.emit('log', { line: l });
  }

  start() {
    if (this.state !== 'queued') return;
    this.started_at = this.started_at ?? new Date().toISOString();
    this.message = `step ${this.step}/${this.kind.steps}`;
    this.setState('running');
    this.logLine(`running ${this.kind.kind} ${JSON.stringify(this.config)}`);
    if (this.kind.interactive) this.startSession();
    this.timer = setInterval(() => this.tick(), Math.max(10, this.kind.stepMs / this.speed));
  }

  tick() {
    if (this.kind.interactive) return this.session.advance(Date.now());
    if (this.kind.diagnostic) return this.diagnosticTick();
    if (this.kind.vision) return this.visionTick();
    const total = this.kind.steps;
    this.step++;
    const s = this.step;
    const seed = this.config.seed ?? 0;
    const noise = rng(seed * 1000 + s)() - 0.5;
    const wall = Date.now() / 1000;
    for (const [name, value] of [['loss', 1.5 * Math.exp(-s / (total / 3)) + 0.05 + 0.08 * noise], ['angle_error_deg', 40 * Math.exp(-s / (total / 2)) + 2 + 3 * noise]]) {
      const m = { step: s, name, value, wall_time: wall };
      this.emit('metric', m);
      this.metrics.push({ id: this.nextEventId - 1, ...m }); // id: the event row, the paging cursor
    }
    this.progress = s / total;
    this.message = `step ${s}/${total} loss ${this.metrics[this.metrics.length - 2].value.toFixed(3)}`;
    this.emit('progress', { fraction: this.progress, message: this.message, eta_s: this.etaS() });
    if (s % 4 === 0 || s === total) {
      const n = Math.min(this.config.num_points ?? 1500, 20000);
      const groups = fakeClouds(n, (s / total) * Math.PI, seed);
      this.snapshot('cloud', 'sample', s, encodeCloud(groups), 'application/x-reorient-cloud');
      this.snapshot('frame', 'camera_top', s, renderFramePng(groups), 'image/png');
      this.logLine(`step ${s}: published cloud of ${groups[0].length + groups[1].length} points`);
    }
    if (s >= total) {
      clearInterval(this.timer);
      this.timer = null;
      const ply = `ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 0\n`;
      this.addArtifact('cloud.ply', Buffer.from(ply));
      this.summary = { final_loss: this.metrics[this.metrics.length - 2].value, steps: total, object: this.config.object };
      this.addArtifact('summary.json', Buffer.from(JSON.stringify(this.summary, null, 2)));
      this.logLine('done');
      this.message = 'done';
      this.setState('succeeded');
    }
  }

  /** A vision policy's evaluation: the object turns towards a goal orientation about z in
   * episodes of 20 steps; every 2nd step the observed and the goal cloud, every step the latent
   * and the geodesic distance. */
  visionTick() {
    const total = this.config.steps;
    this.step++;
    const s = this.step;
    const episode = Math.floor((s - 1) / 20);
    const t = (s - 1) % 20;
    const goalAngle = 0.9 + 1.3 * episode;
    const geodesic = (2.4 - 0.3 * (episode % 3)) * Math.exp(-t / 6);
    const angle = goalAngle - geodesic;
    const noise = rng(s * 7919 + 13)() - 0.5;
    const wall = Date.now() / 1000;
    for (const [name, value] of [['latent_distance', 0.6 * geodesic + 0.05 + 0.04 * noise], ['geodesic_distance', geodesic], ['reward', -geodesic]]) {
      const m = { step: s, name, value, wall_time: wall };
      this.emit('metric', m);
      this.metrics.push({ id: this.nextEventId - 1, ...m });
    }
    this.progress = s / total;
    this.message = `step ${s}/${total} d_R ${geodesic.toFixed(3)} rad`;
    this.emit('progress', { fraction: this.progress, message: this.message, eta_s: this.etaS() });
    const n = this.config.num_points;
    const obs = this.config.object;
    if (s % 2 === 0 || s === total) {
      this.snapshot('cloud', `obs_${obs}_current`, s, encodeCloud([fakeClouds(n, angle, 0)[0]]), 'application/x-reorient-cloud');
      this.snapshot('cloud', `obs_${obs}_goal`, s, encodeCloud([fakeClouds(n, goalAngle, 0)[0]]), 'application/x-reorient-cloud');
    }
    if (s % 8 === 0) this.snapshot('cloud', 'scene', s, encodeCloud(fakeClouds(n, angle, 1)), 'application/x-reorient-cloud');
    const from = this.config.frames_from_step;
    if (from !== null && s >= from && (s - from) % 4 === 0) {
      this.snapshot('frame', 'eval_camera', s, renderFramePng(fakeClouds(600, angle, 0)), 'image/png');
    }
    if (s >= total) {
      clearInterval(this.timer);
      this.timer = null;
      this.summary = { steps: total, object: obs, final_geodesic_distance: geodesic };
      this.addArtifact('eval.json', Buffer.from(JSON.stringify(this.summary, null, 2)));
      this.logLine('done');
      this.message = 'done';
      this.setState('succeeded');
    }
  }

  /** A live session (mock_session.mjs) publishing through this job; controls sent while the
   * job was queued wait in `pendingControls` and are applied at its first tick. */
  startSession() {
    const pending = this.session?.pending ?? [];
    this.session = new MockSession(this.config, {
      jobId: this.id,
      metric: (step, name, value) => {
        const m = { step, name, value, wall_time: Date.now() / 1000 };
        this.emit('metric', m);
        this.metrics.push({ id: this.nextEventId - 1, ...m });
      },
      snapshot: (kind, name, step, bytes, mime) => this.snapshot(kind, name, step, bytes, mime),
      log: (line) => this.logLine(line),
      progress: (fraction, message) => {
        this.progress = fraction;
        this.message = message;
        this.emit('progress', { fraction, message, eta_s: null });
      },
      end: (state, summary) => {
        clearInterval(this.timer);
        this.timer = null;
        this.summary = summary;
        this.addArtifact('session.json', Buffer.from(JSON.stringify(summary, null, 2)));
        this.logLine(`session ended: ${JSON.stringify(summary)}`);
        this.message = `ended after ${summary.ticks} ticks`;
        this.setState(state);
      },
      renderPng: (groups, w, hgt) => renderFramePng(groups, w, hgt),
      encodeCloud,
    });
    this.session.pending.push(...pending);
    this.session.nextId = Math.max(this.session.nextId, ...pending.map((c) => c.id + 1));
    this.session.start(Date.now());
  }

  /** A control for this job (validated): → {status, body} of the answer. */
  control(control) {
    if (!this.session) {
      // queued: the session starts with it
      this.session = { pending: [], nextId: 1, submit(c) {
        const id = this.nextId++;
        this.pending.push({ id, control: c });
        return { id };
      } };
    }
    const r = this.session.submit(control);
    if (r.conflict) return { status: 409, detail: r.conflict };
    return { status: 202, body: { control_id: r.id, job_id: Number(this.id), control } };
  }

  /** A diagnostics job: progress per step, then its JSON (and PNG) artifacts and summary. */
  diagnosticTick() {
    const total = this.kind.steps;
    this.step++;
    this.progress = this.step / total;
    this.message = `diagnosing ${this.config.objects.join(', ')}`;
    this.emit('progress', { fraction: this.progress, message: this.message, eta_s: this.etaS() });
    if (this.step < total) return;
    clearInterval(this.timer);
    this.timer = null;
    const seed = this.config.seed ?? 0;
    const { artifacts, summary } = runDiagnostic(this.kind.kind, this.config, (k) => renderFramePng(fakeClouds(600, (k + 1) * 0.7, seed)));
    for (const [p, bytes] of artifacts) this.addArtifact(p, bytes);
    this.summary = summary;
    this.logLine(`wrote ${artifacts.map(([p]) => p).join(', ')}`);
    this.message = 'done';
    this.setState('succeeded');
  }

  snapshot(kind, name, step, bytes, mime) {
    const sid = Job.nextSnapshotId++; // unique across jobs, like store row ids
    const meta = { sid, kind, name, step, mime, size: bytes.length };
    this.snapshots.set(String(sid), { meta, bytes, mime });
    if (this.kind.interactive) {
      // like the real server, older snapshots of one name are pruned (a session makes many)
      const sids = this.byName.get(name) ?? [];
      sids.push(String(sid));
      while (sids.length > 30) this.snapshots.delete(sids.shift());
      this.byName.set(name, sids);
    }
    this.emit('snapshot', meta);
  }

  addArtifact(p, bytes) {
    this.artifacts.set(p, bytes);
    this.emit('artifact', { path: p, size: bytes.length });
  }

  /** Like the real server: a queued job is cancelled at once (200), a running one is asked to
   * stop (202, cancel_requested) and ends a moment later. null when already terminal. */
  cancel() {
    if (TERMINAL.has(this.state)) return null;
    const stop = () => {
      if (this.timer) clearInterval(this.timer);
      this.timer = null;
      this.cancel_requested = false;
      if (this.kind.interactive && this.session?.summary) this.summary = this.session.summary(Date.now());
      this.logLine('cancelled by request');
      this.message = `cancelled at step ${this.step}`;
      this.setState('cancelled');
    };
    if (this.state === 'queued') {
      stop();
      return { status: 200, body: { id: Number(this.id), state: 'cancelled' } };
    }
    if (!this.cancel_requested) {
      this.cancel_requested = true;
      setTimeout(() => this.state === 'running' && stop(), 200 / this.speed);
    }
    return { status: 202, body: { id: Number(this.id), state: 'running', cancel_requested: true } };
  }

  resume() {
    if (!['cancelled', 'failed', 'interrupted'].includes(this.state)) return false;
    this.finished_at = null;
    this.logLine(`resuming from step ${this.step}`);
    this.setState('queued');
    setTimeout(() => this.start(), 50);
    return true;
  }
}

// ---- HTTP ------------------------------------------------------------------------------------

const MIME = { '.html': 'text/html; charset=utf-8', '.js': 'text/javascript', '.css': 'text/css', '.json': 'application/json', '.png': 'image/png', '.svg': 'image/svg+xml', '.ply': 'application/octet-stream' };

function loadPresets() {
  const dir = path.join(REPO, 'configs');
  const out = [];
  let files = [];
  try {
    files = fs.readdirSync(dir).filter((f) => f.endsWith('.json')).sort();
  } catch {
    return out;
  }
  for (const f of files) {
    try {
      out.push({ name: f.replace(/\.json$/, ''), file: `configs/${f}`, spec: JSON.parse(fs.readFileSync(path.join(dir, f), 'utf8')) });
    } catch {
      // skip unreadable presets
    }
  }
  return out;
}

function knownParams(method, p) {
  if (method !== 'GET') return [];
  if (p === '/api/jobs') return ['state', 'kind', 'limit', 'offset'];
  if (/^\/api\/jobs\/[^/]+\/metrics$/.test(p)) return ['name', 'since_step', 'after_id', 'limit', 'format'];
  if (/^\/api\/jobs\/[^/]+\/log$/.test(p)) return ['tail'];
  if (/^\/api\/jobs\/[^/]+\/events$/.test(p)) return ['last_event_id', 'types'];
  if (/^\/api\/jobs\/[^/]+\/snapshots$/.test(p)) return ['kind', 'limit'];
  if (/^\/api\/jobs\/[^/]+\/frames\/latest$/.test(p)) return ['name'];
  return [];
}

export function startMockServer({ port = 0, host = '127.0.0.1', webDir = path.join(REPO, 'web', 'dist'), token = '', speed = 1, metricsPage = 10000 } = {}) {
  const jobs = new Map();
  const idempotency = new Map();
  let nextId = 1;
  const presets = loadPresets();
  const sockets = new Set();

  const json = (res, status, body, headers = {}) => {
    res.writeHead(status, { 'Content-Type': 'application/json', 'Cache-Control': 'no-store', ...headers });
    res.end(JSON.stringify(body));
  };
  const problem = (res, status, title, detail, field) => {
    res.writeHead(status, { 'Content-Type': 'application/problem+json', ...(status === 401 ? { 'WWW-Authenticate': 'Bearer' } : {}) });
    res.end(JSON.stringify({ type: 'about:blank', title, status, detail, ...(field ? { field } : {}) }));
  };

  const readBody = (req) => new Promise((resolve, reject) => {
    const chunks = [];
    let size = 0;
    req.on('data', (c) => {
      size += c.length;
      if (size > 1 << 20) reject(new Error('too large'));
      else chunks.push(c);
    });
    req.on('end', () => resolve(Buffer.concat(chunks).toString('utf8')));
    req.on('error', reject);
  });

  function serveStatic(req, res, pathname) {
    const rel = pathname === '/' ? 'index.html' : decodeURIComponent(pathname).replace(/^\/+/, '');
    const file = path.resolve(webDir, rel);
    if (!file.startsWith(path.resolve(webDir) + path.sep) || !fs.existsSync(file) || !fs.statSync(file).isFile()) {
      return problem(res, 404, 'Not Found', `GET ${pathname}`);
    }
    res.writeHead(200, { 'Content-Type': MIME[path.extname(file)] ?? 'application/octet-stream' });
    fs.createReadStream(file).pipe(res);
  }

  function streamEvents(req, res, job, url) {
    const last = Number(req.headers['last-event-id'] ?? url.searchParams.get('last_event_id') ?? 0) || 0;
    const types = (url.searchParams.get('types') ?? '').split(',').filter(Boolean);
    const wanted = (e) => types.length === 0 || types.includes(e.type);
    const backlog = job.events.filter((e) => e.id > last && wanted(e));
    res.writeHead(200, { 'Content-Type': 'text/event-stream', 'Cache-Control': 'no-store', Connection: 'keep-alive' });
    res.write('retry: 1000\n\n');
    const send = (ev) => {
      if (ev === null) {
        res.end();
        return;
      }
      if (!wanted(ev)) return;
      res.write(`id: ${ev.id}\nevent: ${ev.type}\ndata: ${JSON.stringify(ev.data)}\n\n`);
    };
    for (const ev of backlog) send(ev);
    if (TERMINAL.has(job.state)) return res.end();
    job.listeners.add(send);
    const ping = setInterval(() => res.write(': keep-alive\n\n'), 15000);
    req.on('close', () => {
      clearInterval(ping);
      job.listeners.delete(send);
    });
  }

  /** POST /api/jobs/{id}/controls: the checks in the contract's order, then the session's answer. */
  async function sendControl(req, res, job) {
    if (!job.kind.interactive) return problem(res, 409, 'Conflict', `job ${job.id} is a ${job.kind.kind} job: only sim.interactive sessions take controls`);
    const given = req.headers['x-control-token'];
    const holder = `only the holder of job ${job.id}'s control token may send controls`;
    if (!given) return problem(res, 401, 'Unauthorized', `${holder} (no X-Control-Token)`);
    if (given !== job.controlToken) return problem(res, 403, 'Forbidden', holder);
    if (TERMINAL.has(job.state)) return problem(res, 409, 'Conflict', `job ${job.id} already ended (${job.state})`);
    let body;
    try {
      body = JSON.parse(await readBody(req));
    } catch (e) {
      return problem(res, 400, 'Bad Request', `invalid JSON: ${e.message}`);
    }
    let control;
    try {
      control = validateControl(body);
    } catch (e) {
      if (e instanceof ControlError) return problem(res, 422, 'Invalid control', e.detail, e.field);
      throw e;
    }
    const r = job.control(control);
    if (r.status === 409) return problem(res, 409, 'Conflict', r.detail);
    return json(res, 202, r.body);
  }

  async function handle(req, res) {
    const url = new URL(req.url, 'http://mock');
    const p = url.pathname;
    if (!p.startsWith('/api/')) {
      if (req.method !== 'GET' && req.method !== 'HEAD') return problem(res, 405, 'Method Not Allowed', `${req.method} ${p}`);
      return serveStatic(req, res, p);
    }
    if (token && p !== '/api/health') {
      const auth = req.headers.authorization ?? '';
      const given = auth.startsWith('Bearer ') ? auth.slice(7) : req.method === 'GET' ? url.searchParams.get('access_token') : null;
      if (given !== token) return problem(res, 401, 'Unauthorized', 'a valid Bearer token is required');
    }
    // like the real server, unknown query parameters are errors (catches client typos)
    const known = knownParams(req.method, p);
    for (const k of url.searchParams.keys()) {
      if (k !== 'access_token' && !known.includes(k)) return problem(res, 400, 'Bad Request', `unknown query parameter "${k}" (known: ${known.join(', ') || 'none'})`, k);
    }
    const m = p.match(/^\/api\/jobs\/([^/]+)(?:\/(.*))?$/);
    if (p === '/api/health') return json(res, 200, { status: 'ok' });
    if (p === '/api/version') return json(res, 200, { name: 'reorient', version: '0.0.0-mock' });
    if (p === '/api/kinds') return json(res, 200, KINDS.map((k) => ({ kind: k.kind, description: k.description, schema: k.schema, defaults: defaultsOf(k.schema) })));
    if (p === '/api/presets') return json(res, 200, { presets });
    if (p === '/api/jobs' && req.method === 'POST') {
      const key = req.headers['idempotency-key'];
      if (key && idempotency.has(key)) {
        const id = idempotency.get(key);
        const token = jobs.get(id)?.controlToken;
        return json(res, 200, { id: Number(id), state: jobs.get(id)?.state ?? 'queued', url: `/api/jobs/${id}`, created: false, ...(token ? { control_token: token } : {}) });
      }
      let spec;
      try {
        spec = JSON.parse(await readBody(req));
      } catch (e) {
        return problem(res, 400, 'Bad Request', `invalid JSON: ${e.message}`);
      }
      let v;
      try {
        v = validateSpec(spec);
      } catch (e) {
        if (e instanceof ValidationError) return problem(res, 422, 'Invalid configuration', e.detail, e.field);
        throw e;
      }
      const id = String(nextId++);
      const job = new Job(id, v.kind, v.name, v.config, speed);
      jobs.set(id, job);
      if (key) idempotency.set(key, id);
      setTimeout(() => job.start(), 100 / speed);
      // a live session's control token: in this answer only (and an idempotent replay's)
      const extra = job.controlToken ? { control_token: job.controlToken } : {};
      return json(res, 201, { id: Number(id), state: job.state, url: `/api/jobs/${id}`, created: true, ...extra }, { Location: `/api/jobs/${id}` });
    }
    if (p === '/api/jobs' && req.method === 'GET') {
      let list = [...jobs.values()].reverse();
      const st = url.searchParams.get('state');
      const kd = url.searchParams.get('kind');
      if (st) list = list.filter((j) => j.state === st);
      if (kd) list = list.filter((j) => j.kind.kind === kd);
      const total = list.length;
      const offset = Number(url.searchParams.get('offset') ?? 0) || 0;
      const limit = Number(url.searchParams.get('limit') ?? 100) || 100;
      return json(res, 200, { jobs: list.slice(offset, offset + limit).map((j) => j.toJSON()), total, limit, offset });
    }
    if (!m) return problem(res, 404, 'Not Found', `${req.method} ${p}`);
    const job = jobs.get(decodeURIComponent(m[1]));
    if (!job) return problem(res, 404, 'Not Found', `no job ${m[1]}`);
    const sub = m[2] ?? '';
    if (req.method === 'GET' && sub === '') return json(res, 200, job.toJSON());
    if (req.method === 'DELETE' && sub === '') {
      if (!TERMINAL.has(job.state)) return problem(res, 409, 'Conflict', `job ${job.id} is ${job.state}; cancel it first`);
      jobs.delete(job.id);
      return json(res, 200, { id: Number(job.id), deleted: true });
    }
    if (req.method === 'POST' && sub === 'cancel') {
      const r = job.cancel();
      if (!r) return problem(res, 409, 'Conflict', `job ${job.id} already ended (${job.state})`);
      return json(res, r.status, r.body);
    }
    if (req.method === 'POST' && sub === 'resume') {
      if (!job.resume()) return problem(res, 409, 'Conflict', `job ${job.id} is ${job.state}; only interrupted, failed or cancelled jobs can be resumed`);
      return json(res, 202, { id: Number(job.id), state: 'queued' });
    }
    if (req.method === 'POST' && sub === 'controls') return sendControl(req, res, job);
    if (req.method !== 'GET') return problem(res, 405, 'Method Not Allowed', `${req.method} ${p}`);
    if (sub === 'metrics') {
      let ms = job.metrics;
      const name = url.searchParams.get('name');
      const since = url.searchParams.get('since_step');
      const afterId = Number(url.searchParams.get('after_id') ?? 0);
      const limit = Number(url.searchParams.get('limit') ?? metricsPage);
      if (name) ms = ms.filter((x) => x.name === name);
      if (since !== null) ms = ms.filter((x) => x.step > Number(since));
      ms = ms.filter((x) => x.id > afterId);
      const more = ms.length > limit;
      ms = ms.slice(0, limit);
      const next = more ? ms[ms.length - 1].id : null;
      if (url.searchParams.get('format') === 'csv') {
        res.writeHead(200, { 'Content-Type': 'text/csv' });
        return res.end(`step,name,value,wall_time\n${ms.map((x) => `${x.step},${x.name},${x.value},${x.wall_time}`).join('\n')}\n`);
      }
      return json(res, 200, { job_id: Number(job.id), metrics: ms, next_after_id: next });
    }
    if (sub === 'events') return streamEvents(req, res, job, url);
    if (sub === 'log') {
      const tail = Number(url.searchParams.get('tail') ?? 0);
      const lines = tail > 0 ? job.log.slice(-tail) : job.log;
      res.writeHead(200, { 'Content-Type': 'text/plain; charset=utf-8' });
      return res.end(lines.join('\n') + (lines.length ? '\n' : ''));
    }
    if (sub === 'snapshots') {
      const kind = url.searchParams.get('kind');
      const list = [...job.snapshots.values()].map((s) => s.meta).filter((s) => !kind || s.kind === kind).reverse();
      return json(res, 200, { job_id: Number(job.id), snapshots: list.slice(0, Number(url.searchParams.get('limit') ?? 100) || 100) });
    }
    if (sub === 'artifacts') return json(res, 200, { job_id: Number(job.id), artifacts: [...job.artifacts].map(([ap, b]) => ({ path: ap, size: b.length })) });
    if (sub.startsWith('artifacts/')) {
      const ap = decodeURIComponent(sub.slice('artifacts/'.length));
      const b = job.artifacts.get(ap);
      if (!b) return problem(res, 404, 'Not Found', `no artifact ${ap}`);
      res.writeHead(200, { 'Content-Type': MIME[path.extname(ap)] ?? 'application/octet-stream', 'Content-Disposition': `attachment; filename="${path.basename(ap)}"` });
      return res.end(b);
    }
    if (sub.startsWith('clouds/')) {
      const s = job.snapshots.get(decodeURIComponent(sub.slice('clouds/'.length)));
      if (!s || s.meta.kind !== 'cloud') return problem(res, 404, 'Not Found', `no cloud ${sub}`);
      res.writeHead(200, { 'Content-Type': s.mime, 'Cache-Control': 'max-age=3600' });
      return res.end(s.bytes);
    }
    if (sub === 'frames/latest') {
      const fname = url.searchParams.get('name');
      const frames = [...job.snapshots.values()].filter((s) => s.meta.kind === 'frame' && (!fname || s.meta.name === fname));
      if (!frames.length) return problem(res, 404, 'Not Found', `job ${job.id} has no frame yet`);
      const f = frames[frames.length - 1];
      // like the real server: the snapshot's headers, its id as the ETag, 304 when it matches
      const etag = `"${f.meta.sid}"`;
      const headers = { 'X-Snapshot-Id': String(f.meta.sid), 'X-Snapshot-Step': String(f.meta.step), 'X-Snapshot-Name': f.meta.name, ETag: etag, 'Cache-Control': 'no-cache' };
      if (req.headers['if-none-match'] === etag) {
        res.writeHead(304, headers);
        return res.end();
      }
      res.writeHead(200, { 'Content-Type': f.mime, ...headers });
      return res.end(f.bytes);
    }
    return problem(res, 404, 'Not Found', `GET ${p}`);
  }

  const server = http.createServer((req, res) => {
    handle(req, res).catch((e) => {
      if (!res.headersSent) problem(res, 500, 'Internal Server Error', String(e?.message ?? e));
      else res.end();
    });
  });
  server.on('connection', (s) => {
    sockets.add(s);
    s.on('close', () => sockets.delete(s));
  });
  return new Promise((resolve, reject) => {
    server.once('error', reject);
    server.listen(port, host, () => {
      const actual = server.address().port;
      resolve({
        url: `http://${host}:${actual}/`,
        port: actual,
        jobs,
        close: () => new Promise((done) => {
          for (const j of jobs.values()) if (j.timer) clearInterval(j.timer);
          for (const s of sockets) s.destroy();
          server.close(() => done());
        }),
      });
    });
  });
}

if (process.argv[1] && path.resolve(process.argv[1]) === fileURLToPath(import.meta.url)) {
  const args = process.argv.slice(2);
  const opt = (name, def) => {
    const i = args.indexOf(`--${name}`);
    return i >= 0 && i + 1 < args.length ? args[i + 1] : def;
  };
  const webDir = path.resolve(process.cwd(), opt('web', path.join(REPO, 'web', 'dist')));
  const srv = await startMockServer({ port: Number(opt('port', 8090)), host: opt('host', '127.0.0.1'), webDir, token: opt('token', ''), speed: Number(opt('speed', 1)) });
  console.log(`mock serving on ${srv.url}`);
  const stop = () => srv.close().then(() => process.exit(0));
  process.on('SIGINT', stop);
  process.on('SIGTERM', stop);
}
