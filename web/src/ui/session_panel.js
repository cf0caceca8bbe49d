// The job page's live session panel, for jobs of kind `sim.interactive`
// (docs/interactive_contract.md): the live view (live_view.js), the goal gizmo (goal_gizmo.js,
// loaded on first use), typed goals (axis + angle, quaternion, random), the session's
// controls (reset, pause / resume, step, speed, view) and the readouts of its metric events
// (d_R, latent distance, goal distance, successes, drops, achieved speed, paused, and the
// control -> screen latency of the last control).
//
// Controls are sent with the session's control token (X-Control-Token), which only the
// submission's answer carried (api.js getControlToken): without it the panel is view only and
// offers a field to paste it. The server's refusals are shown next to the control that caused
// them: a 400's detail, a 401/403 (the token; the panel turns view only), a 409 (the session
// ended: the controls are disabled).
//
// The latency of a control (lib/session.js LatencyTracker): from the moment its POST is sent to
// the display of the first frame whose step is past the tick of its `control_applied` event.
// Everything a test needs is in window.__reorientSession (see hookFor below).
//
// A panel of pages/job.js: constructor(ctx) builds `el`; render(job) follows the job;
// noteFrame(snapshot) takes the frame snapshots it showsFrame(snapshot) (the `live` camera's);
// onMetric(point) the stream's metric events; seed(seriesSet) the history's last values;
// destroy(). ctx: the page's {jobId, alive(), later(fn, ms), reload()}.

import { ApiError, apiPath, getControlToken, post, setControlToken } from '../api.js';
import { isTerminal } from '../lib/jobs.js';
import { rounded, worldDelta } from '../lib/quaternion.js';
import {
  LatencyTracker, SPEEDS, STEP_MAX, VIEWS, axisAngleControl, describeControl, formatAngle, goalAfter, latencyStats,
  quaternionControl, speedControl, stepControl, viewControl,
} from '../lib/session.js';
import { h } from './dom.js';
import { LIVE_FRAME, LiveView } from './live_view.js';

/** The metric readouts, in display order: name, label, format. */
const READOUTS = [
  ['rot_dist', 'd_R (goal angle)', formatAngle],
  ['latent_distance', '‖z_cur − z_goal‖', (v) => v.toFixed(3)],
  ['goal_dist', 'goal distance', (v) => `${v.toFixed(4)} m`],
  ['successes', 'successes', (v) => String(Math.round(v))],
  ['drops', 'drops', (v) => String(Math.round(v))],
  ['speed_achieved', 'achieved speed', (v) => `${v.toFixed(2)}× real time`],
  ['paused', 'paused', (v) => (v ? 'yes' : 'no')],
];
const READOUT_MS = 100;
const KEEP_CONTROLS = 500;
const KEEP_ROT_DIST = 5000;

let gizmoModule = null;
const loadGizmoModule = () => (gizmoModule ??= import('./goal_gizmo.js'));

const numberInput = (id, label, value) => h('input', {
  type: 'text', id, inputMode: 'decimal', value, autocomplete: 'off', spellcheck: false, className: 'num-input', 'aria-label': label,
});

export class SessionPanel {
  constructor(ctx) {
    this.ctx = ctx;
    this.job = null;
    this.token = getControlToken(ctx.jobId);
    this.tokenProblem = ''; // the server refused the token (401/403)
    this.ended = ''; // the state the session ended in
    this.readouts = {}; // name -> latest value
    this.readoutStep = null;
    this.readoutTimer = 0;
    this.tracker = new LatencyTracker();
    this.lastSentAt = -Infinity;  // performance.now() of the last control sent
    this.posting = 0;  // control POSTs waiting for their answer
    this.gizmo = null;
    this.gizmoNote = '';
    this.speedSet = null;
    this.viewSet = null;

    this.live = new LiveView(ctx, {
      status: () => ({
        state: this.job?.state ?? 'unknown',
        paused: this.readouts.paused === 1,
        frameRate: Number(this.job?.config?.frame_rate) || 15,
        // eager for a second after a control, while its first frame is still to come
        eager: (this.posting > 0 || this.tracker.pending > 0) && performance.now() - this.lastSentAt < 1000,
      }),
      onFrame: (f) => this.frameShown(f),
    });

    this.hook = this.hookFor();
    window.__reorientSession = this.hook;
    this.build();
    this.applyAccess();
    this.loadGizmo();
  }

