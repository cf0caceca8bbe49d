// The mock server's live session (`sim.interactive`, docs/interactive_contract.md), for the
// dashboard's tests and `npm run mock`: a cube on a palm that turns towards the goal (d_R
// decays), stepped in real time at 30 policy steps per second of sim time (x `speed`), with
// the contract's controls (validated as the server is to validate them), frames named `live`
// at `frame_rate` (one right after a control is applied and one after the step that follows
// it), `live_current` / `live_goal` clouds at `cloud_rate`, the metrics at every frame and a
// `control_applied` metric per control. Test fixture only.
//
// The quaternion arithmetic is written here again rather than imported from web/src/lib, so
// the mock checks the dashboard instead of agreeing with it by construction.

import { rng } from './mock_diagnostics.mjs';

export const VIEWS = ['oblique', 'front', 'side', 'top'];
const OBJECTS = ['peach', 'pear', 'rubiks_cube', 'tuna_can', 'medium_clamp', 'scissors', 'large_marker'];
const POLICY_HZ = 30;
const SUCCESS_TOLERANCE = 0.1;
const STEP_MAX = 600;

export const INTERACTIVE_KIND = {
  kind: 'sim.interactive',
  description: 'A live session: one env stepped in real time by a policy checkpoint and steered by controls (mock: a cube turning towards the goal)',
  schema: {
    type: 'object', additionalProperties: false,
    properties: {
      checkpoint: { type: 'string', minLength: 1, format: 'path', default: 'models/policy_teacher_small/policy_best.pt', description: 'a policy checkpoint (teacher, ours or student)' },
      encoder: { type: 'object', description: 'override of the encoder of an "ours" checkpoint ({"checkpoint": ""})', default: { checkpoint: '' } },
      object: { type: 'string', enum: OBJECTS, default: 'rubiks_cube', description: 'object to reorient' },
      task: { type: 'object', description: 'the env\'s task (goal sampling of "random" goals, reset, ...; mock: kept as given)', default: {} },
      seed: { type: 'integer', minimum: 0, default: 0, description: 'seed of the env and of random goals' },
      vision: { type: 'object', description: 'the cameras and clouds (mock: kept as given)', default: {} },
      speed: { type: 'number', minimum: 0.05, maximum: 8, default: 1, description: 'real-time factor' },
      frame_rate: { type: 'integer', minimum: 1, maximum: 60, default: 15, description: 'frames per second of wall time' },
      cloud_rate: { type: 'number', minimum: 0, maximum: 10, default: 2, description: 'clouds per second of wall time (0 = none)' },
      view: { type: 'string', enum: VIEWS, default: 'oblique', description: 'the viewer\'s camera' },
      viewer: { type: 'object', description: 'the viewer (width, height; mock: 320 x 240 unless given)', default: {} },
      max_duration_s: { type: 'integer', minimum: 1, maximum: 86400, default: 1800, description: 'then the session ends (succeeded)' },
      start_paused: { type: 'boolean', default: false, description: 'start paused' },
      torch_threads: { type: 'integer', minimum: 1, maximum: 64, default: 1 },
    },
  },
  interactive: true,
  steps: 0,
  stepMs: 10,
};

// ---- quaternions [w, x, y, z] -----------------------------------------------------------------

const qmul = ([aw, ax, ay, az], [bw, bx, by, bz]) => [
  aw * bw - ax * bx - ay * by - az * bz,
  aw * bx + ax * bw + ay * bz - az * by,
  aw * by - ax * bz + ay * bw + az * bx,
  aw * bz + ax * by - ay * bx + az * bw,
];
const qunit = (q) => {
  const n = Math.hypot(...q);
  return q.map((c) => c / n);
};
const qaxis = (axis, angle) => {
  const n = Math.hypot(...axis);
  const s = Math.sin(angle / 2) / n;
  return [Math.cos(angle / 2), axis[0] * s, axis[1] * s, axis[2] * s];
};
const qangle = (a, b) => 2 * Math.acos(Math.min(1, Math.abs(a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3])));
function slerp(a, b, t) {
  let d = a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3];
  const bb = d < 0 ? b.map((c) => -c) : b;
  d = Math.abs(d);
  if (d > 0.9995) return qunit(a.map((c, i) => c + t * (bb[i] - c)));
  const th = Math.acos(d);
  const s = Math.sin(th);
  const wa = Math.sin((1 - t) * th) / s;
  const wb = Math.sin(t * th) / s;
  return qunit(a.map((c, i) => wa * c + wb * bb[i]));
}
function rotate(q, [x, y, z]) {
  const [w, a, b, c] = q;
  const r = qmul(qmul(q, [0, x, y, z]), [w, -a, -b, -c]);
  return [r[1], r[2], r[3]];
}

// ---- controls -----------------------------------------------------------------------------------

