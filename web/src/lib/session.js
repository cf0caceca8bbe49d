// The DOM-free part of a live session's panel (`sim.interactive`, docs/interactive_contract.md):
// reading the typed inputs into control bodies (with a message naming what is wrong), where
// the goal gizmo goes after a control, how fast the live view polls, and the control -> screen
// latency: (display time of the first frame whose step is past the tick at which the control
// was applied) - (time the control was sent). ui/session_panel.js uses these; the unit tests
// (tests/browser/unit.test.mjs) check them.

import { fromAxisAngle, multiply, normalize } from './quaternion.js';

/** The real-time factors offered (the contract's range: 0.05 .. 8). */
export const SPEEDS = [0.05, 0.1, 0.25, 0.5, 1, 2, 4, 8];
export const SPEED_MIN = 0.05;
export const SPEED_MAX = 8;
/** The sim viewer's camera views. */
export const VIEWS = ['oblique', 'front', 'side', 'top'];
/** Steps one `step` control may take (while paused). */
export const STEP_MAX = 600;

/**
 * A number typed into a field: {value} or {error}. `label` names the field in the message.
 * Empty, non-numeric and non-finite text (1e999, Infinity, NaN) are errors.
 */
export function parseNumber(text, label) {
  const s = String(text ?? '').trim();
  if (s === '') return { error: `${label}: enter a number` };
  const v = Number(s);
  if (Number.isNaN(v) && !/^[+-]?nan$/i.test(s)) return { error: `${label}: "${s}" is not a number` };
  if (!Number.isFinite(v)) return { error: `${label}: ${s} is not a finite number` };
  return { value: v };
}

/** Numbers of several fields: {values} or the first {error}. */
function parseAll(texts, labels) {
  const values = [];
  for (let i = 0; i < texts.length; i++) {
    const r = parseNumber(texts[i], labels[i]);
    if (r.error) return r;
    values.push(r.value);
  }
  return { values };
}

/**
 * `set_goal` by axis and angle: {body} or {error, field}. The axis is sent as typed (the
 * server normalises it); a zero axis is refused here.
 * @param {{axis: string[], angle: string, relative: boolean}} input the fields' text
 */
export function axisAngleControl({ axis, angle, relative }) {
  const a = parseAll(axis, ['axis x', 'axis y', 'axis z']);
  if (a.error) return { error: a.error, field: 'axis' };
  if (!(Math.hypot(...a.values) > 1e-12)) return { error: 'The axis is zero: give it a direction (0 0 1 is the palm normal, world z).', field: 'axis' };
  const t = parseNumber(angle, 'angle');
  if (t.error) return { error: t.error, field: 'angle' };
  return { body: { action: 'set_goal', axis: a.values, angle: t.value, relative: Boolean(relative) } };
}

/**
 * `set_goal` by quaternion [w, x, y, z] (world frame): {body} or {error, field}. Sent as typed:
 * the server normalises it and judges its norm; a zero quaternion is refused here.
 */
export function quaternionControl({ quaternion, relative = false }) {
  const q = parseAll(quaternion, ['w', 'x', 'y', 'z']);
  if (q.error) return { error: `quaternion ${q.error}`, field: 'quaternion' };
  if (!(Math.hypot(...q.values) > 1e-12)) return { error: 'The quaternion is zero: it is no rotation (the identity is 1 0 0 0).', field: 'quaternion' };
  return { body: { action: 'set_goal', quaternion: q.values, relative: Boolean(relative) } };
}

/** `step` while paused: {body} or {error, field}. */
export function stepControl(text) {
  const r = parseNumber(text, 'steps');
  if (r.error) return { error: r.error, field: 'steps' };
  if (!Number.isInteger(r.value) || r.value < 1 || r.value > STEP_MAX) {
    return { error: `steps: a whole number from 1 to ${STEP_MAX}, got ${r.value}`, field: 'steps' };
  }
  return { body: { action: 'step', steps: r.value } };
}

/** `speed`: {body} or {error, field}. */
export function speedControl(factor) {
  const v = Number(factor);
  if (!Number.isFinite(v) || v < SPEED_MIN || v > SPEED_MAX) return { error: `speed: from ${SPEED_MIN} to ${SPEED_MAX}, got ${factor}`, field: 'factor' };
  return { body: { action: 'speed', factor: v } };
}

/** `view`: {body} or {error, field}. */
export function viewControl(name) {
  if (!VIEWS.includes(name)) return { error: `view: one of ${VIEWS.join(', ')}`, field: 'name' };
  return { body: { action: 'view', name } };
}

/**
 * Where the goal gizmo goes once `control` (a body as sent) is accepted, from the goal it
 * shows (`shown`, [w, x, y, z]): an absolute goal is that goal; a relative one is applied to
 * the goal shown (the object is there once it reached it: an estimate, the dashboard does not
 * know the object's orientation); a random goal is unknown here (null: the gizmo stays).
 */
export function goalAfter(control, shown) {
  if (!control || control.action !== 'set_goal' || control.random) return null;
  const q = Array.isArray(control.quaternion) ? normalize(control.quaternion)
    : Array.isArray(control.axis) ? fromAxisAngle(control.axis, control.angle) : null;
  if (!q) return null;
  return control.relative ? normalize(multiply(q, shown)) : q;
}