  /** window.__reorientSession: what the browser tests (and a curious person) read. */
  hookFor() {
    const panel = this;
    return {
      jobId: this.ctx.jobId,
      /** every control -> screen latency measured (ms), in order */
      latencies: this.tracker.latencies,
      /** the latencies' {n, median, p90, min, max} */
      latencyStats: () => latencyStats(this.tracker.latencies),
      /** every control sent: {body, status, id, sentAt, appliedTick, latency, error, detail} */
      controls: [],
      /** the last set_goal control sent (the record of `controls`) */
      lastGoal: null,
      /** the frames drawn lately ({step, at}: X-Snapshot-Step, performance.now()), the step and
       * display time of the last one, and how many were drawn */
      frames: this.tracker.frames,
      lastStep: null,
      lastFrameAt: null,
      framesShown: 0,
      /** the latest value of each metric, and the recent d_R ({step, value}) */
      readouts: this.readouts,
      rotDist: [],
      /** the session's goal [w, x, y, z] (its goal_q* metrics), null before the first */
      sessionGoal: null,
      /** the last drag of the gizmo: the goal shown when it began and when it ended */
      lastDrag: null,
      get canControl() {
        return panel.canControl();
      },
      get ended() {
        return panel.ended;
      },
      /** sends a control as the panel's buttons do (its answer shows under the session buttons) */
      send: (body) => this.send(body, 'session'),
      gizmo: {
        ready: () => Boolean(this.gizmo),
        /** a grabbable point of a ring, in client pixels ({x, y}) or null */
        ringPoint: (axis = 'Z') => this.gizmo?.ringPoint(axis) ?? null,
        /** the goal shown, [w, x, y, z] */
        quaternion: () => this.gizmo?.quaternion() ?? null,
        dragging: () => Boolean(this.gizmo?.dragging),
        /** the angle turned since the drag began (rad), null when not dragging */
        dragAngle: () => this.gizmo?.dragAngle() ?? null,
      },
    };
  }