export class ControlError extends Error {
  constructor(field, detail) {
    super(detail);
    this.field = field;
    this.detail = detail;
  }
}

const FIELDS = {
  set_goal: ['action', 'quaternion', 'axis', 'angle', 'relative', 'random'],
  reset: ['action'],
  pause: ['action'],
  resume: ['action'],
  step: ['action', 'steps'],
  speed: ['action', 'factor'],
  view: ['action', 'name'],
};
const isNum = (v) => typeof v === 'number' && Number.isFinite(v);
const numbers = (v, n) => Array.isArray(v) && v.length === n && v.every(isNum);

/** A control body checked as the contract says: → the normalised body, or throws ControlError
 * (a 422 naming the member, as the server). */
export function validateControl(b) {
  if (!b || typeof b !== 'object' || Array.isArray(b)) throw new ControlError('action', 'a control is a JSON object with an "action"');
  const { action } = b;
  if (typeof action !== 'string' || !(action in FIELDS)) {
    throw new ControlError('action', `action must be one of ${Object.keys(FIELDS).join(', ')}, got ${JSON.stringify(action)}`);
  }
  for (const k of Object.keys(b)) {
    if (!FIELDS[action].includes(k)) throw new ControlError(k, `unknown field "${k}" of a ${action} control (valid: ${FIELDS[action].join(', ')})`);
  }
  switch (action) {
    case 'set_goal': {
      const forms = [b.quaternion !== undefined, b.axis !== undefined || b.angle !== undefined, b.random !== undefined].filter(Boolean).length;
      if (forms !== 1) throw new ControlError('action', 'set_goal takes exactly one of quaternion, axis + angle, random');
      if (b.relative !== undefined && typeof b.relative !== 'boolean') throw new ControlError('relative', 'relative must be true or false');
      const relative = b.relative ?? false;
      if (b.quaternion !== undefined) {
        if (!numbers(b.quaternion, 4)) throw new ControlError('quaternion', 'quaternion must be 4 finite numbers [w, x, y, z]');
        const n = Math.hypot(...b.quaternion);
        if (n < 0.5 || n > 2) throw new ControlError('quaternion', `quaternion: its norm ${n.toPrecision(4)} is outside [0.5, 2]`);
        return { action, quaternion: b.quaternion.map((c) => c / n), relative };
      }
      if (b.axis !== undefined || b.angle !== undefined) {
        if (b.axis === undefined) throw new ControlError('axis', 'axis is missing (an angle needs its axis)');
        if (!numbers(b.axis, 3)) throw new ControlError('axis', 'axis must be 3 finite numbers [x, y, z]');
        const n = Math.hypot(...b.axis);
        if (!(n > 1e-9)) throw new ControlError('axis', 'axis must not be zero');
        if (!isNum(b.angle)) throw new ControlError('angle', 'angle must be a finite number (radians)');
        return { action, axis: b.axis.map((c) => c / n), angle: b.angle, relative };
      }
      if (b.random !== true) throw new ControlError('random', 'random must be true');
      return { action, random: true, relative };
    }
    case 'step':
      if (!Number.isInteger(b.steps) || b.steps < 1 || b.steps > STEP_MAX) throw new ControlError('steps', `steps must be an integer from 1 to ${STEP_MAX}, got ${JSON.stringify(b.steps)}`);
      return { action, steps: b.steps };
    case 'speed':
      if (!isNum(b.factor) || b.factor < 0.05 || b.factor > 8) throw new ControlError('factor', `factor must be from 0.05 to 8, got ${JSON.stringify(b.factor)}`);
      return { action, factor: b.factor };
    case 'view':
      if (!VIEWS.includes(b.name)) throw new ControlError('name', `name must be one of ${VIEWS.join(', ')}, got ${JSON.stringify(b.name)}`);
      return { action, name: b.name };
    default:
      return { action };
  }
}

// ---- the session --------------------------------------------------------------------------------

const FACE_COLOURS = [[200, 50, 50], [240, 140, 30], [35, 160, 70], [40, 100, 210], [240, 210, 40], [245, 245, 245]];

/** Points on a cube's faces (edge 6 cm), coloured by face: [x, y, z, r, g, b]. */
function cubePoints(n, seed) {
  const r = rng(seed + 11);
  const out = [];
  for (let i = 0; i < n; i++) {
    const face = Math.floor(r() * 6);
    const u = (r() - 0.5) * 0.06;
    const v = (r() - 0.5) * 0.06;
    const s = face & 1 ? -0.03 : 0.03;
    const axis = face >> 1;
    out.push([...(axis === 0 ? [s, u, v] : axis === 1 ? [u, s, v] : [u, v, s]), ...FACE_COLOURS[face]]);
  }
  return out;
}