/** What a control is, in a few words ("set_goal axis [0, 0, 1] 0.3 rad relative"). */
export function describeControl(body) {
  if (!body) return '';
  if (body.action === 'set_goal') {
    const rel = body.relative ? ' relative' : '';
    if (body.random) return 'random goal';
    if (body.quaternion) return `goal quaternion [${body.quaternion.map((v) => +Number(v).toFixed(4)).join(', ')}]${rel}`;
    return `goal ${+Number(body.angle).toFixed(4)} rad about [${body.axis.map((v) => +Number(v).toFixed(4)).join(', ')}]${rel}`;
  }
  if (body.action === 'step') return `step ${body.steps}`;
  if (body.action === 'speed') return `speed ${body.factor}x`;
  if (body.action === 'view') return `view ${body.name}`;
  return body.action;
}

/**
 * How long the live view waits before asking for the next frame (ms), or null to stop:
 * about twice per frame of the session's `frame_rate` while it runs, slower while paused or
 * not (yet) running, and no more once the job ended.
 */
export function framePollDelay({ state, paused = false, frameRate = 15, eager = false }) {
  if (['succeeded', 'failed', 'cancelled', 'interrupted'].includes(state)) return null;
  if (state !== 'running') return 1000;
  // a control just sent waits for its first frame: ask again at once (the session publishes it
  // right after its first step), so the poll period is not part of the control's latency
  if (eager) return 5;
  if (paused) return 250;
  const fr = Number.isFinite(frameRate) && frameRate > 0 ? frameRate : 15;
  return Math.round(Math.min(250, Math.max(15, 500 / fr)));
}

/** "0.123 rad (7.0°)" */
export function formatAngle(rad) {
  if (typeof rad !== 'number' || !Number.isFinite(rad)) return '—';
  return `${rad.toFixed(3)} rad (${((rad * 180) / Math.PI).toFixed(1)}°)`;
}

/** {n, median, p90, min, max} of a list of latencies (ms); nulls when empty. p90: nearest rank. */
export function latencyStats(list) {
  const xs = list.filter((v) => Number.isFinite(v)).sort((a, b) => a - b);
  const n = xs.length;
  if (n === 0) return { n, median: null, p90: null, min: null, max: null };
  const median = n % 2 ? xs[(n - 1) / 2] : (xs[n / 2 - 1] + xs[n / 2]) / 2;
  const p90 = xs[Math.min(n - 1, Math.ceil(0.9 * n) - 1)];
  return { n, median, p90, min: xs[0], max: xs[n - 1] };
}

/**
 * The control -> screen latency of the controls this page sent. Three things arrive in any
 * order: the 202 answer (the control's id; the send time was taken before the request), the
 * `control_applied` metric (the tick at which that id was applied) and the frames the page
 * displays (step, display time). A control is done when all three are in: its latency is the
 * display time of the first frame shown with step > its tick, minus its send time. Ids this
 * page did not send (another tab's, the history's) are ignored.
 */
export class LatencyTracker {
  /** @param {{keepFrames?: number, keepApplied?: number}} [opts] how many displayed frames and
   * applied ids of unknown controls are remembered */
  constructor({ keepFrames = 900, keepApplied = 200 } = {}) {
    this.keepFrames = keepFrames;
    this.keepApplied = keepApplied;
    /** @type {Map<number, number>} control id -> send time, of controls not yet done */
    this.sent = new Map();
    /** @type {Map<number, number>} control id -> applied tick, of ids not yet done */
    this.applied = new Map();
    /** @type {{step: number, at: number}[]} displayed frames, in display order */
    this.frames = [];
    /** every latency measured (ms), in the order the controls were done */
    this.latencies = [];
    /** @type {{id: number, tick: number, step: number, sentAt: number, shownAt: number, latency: number}[]} */
    this.done = [];
  }

  /** The server accepted control `id`, sent at `sentAt` (performance.now()). → a result or null. */
  controlSent(id, sentAt) {
    this.sent.set(id, sentAt);
    return this.check(id);
  }

  /** A `control_applied` event: control `id` was applied at `tick`. → a result or null. */
  controlApplied(id, tick) {
    if (!Number.isFinite(id) || !Number.isFinite(tick)) return null;
    this.applied.set(id, tick);
    if (!this.sent.has(id) && this.applied.size > this.keepApplied) {
      this.applied.delete(this.applied.keys().next().value); // the oldest unknown id
    }
    return this.check(id);
  }

  /** A frame of `step` was displayed at `at`. → the results it completes. */
  frameShown(step, at) {
    if (!Number.isFinite(step)) return [];
    this.frames.push({ step, at });
    if (this.frames.length > this.keepFrames) this.frames.splice(0, this.frames.length - this.keepFrames);
    const out = [];
    for (const id of [...this.sent.keys()]) {
      const r = this.check(id);
      if (r) out.push(r);
    }
    return out;
  }

  /** Controls sent and not yet done (waiting for their tick or their frame). */
  get pending() {
    return this.sent.size;
  }

  check(id) {
    const sentAt = this.sent.get(id);
    const tick = this.applied.get(id);
    if (sentAt === undefined || tick === undefined) return null;
    const f = this.frames.find((x) => x.step > tick && x.at >= sentAt);
    if (!f) return null;
    this.sent.delete(id);
    this.applied.delete(id);
    const r = { id, tick, step: f.step, sentAt, shownAt: f.at, latency: f.at - sentAt };
    this.latencies.push(r.latency);
    this.done.push(r);
    return r;
  }
}