  build() {
    const msg = (id) => h('p', { className: 'session-msg', id: `session-msg-${id}`, role: 'status', 'aria-live': 'polite' });
    this.msgs = {
      gizmo: msg('gizmo'), axis: msg('axis'), quaternion: msg('quaternion'), random: msg('random'), session: msg('session'), settings: msg('settings'),
    };

    // the gizmo
    this.gizmoBox = h('div', { className: 'gizmo-view', id: 'session-gizmo' });
    this.gizmoRelative = h('input', { type: 'checkbox', id: 'session-gizmo-relative' });
    this.gizmoCaption = h('p', { className: 'caption', id: 'session-gizmo-caption' }, 'Loading the goal gizmo…');
    const gizmoFig = h('figure', { className: 'gizmo' },
      h('figcaption', { className: 'cloud-role' }, 'goal'),
      this.gizmoBox,
      h('label', { className: 'check', htmlFor: 'session-gizmo-relative' }, this.gizmoRelative,
        'a drag turns the object from its current orientation (relative)'),
      this.gizmoCaption, this.msgs.gizmo);

    // typed goals
    this.axis = ['x', 'y', 'z'].map((c, i) => numberInput(`session-axis-${c}`, `axis ${c}`, i === 2 ? '1' : '0'));
    this.angle = numberInput('session-angle', 'angle (rad)', '0.3');
    this.relative = h('input', { type: 'checkbox', id: 'session-relative', checked: true });
    this.quat = ['w', 'x', 'y', 'z'].map((c, i) => numberInput(`session-quat-${c}`, `quaternion ${c}`, i === 0 ? '1' : '0'));
    const axisRow = h('div', { className: 'session-row', dataset: { control: 'axis' } },
      h('span', { className: 'row-label' }, 'Axis'), ...this.axis.map((el, i) => h('label', { className: 'num-field' }, ['x', 'y', 'z'][i], el)),
      h('label', { className: 'num-field' }, 'angle (rad)', this.angle),
      h('label', { className: 'check', htmlFor: 'session-relative' }, this.relative, 'relative to the object\'s current orientation'),
      h('button', { type: 'button', id: 'session-send-axis', onclick: () => this.sendAxis() }, 'Send'));
    const quatRow = h('div', { className: 'session-row', dataset: { control: 'quaternion' } },
      h('span', { className: 'row-label' }, 'Quaternion'), ...this.quat.map((el, i) => h('label', { className: 'num-field' }, ['w', 'x', 'y', 'z'][i], el)),
      h('span', { className: 'hint' }, 'world frame, w x y z'),
      h('button', { type: 'button', id: 'session-send-quat', onclick: () => this.sendQuaternion() }, 'Send'));
    const randomRow = h('div', { className: 'session-row', dataset: { control: 'random' } },
      h('button', { type: 'button', id: 'session-random', className: 'secondary', onclick: () => this.send({ action: 'set_goal', random: true }, 'random') }, 'Random goal'),
      h('span', { className: 'hint' }, 'a goal from the task\'s distribution'));

    // the session
    this.pauseBtn = h('button', { type: 'button', id: 'session-pause', className: 'secondary', onclick: () => this.togglePause() }, 'Pause');
    this.steps = h('input', { type: 'text', id: 'session-steps', inputMode: 'numeric', value: '1', className: 'num-input', 'aria-label': 'steps' });
    this.stepBtn = h('button', { type: 'button', id: 'session-step', className: 'secondary', onclick: () => this.sendStep() }, 'Step');
    this.speed = h('select', { id: 'session-speed', 'aria-label': 'speed' }, SPEEDS.map((s) => h('option', { value: String(s) }, `${s}×`)));
    this.speed.value = '1';
    this.view = h('select', { id: 'session-view', 'aria-label': 'camera view' }, VIEWS.map((v) => h('option', { value: v }, v)));
    this.speed.addEventListener('change', () => this.sendSettings('speed'));
    this.view.addEventListener('change', () => this.sendSettings('view'));
    const sessionRow = h('div', { className: 'session-row', dataset: { control: 'session' } },
      h('button', { type: 'button', id: 'session-reset', className: 'secondary', onclick: () => this.send({ action: 'reset' }, 'session') }, 'Reset'),
      this.pauseBtn,
      h('label', { className: 'num-field' }, 'steps', this.steps), this.stepBtn,
      h('span', { className: 'hint' }, `1–${STEP_MAX}, while paused`));
    const settingsRow = h('div', { className: 'session-row', dataset: { control: 'settings' } },
      h('label', { className: 'num-field', htmlFor: 'session-speed' }, 'speed', this.speed),
      h('label', { className: 'num-field', htmlFor: 'session-view' }, 'view', this.view));

    this.controlsSet = h('fieldset', { className: 'session-controls', id: 'session-controls' },
      h('legend', {}, 'Controls'),
      h('h3', {}, 'Goal'), axisRow, this.msgs.axis, quatRow, this.msgs.quaternion, randomRow, this.msgs.random,
      h('h3', {}, 'Session'), sessionRow, this.msgs.session, settingsRow, this.msgs.settings);

    // access: the control token
    this.accessText = h('p', { className: 'session-access-text', id: 'session-access-text' });
    this.tokenInput = h('input', { type: 'password', id: 'session-token', autocomplete: 'off', placeholder: 'control token (32 hex digits)', 'aria-label': 'control token' });
    this.tokenForm = h('form', { className: 'session-token', id: 'session-token-form', onsubmit: (e) => {
      e.preventDefault();
      this.useToken(this.tokenInput.value);
    } }, this.tokenInput, h('button', { type: 'submit', id: 'session-token-use', className: 'secondary' }, 'Use token'));
    this.access = h('div', { className: 'session-access', id: 'session-access' }, this.accessText, this.tokenForm);

    // readouts
    this.readoutRows = new Map();
    const dl = h('dl', { className: 'session-readouts', id: 'session-readouts' });
    for (const [name, label] of READOUTS) {
      const dd = h('dd', { dataset: { readout: name } }, '—');
      const row = h('div', { className: 'readout-row', dataset: { readout: name }, hidden: name === 'latent_distance' }, h('dt', {}, label), dd);
      this.readoutRows.set(name, { row, dd });
      dl.append(row);
    }
    this.tickOut = h('dd', { id: 'session-tick' }, '—');
    dl.append(h('div', { className: 'readout-row' }, h('dt', {}, 'tick'), this.tickOut));
    this.latencyOut = h('p', { className: 'session-latency', id: 'session-latency' }, 'control → screen latency: —');

    this.stateText = h('span', { className: 'session-state', id: 'session-state' });
    this.el = h('section', { className: 'panel session-panel', id: 'session', 'aria-labelledby': 'session-h' },
      h('div', { className: 'section-head' }, h('h2', { id: 'session-h' }, 'Live session'), this.stateText),
      this.access,
      h('div', { className: 'session-media' }, this.live.el, gizmoFig),
      h('div', { className: 'session-body' },
        h('div', { className: 'session-status' }, dl, this.latencyOut),
        this.controlsSet));
  }