/** The camera of each view: right and up (screen) and the direction towards the camera. */
function viewBasis(name) {
  if (name === 'top') return { right: [1, 0, 0], up: [0, 1, 0], toward: [0, 0, 1] };
  if (name === 'front') return { right: [1, 0, 0], up: [0, 0, 1], toward: [0, -1, 0] };
  if (name === 'side') return { right: [0, 1, 0], up: [0, 0, 1], toward: [1, 0, 0] };
  const d = qunit([0, 1, -1.4, 0.9]).slice(1); // oblique
  const right = qunit([0, -d[1], d[0], 0]).slice(1); // z x d, horizontal
  const up = [d[1] * right[2] - d[2] * right[1], d[2] * right[0] - d[0] * right[2], d[0] * right[1] - d[1] * right[0]];
  return { right, up, toward: d };
}
const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];

export class MockSession {
  /**
   * @param {object} config the resolved config
   * @param {{jobId: string, metric: Function, snapshot: Function, log: Function, progress: Function,
   *          end: Function, renderPng: Function, encodeCloud: Function}} out what the session publishes through
   */
  constructor(config, out) {
    this.config = config;
    this.out = out;
    this.random = rng(config.seed * 7919 + 5);
    this.cube = cubePoints(1600, config.seed);
    this.cloudCube = this.cube.slice(0, 500);
    const ring = [];
    for (let i = 0; i < 500; i++) {
      const t = (2 * Math.PI * i) / 500;
      ring.push([0.075 * Math.cos(t), 0.075 * Math.sin(t), -0.04, 150, 150, 160]);
    }
    this.palm = ring;
    this.width = Number(config.viewer?.width) || 320;
    this.height = Number(config.viewer?.height) || 240;
    this.tick = 0;
    this.q = [1, 0, 0, 0];
    this.goal = this.randomGoal();
    this.paused = Boolean(config.start_paused);
    this.speed = config.speed;
    this.view = config.view;
    this.pending = [];
    this.nextId = 1;
    this.stepsLeft = 0;
    this.successes = 0;
    this.drops = 0;
    this.armed = true;
    this.episodeSteps = 0;
    this.applied = 0;
    this.frames = 0;
    this.frameMs = 0;
    this.frameAfterStep = false;
    this.samples = []; // [time, tick] for speed_achieved
  }

  /** A goal from the task's distribution: 0.2-0.4 rad about world z, either way, from the
   * current orientation (what the small teacher is trained on). */
  randomGoal() {
    const a = (0.2 + 0.2 * this.random()) * (this.random() < 0.5 ? -1 : 1);
    return qunit(qmul(qaxis([0, 0, 1], a), this.q));
  }

  start(now) {
    this.startedAt = now;
    this.lastAt = now;
    this.carry = 0;
    this.lastFrameAt = -Infinity;
    this.lastCloudAt = -Infinity;
    this.lastProgressAt = -Infinity;
    this.out.log(`session of ${this.config.checkpoint}: ${this.config.object}, speed ${this.speed}x, ${this.config.frame_rate} frames/s${this.paused ? ', paused' : ''}`);
  }

  /** A control from the endpoint (validated): → {id}, or {conflict: detail} (a 409). */
  submit(control) {
    const id = this.nextId++;
    this.pending.push({ id, control });
    return { id };
  }

  /** Every 10 ms: controls, steps, frames, clouds, metrics, progress. */
  advance(now) {
    if (now - this.startedAt >= this.config.max_duration_s * 1000) return this.finish('succeeded');
    const controls = this.pending.splice(0);
    for (const c of controls) this.apply(c);
    if (controls.length) {
      this.frame(now);
      this.frameAfterStep = true;
    }
    let due = 0;
    if (!this.paused) {
      this.carry += ((now - this.lastAt) / 1000) * POLICY_HZ * this.speed;
      due = Math.floor(this.carry);
      this.carry -= due;
    } else {
      this.carry = 0;
    }
    if (this.stepsLeft > 0) {
      const n = Math.min(this.stepsLeft, 20);
      this.stepsLeft -= n;
      due += n;
    }
    this.lastAt = now;
    for (let i = 0; i < Math.min(due, 200); i++) this.step();
    if (due > 0 && this.frameAfterStep) {
      this.frameAfterStep = false;
      this.frame(now);
    }
    if (now - this.lastFrameAt >= 1000 / this.config.frame_rate) this.frame(now);
    if (this.config.cloud_rate > 0 && now - this.lastCloudAt >= 1000 / this.config.cloud_rate) this.clouds(now);
    if (now - this.lastProgressAt >= 1000) {
      this.lastProgressAt = now;
      const d = qangle(this.q, this.goal);
      this.out.progress(Math.min(1, (now - this.startedAt) / (this.config.max_duration_s * 1000)),
        `tick ${this.tick} · d_R ${d.toFixed(3)} rad · ${this.successes} successes${this.paused ? ' · paused' : ''}`);
    }
    return null;
  }