  // ---- access ----------------------------------------------------------------------------

  canControl() {
    return Boolean(this.token) && !this.tokenProblem && !this.ended;
  }

  /** Enables or disables the controls and says why. */
  applyAccess() {
    const can = this.canControl();
    this.controlsSet.disabled = !can;
    this.el.dataset.access = this.ended ? 'ended' : can ? 'control' : 'view-only';
    this.tokenForm.hidden = Boolean(this.ended) || can;
    this.accessText.classList.toggle('error', Boolean(this.tokenProblem) && !this.ended);
    if (this.ended) {
      this.accessText.textContent = `The session ended (${this.ended}): it takes no more controls.`;
    } else if (this.tokenProblem) {
      this.accessText.textContent = `${this.tokenProblem} The controls are disabled until you paste the session's control token.`;
    } else if (can) {
      this.accessText.textContent = 'You hold this session\'s control token (kept for this tab): the controls below steer it.';
    } else {
      this.accessText.textContent = 'View only: this tab does not hold the session\'s control token, so the controls are disabled. ' +
        'The token is given once, to whoever submitted the session; paste it here to take control.';
    }
    this.gizmoRelative.disabled = !can;
    if (this.gizmo) this.gizmo.setEnabled(can);
    this.updateGizmoCaption();
    this.updatePauseButton();
  }

  useToken(text) {
    const t = String(text ?? '').trim();
    if (!t) {
      this.accessText.textContent = 'Paste the control token first.';
      return;
    }
    setControlToken(this.ctx.jobId, t);
    this.token = t;
    this.tokenProblem = '';
    this.tokenInput.value = '';
    this.applyAccess();
  }

  // ---- the job, frames and metrics -----------------------------------------------------------

  render(job) {
    const before = this.job?.state;
    this.job = job;
    const cfg = job.config ?? {};
    if (this.speedSet === null && Number.isFinite(Number(cfg.speed))) this.selectSpeed(Number(cfg.speed));
    if (this.viewSet === null && VIEWS.includes(cfg.view)) this.view.value = cfg.view;
    this.stateText.textContent = isTerminal(job.state) ? `ended (${job.state})` : job.state;
    this.stateText.className = `session-state badge state-${job.state}`;
    if (isTerminal(job.state) && !this.ended) {
      this.ended = job.state;
      this.applyAccess();
    } else if (!isTerminal(job.state) && this.ended && isTerminal(before)) {
      this.ended = ''; // resumed
      this.applyAccess();
    }
    if (before !== job.state) this.live.wake();
  }

  /** Whether a frame snapshot is the live view's (the session's `live` camera). */
  showsFrame(snap) {
    return snap.kind === 'frame' && snap.name === LIVE_FRAME;
  }

  /** A frame snapshot of the live view (showsFrame): its loop fetches the newest. */
  noteFrame(snap) {
    if (this.showsFrame(snap)) this.live.note(snap);
  }

  frameShown({ step, at }) {
    this.hook.lastStep = step;
    this.hook.lastFrameAt = at;
    this.hook.framesShown++;
    for (const r of this.tracker.frameShown(step, at)) this.latencyDone(r);
  }

  /** The last values of the history's series (a lib/series.js SeriesSet). */
  seed(set) {
    for (const name of set.names()) {
      if (name === 'control_applied') continue;
      const s = set.get(name);
      if (name.startsWith('goal_q')) {
        if (s.length) this.noteGoalPart({ name, step: s.steps[s.length - 1], value: s.values[s.length - 1] });
        continue;
      }
      if (s.length) this.readouts[name] = s.values[s.length - 1];
      if (s.length && (this.readoutStep === null || s.steps[s.length - 1] > this.readoutStep)) this.readoutStep = s.steps[s.length - 1];
    }
    if (this.speedSet === null && Number.isFinite(this.readouts.speed)) this.selectSpeed(this.readouts.speed);
    this.scheduleReadouts();
  }

  /** A `metric` event ({name, step, value}, lib/jobs.js metricPoint). */
  onMetric(p) {
    if (!p) return;
    if (p.name === 'control_applied') {
      const id = Math.round(p.value);
      const rec = this.hook.controls.find((c) => c.id === id);
      if (rec) {
        rec.appliedTick = p.step;
        this.controlMessage(rec, `applied at tick ${p.step}; waiting for a frame that shows it…`);
      }
      const r = this.tracker.controlApplied(id, p.step);
      if (r) this.latencyDone(r);
      return;
    }
    if (p.name.startsWith('goal_q')) {
      this.noteGoalPart(p);
      return;
    }
    this.readouts[p.name] = p.value;
    if (this.readoutStep === null || p.step > this.readoutStep) this.readoutStep = p.step;
    if (p.name === 'rot_dist') {
      this.hook.rotDist.push({ step: p.step, value: p.value });
      if (this.hook.rotDist.length > KEEP_ROT_DIST) this.hook.rotDist.splice(0, this.hook.rotDist.length - KEEP_ROT_DIST);
    }
    if (p.name === 'speed' && this.speedSet === null) this.selectSpeed(p.value);
    this.scheduleReadouts();
  }

  /** goal_qw..goal_qz of one step (the session's goal, w >= 0): the gizmo shows it, unless
   * the user is dragging it or a control is on its way. */
  noteGoalPart(p) {
    const k = { goal_qw: 0, goal_qx: 1, goal_qy: 2, goal_qz: 3 }[p.name];
    if (k === undefined) return;
    if (!this.goalParts || this.goalParts.step !== p.step) this.goalParts = { step: p.step, q: [NaN, NaN, NaN, NaN] };
    this.goalParts.q[k] = p.value;
    const q = this.goalParts.q;
    if (!q.every(Number.isFinite)) return;
    this.hook.sessionGoal = q.slice();
    if (!this.gizmo || this.gizmo.dragging || this.posting > 0 || this.tracker.pending > 0) return;
    this.gizmo.setQuaternion(q);
    if (this.gizmoNote) {
      this.gizmoNote = '';
      this.updateGizmoCaption();
    }
  }

  scheduleReadouts() {
    if (this.readoutTimer) return;
    this.readoutTimer = this.ctx.later(() => {
      this.readoutTimer = 0;
      this.renderReadouts();
    }, READOUT_MS);
  }

  renderReadouts() {
    for (const [name, , format] of READOUTS) {
      const { row, dd } = this.readoutRows.get(name);
      const v = this.readouts[name];
      const known = typeof v === 'number' && Number.isFinite(v);
      if (name === 'latent_distance') row.hidden = !known;
      let text = known ? format(v) : '—';
      if (name === 'speed_achieved' && Number.isFinite(this.readouts.speed)) text += ` (set ${this.readouts.speed}×)`;
      dd.textContent = text;
      if (known) dd.dataset.value = String(v);
    }
    this.tickOut.textContent = this.readoutStep === null ? '—' : String(this.readoutStep);
    this.updatePauseButton();
  }

  updatePauseButton() {
    const paused = this.readouts.paused === 1;
    this.pauseBtn.textContent = paused ? 'Resume' : 'Pause';
    this.pauseBtn.dataset.action = paused ? 'resume' : 'pause';
    // a step is for a paused session; unknown (no metric yet): let the server judge
    this.stepBtn.disabled = this.readouts.paused === 0;
    this.stepBtn.title = this.readouts.paused === 0 ? 'Pause the session to step it' : '';
  }

  selectSpeed(v) {
    const near = SPEEDS.reduce((a, b) => (Math.abs(b - v) < Math.abs(a - v) ? b : a), SPEEDS[0]);
    this.speed.value = String(near);
  }

  // ---- the gizmo ---------------------------------------------------------------------------

  async loadGizmo() {
    try {
      const m = await loadGizmoModule();
      if (!this.ctx.alive()) return;
      if (!m.webglAvailable()) throw new Error('WebGL is not available in this browser.');
      this.gizmo = new m.GoalGizmo(this.gizmoBox, {
        onDragEnd: (e) => this.gizmoDragged(e),
        onChange: (q) => {
          this.gizmoBox.dataset.quaternion = rounded(q, 4).join(',');
        },
      });
      this.gizmoBox.dataset.quaternion = rounded(this.gizmo.quaternion(), 4).join(',');
      this.gizmo.setEnabled(this.canControl());
      if (this.hook.sessionGoal) this.gizmo.setQuaternion(this.hook.sessionGoal);  // known before it loaded
      this.updateGizmoCaption();
    } catch (e) {
      if (this.ctx.alive()) this.gizmoCaption.textContent = `No goal gizmo: ${e.message}`;
    }
  }