  apply({ id, control }) {
    const c = control;
    switch (c.action) {
      case 'set_goal': {
        const g = c.random ? null : c.quaternion ? c.quaternion : qaxis(c.axis, c.angle);
        this.goal = g === null ? this.randomGoal() : qunit(c.relative ? qmul(g, this.q) : g);
        this.armed = true;
        this.episodeSteps = 0;
        break;
      }
      case 'reset':
        this.q = [1, 0, 0, 0];
        this.armed = true;
        this.episodeSteps = 0;
        break;
      case 'pause':
        this.paused = true;
        break;
      case 'resume':
        this.paused = false;
        break;
      case 'step':  // as the server: a step pauses the session and takes that many steps
        this.paused = true;
        this.stepsLeft = c.steps;
        break;
      case 'speed':
        this.speed = c.factor;
        break;
      case 'view':
        this.view = c.name;
        break;
      default:
        break;
    }
    this.applied++;
    this.out.metric(this.tick, 'control_applied', id);
    this.out.log(`control ${id} applied at tick ${this.tick}: ${JSON.stringify(c)}`);
  }

  /** One policy step: the cube turns a share of the way to the goal. */
  step() {
    this.tick++;
    this.episodeSteps++;
    const d = qangle(this.q, this.goal);
    if (d > 1e-6) this.q = slerp(this.q, this.goal, Math.min(1, Math.max(0.07 * d, 0.003) / d));
    const after = qangle(this.q, this.goal);
    if (this.armed && after < SUCCESS_TOLERANCE) {
      this.armed = false;
      this.successes++;
      this.out.log(`success at tick ${this.tick}: d_R ${after.toFixed(3)} after ${this.episodeSteps} steps`);
    }
  }

  frame(now) {
    const t0 = Date.now();
    const { right, up, toward } = viewBasis(this.view);
    const pts = [...this.palm.map((p) => [p[0], p[1], p[2], p[3], p[4], p[5]]), ...this.cube.map((p) => [...rotate(this.q, p), p[3], p[4], p[5]])];
    const scale = 1.9; // renderPng draws 900 px per unit: ~1700 px per metre
    const drawn = pts.map((p) => ({ depth: dot(p, toward), x: dot(p, right) * scale, y: dot(p, up) * scale, c: p.slice(3) }))
      .sort((a, b) => a.depth - b.depth)
      .map((p) => [p.x, p.y, 0, ...p.c]);
    const png = this.out.renderPng([drawn], this.width, this.height);
    this.out.snapshot('frame', 'live', this.tick, png, 'image/png');
    this.frames++;
    this.frameMs += Date.now() - t0;
    this.lastFrameAt = now;
    this.metrics(now);
  }

  clouds(now) {
    this.lastCloudAt = now;
    const at = (q) => this.cloudCube.map((p) => [...rotate(q, p), p[3], p[4], p[5]]);
    this.out.snapshot('cloud', 'live_current', this.tick, this.out.encodeCloud([at(this.q)]), 'application/x-reorient-cloud');
    this.out.snapshot('cloud', 'live_goal', this.tick, this.out.encodeCloud([at(this.goal)]), 'application/x-reorient-cloud');
  }

  metrics(now) {
    this.samples.push([now, this.tick]);
    while (this.samples.length > 2 && this.samples[1][0] <= now - 1000) this.samples.shift();
    const [t0, k0] = this.samples[0];
    const achieved = now - t0 > 0 ? ((this.tick - k0) / POLICY_HZ) / ((now - t0) / 1000) : 0;
    const d = qangle(this.q, this.goal);
    const g = this.goal[0] < 0 ? this.goal.map((v) => -v) : this.goal;  // w >= 0, as the server
    const values = [['rot_dist', d], ['goal_dist', 0.003 + 0.02 * d],
      ['goal_qw', g[0]], ['goal_qx', g[1]], ['goal_qy', g[2]], ['goal_qz', g[3]]];
    if (/ours/.test(this.config.checkpoint)) values.push(['latent_distance', 0.7 * d + 0.02]);
    values.push(['successes', this.successes], ['drops', this.drops], ['speed_achieved', achieved], ['paused', this.paused ? 1 : 0], ['speed', this.speed]);
    for (const [name, value] of values) this.out.metric(this.tick, name, value);
  }

  summary(now) {
    return {
      ticks: this.tick, seconds: (now - this.startedAt) / 1000, controls_applied: this.applied, successes: this.successes,
      drops: this.drops, frames: this.frames, mean_frame_ms: this.frames ? this.frameMs / this.frames : 0,
    };
  }

  finish(state) {
    const now = Date.now();
    this.frame(now);
    this.out.end(state, this.summary(now));
    return state;
  }
}