  updateGizmoCaption() {
    if (!this.gizmo) return;
    const base = this.canControl()
      ? 'Drag a ring to turn the goal (blue: about world z, the palm normal); it is sent when you let go. Drag elsewhere to orbit.'
      : 'The last goal set from this page.';
    this.gizmoCaption.textContent = this.gizmoNote ? `${base} ${this.gizmoNote}` : base;
  }

  gizmoDragged({ quaternion, start }) {
    this.hook.lastDrag = { start, end: quaternion };
    if (!this.canControl()) return;
    if (this.gizmoRelative.checked) {
      const delta = worldDelta(start, quaternion);
      if (!delta) return;
      this.send({ action: 'set_goal', quaternion: rounded(delta, 6), relative: true }, 'gizmo', { fromGizmo: true });
    } else {
      this.send({ action: 'set_goal', quaternion: rounded(quaternion, 6) }, 'gizmo', { fromGizmo: true });
    }
  }

  // ---- sending -------------------------------------------------------------------------------

  sendAxis() {
    const r = axisAngleControl({ axis: this.axis.map((el) => el.value), angle: this.angle.value, relative: this.relative.checked });
    if (r.error) return this.invalid('axis', r);
    return this.send(r.body, 'axis');
  }

  sendQuaternion() {
    const r = quaternionControl({ quaternion: this.quat.map((el) => el.value) });
    if (r.error) return this.invalid('quaternion', r);
    return this.send(r.body, 'quaternion');
  }

  sendStep() {
    const r = stepControl(this.steps.value);
    if (r.error) return this.invalid('session', r);
    return this.send(r.body, 'session');
  }

  togglePause() {
    return this.send({ action: this.pauseBtn.dataset.action === 'resume' ? 'resume' : 'pause' }, 'session');
  }

  sendSettings(which) {
    const r = which === 'speed' ? speedControl(this.speed.value) : viewControl(this.view.value);
    if (r.error) return this.invalid('settings', r);
    if (which === 'speed') this.speedSet = Number(this.speed.value);
    else this.viewSet = this.view.value;
    return this.send(r.body, 'settings');
  }

  /** A typed input that is not a control: the message under its row, nothing sent. */
  invalid(slot, { error, field }) {
    this.showMessage(slot, error, { kind: 'error', status: 'invalid', field });
  }

  showMessage(slot, text, { kind = 'info', status = '', field = '' } = {}) {
    const el = this.msgs[slot] ?? this.msgs.session;
    el.textContent = text;
    el.className = `session-msg ${kind}`;
    el.dataset.status = String(status);
    el.dataset.field = field;
  }

  controlMessage(rec, text, opts) {
    this.showMessage(rec.slot, `${describeControl(rec.body)}: ${text}`, opts);
  }

  /**
   * POSTs a control; its answer shows in `slot`'s message. Resolves to the control's record.
   * @param {object} body the control
   * @param {string} slot where the answer shows (the row that sent it)
   */
  async send(body, slot, { fromGizmo = false } = {}) {
    const rec = { body, slot, status: 'sending', id: null, sentAt: 0, appliedTick: null, latency: null, error: '', detail: '', field: '' };
    this.hook.controls.push(rec);
    if (this.hook.controls.length > KEEP_CONTROLS) this.hook.controls.shift();
    if (!this.token) {
      rec.status = 'no-token';
      this.controlMessage(rec, 'not sent: this tab has no control token (view only).', { kind: 'error', status: 'no-token' });
      return rec;
    }
    const shownBefore = this.gizmo?.quaternion() ?? [1, 0, 0, 0];
    this.controlMessage(rec, 'sending…');
    rec.sentAt = performance.now();
    this.lastSentAt = rec.sentAt;
    this.live?.wake();
    try {
      let answer;
      this.posting++;
      try {
        answer = await post(apiPath('sendControl', { id: this.ctx.jobId }), body, { headers: { 'X-Control-Token': this.token }, prompt: false });
      } finally {
        this.posting--;
      }
      rec.status = 202;
      rec.id = Number(answer?.control_id);
      rec.control = answer?.control ?? body;
      if (!this.ctx.alive()) return rec;
      // control_applied may have come before this answer
      const applied = this.tracker.applied.get(rec.id);
      if (applied !== undefined) rec.appliedTick = applied;
      this.controlMessage(rec, applied === undefined ? `accepted as control #${rec.id}; waiting for it to be applied…`
        : `applied at tick ${applied}; waiting for a frame that shows it…`, { kind: 'ok', status: 202 });
      if (body.action === 'set_goal') {
        this.hook.lastGoal = rec;
        this.followGoal(rec.control, shownBefore, fromGizmo);
      }
      const r = this.tracker.controlSent(rec.id, rec.sentAt);
      if (r) this.latencyDone(r);
    } catch (e) {
      if (!(e instanceof ApiError)) {
        rec.status = 0;
        rec.error = String(e?.message ?? e);
        this.controlMessage(rec, `not sent: ${rec.error}`, { kind: 'error', status: 0 });
        return rec;
      }
      rec.status = e.status;
      rec.error = e.title;
      rec.detail = e.detail;
      rec.field = e.field;
      if (this.ctx.alive()) this.refused(rec, e);
    }
    return rec;
  }

  /** A refused control: the server's reason next to it, and what it means for the panel. */
  refused(rec, e) {
    const reason = `${e.status} ${e.title || ''}`.trim() + (e.detail ? `: ${e.detail}` : '');
    const opts = { kind: 'error', status: e.status, field: e.field };
    if (e.status === 400 || e.status === 422) {  // not JSON / an invalid control, field named
      this.controlMessage(rec, `refused (${reason})`, opts);
    } else if (e.status === 401 || e.status === 403) {
      this.controlMessage(rec, `refused (${reason})`, opts);
      this.tokenProblem = e.status === 401
        ? `The server wants the session's control token (${reason}).`
        : `The server refused this tab's control token (${reason}).`;
      this.applyAccess();
    } else if (e.status === 409) {
      this.controlMessage(rec, `refused (${reason}).`, opts);  // ended, or a kind without controls
      // the session ended ("job 7 already ended (cancelled)"): no more controls; the job is
      // read again for its state. (Another conflict, a step while not paused, leaves them.)
      const ended = /already ended \((\w+)\)/.exec(e.detail);
      if (ended || /\bended\b/i.test(e.detail)) {
        this.ended = ended ? ended[1] : 'ended';
        this.applyAccess();
      }
      this.ctx.reload();
    } else if (e.status === 404) {
      this.controlMessage(rec, `refused: no such job (${reason}).`, opts);
    } else {
      this.controlMessage(rec, `not applied (${reason}).`, opts);
    }
  }

  /** The gizmo shows the goal a set_goal control leads to (lib/session.js goalAfter). */
  followGoal(control, shownBefore, fromGizmo) {
    if (!this.gizmo) return;
    if (fromGizmo) {
      this.gizmoNote = control.relative ? 'The last drag was sent relative to the object\'s orientation.' : '';
    } else {
      const q = goalAfter(control, shownBefore);
      if (q) this.gizmo.setQuaternion(q);
      this.gizmoNote = control.random ? 'The last goal was random: the gizmo does not show it.'
        : control.relative ? 'The last goal was relative: the gizmo shows it applied to the goal it showed before.' : '';
    }
    this.updateGizmoCaption();
  }

  latencyDone(r) {
    const rec = this.hook.controls.find((c) => c.id === r.id);
    if (rec) {
      rec.latency = r.latency;
      rec.appliedTick = r.tick;
      this.controlMessage(rec, `applied at tick ${r.tick}, on screen after ${Math.round(r.latency)} ms (frame of step ${r.step}).`, { kind: 'ok', status: 202 });
    }
    this.latencyOut.textContent = `control → screen latency: ${Math.round(r.latency)} ms`;
    this.latencyOut.dataset.ms = String(Math.round(r.latency));
    this.latencyOut.title = `control #${r.id}, applied at tick ${r.tick}, shown in the frame of step ${r.step}`;
  }

  destroy() {
    this.live.destroy();
    if (this.gizmo) this.gizmo.dispose();
    if (window.__reorientSession === this.hook) delete window.__reorientSession;
  }
}
