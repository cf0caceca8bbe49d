// The job page's point-cloud view, laid out by lib/cloud_layout.js from the job's cloud
// snapshots:
//   - a current/goal pair (`<base>_current`, `<base>_goal`, as a vision policy's evaluation
//     publishes them) as two three.js viewers side by side, labelled "current" and "goal", framed
//     on the union of the two clouds and moving together (one camera, one scale), each showing
//     the newest cloud of its name; a selector when the job has several pairs;
//   - every other cloud in one viewer as before: the newest (or the newest of the chosen name).
// Point size, colours and "Reset view" apply to every viewer. Hidden until the job has
// published a cloud; the viewers (cloud_viewer.js) are loaded on first use.
//
// A panel of pages/job.js: constructor(ctx) builds `el`; note(snapshot) / noteAll(list) take
// cloud snapshots (lib/jobs.js normalizeSnapshot) from the listing or the stream; destroy().
// ctx: the page's {jobId, alive(), later(fn, ms)}.

import { apiPath, get } from '../api.js';
import { decodeCloud, unionBounds } from '../lib/cloud.js';
import { cloudLayout, isNewer } from '../lib/cloud_layout.js';
import { h, setChildren } from './dom.js';

/** Snapshots arriving together (the two halves of a pair) are laid out once. */
const LAYOUT_DELAY_MS = 40;

let viewerModule = null;
const loadViewerModule = () => (viewerModule ??= import('./cloud_viewer.js'));

/** One viewer and the snapshot it shows: fetches the cloud, the newest waiting one at a time. */
class CloudSlot {
  /**
   * @param {object} ctx the page's context
   * @param {{box: HTMLElement, caption: HTMLElement, autoFit: boolean, settings: () => {pointSize: number, colorMode: string},
   *          onShown?: (slot: CloudSlot) => void, onViewer?: (viewer: object) => void}} opts
   */
  constructor(ctx, opts) {
    this.ctx = ctx;
    Object.assign(this, opts);
    this.viewer = null;
    this.viewerLoading = null;
    this.inFlight = false;
    this.pending = null;
    this.shown = null;
  }

  async ensureViewer() {
    if (this.viewer) return this.viewer;
    if (!this.viewerLoading) {
      this.viewerLoading = loadViewerModule().then((m) => {
        if (!m.webglAvailable()) throw new Error('WebGL is not available in this browser.');
        if (!this.ctx.alive()) return null;
        this.viewer = new m.CloudViewer(this.box, { autoFit: this.autoFit });
        const { pointSize, colorMode } = this.settings();
        this.viewer.setPointSize(pointSize);
        this.viewer.setColorMode(colorMode);
        if (this.onViewer) this.onViewer(this.viewer);
        return this.viewer;
      });
    }
    return this.viewerLoading;
  }

  async load(snap) {
    if (this.shown && this.shown.sid === snap.sid) return;
    if (this.inFlight) {
      this.pending = snap; // only the newest waiting one is fetched
      return;
    }
    this.inFlight = true;
    try {
      const buf = await get(apiPath('getCloud', { id: this.ctx.jobId, sid: snap.sid }), { as: 'arrayBuffer' });
      const cloud = decodeCloud(buf);
      const v = await this.ensureViewer();
      if (!this.ctx.alive() || !v) return;
      v.setCloud(cloud);
      this.shown = snap;
      Object.assign(this.box.dataset, { sid: snap.sid, name: snap.name, step: String(snap.step), points: String(cloud.count) });
      this.caption.textContent = `${snap.name || 'cloud'} · step ${snap.step} · ${cloud.count.toLocaleString()} points` +
        (cloud.groups.length > 1 ? ` in ${cloud.groups.length} clouds` : '');
      if (this.onShown) this.onShown(this);
    } catch (e) {
      if (this.ctx.alive()) this.caption.textContent = `Cannot show the cloud: ${e.message}`;
    } finally {
      this.inFlight = false;
      if (this.ctx.alive() && this.pending) {
        const next = this.pending;
        this.pending = null;
        this.load(next);
      }
    }
  }

  destroy() {
    if (this.viewer) this.viewer.dispose();
  }
}

export class CloudPanel {
  constructor(ctx) {
    this.ctx = ctx;
    /** newest cloud snapshot per name */
    this.clouds = new Map();
    this.layoutTimer = 0;
    this.pairBase = '';
    this.pairFramed = false;
    this.syncing = false;

    this.pointSize = h('input', { type: 'range', id: 'point-size', min: '1', max: '10', step: '0.5', value: '3' });
    this.colorMode = h('select', { id: 'color-mode' },
      h('option', { value: 'true' }, 'true colours'), h('option', { value: 'groups' }, 'per-cloud colours'));
    const resetView = h('button', { type: 'button', className: 'secondary', onclick: () => this.resetView() }, 'Reset view');
    const settings = () => ({ pointSize: Number(this.pointSize.value), colorMode: this.colorMode.value });

    // the current/goal pair
    this.pairSel = h('select', { id: 'cloud-pair-name' }, h('option', { value: '' }, 'latest'));
    this.pairSelLabel = h('label', { htmlFor: 'cloud-pair-name', hidden: true }, 'Pair');
    this.pairSel.hidden = true;
    this.pairTitle = h('h3', { className: 'cloud-pair-title' });
    const half = (role) => {
      const box = h('div', { className: 'cloud-view', id: `cloud-view-${role}`, dataset: { role } });
      const caption = h('p', { className: 'caption' }, `No ${role} cloud yet.`);
      const fig = h('figure', { className: 'cloud-pair-view', dataset: { role } }, h('figcaption', { className: 'cloud-role' }, role), box, caption);
      const slot = new CloudSlot(ctx, {
        box, caption, autoFit: false, settings,
        onShown: () => this.pairShown(),
        onViewer: (v) => {
          v.onCamera = (moved) => this.syncCameras(moved);
        },
      });
      return { fig, slot };
    };
    const current = half('current');
    const goal = half('goal');
    this.current = current.slot;
    this.goal = goal.slot;
    this.pairEl = h('div', { className: 'cloud-pair', id: 'cloud-pair', hidden: true },
      h('div', { className: 'cloud-pair-head' }, this.pairTitle, this.pairSelLabel, this.pairSel),
      h('div', { className: 'cloud-pair-views' }, current.fig, goal.fig));

    // every other cloud
    this.nameSel = h('select', { id: 'cloud-name' }, h('option', { value: '' }, 'latest'));
    this.singleBox = h('div', { className: 'cloud-view', id: 'cloud-view' });
    this.singleCaption = h('p', { className: 'caption' }, 'No point cloud yet.');
    this.single = new CloudSlot(ctx, { box: this.singleBox, caption: this.singleCaption, autoFit: true, settings });
    this.singleEl = h('div', { className: 'cloud-single', id: 'cloud-single', hidden: true },
      h('div', { className: 'cloud-single-head' }, h('label', { htmlFor: 'cloud-name' }, 'Snapshot'), this.nameSel),
      this.singleBox, this.singleCaption);

    this.el = h('section', { className: 'panel cloud-panel', 'aria-labelledby': 'cloud-h', hidden: true },
      h('div', { className: 'section-head' }, h('h2', { id: 'cloud-h' }, 'Point cloud'),
        h('div', { className: 'controls' },
          h('label', { htmlFor: 'point-size' }, 'Point size'), this.pointSize,
          h('label', { htmlFor: 'color-mode' }, 'Colours'), this.colorMode, resetView)),
      this.pairEl, this.singleEl);

    this.nameSel.addEventListener('change', () => this.apply());
    this.pairSel.addEventListener('change', () => this.apply());
    this.pointSize.addEventListener('input', () => {
      for (const v of this.viewers()) v.setPointSize(Number(this.pointSize.value));
    });
    this.colorMode.addEventListener('change', () => {
      for (const v of this.viewers()) v.setColorMode(this.colorMode.value);
    });
  }

  viewers() {
    return [this.current, this.goal, this.single].map((s) => s.viewer).filter(Boolean);
  }

  /** A cloud snapshot {sid, kind, name, step} from the stream or the listing. */
  note(snap) {
    const prev = this.clouds.get(snap.name);
    if (prev && !isNewer(prev, snap)) return;
    this.clouds.set(snap.name, snap);
    if (!this.layoutTimer) {
      this.layoutTimer = this.ctx.later(() => {
        this.layoutTimer = 0;
        this.apply();
      }, LAYOUT_DELAY_MS);
    }
  }

  /** Snapshots of a listing (any order). */
  noteAll(list) {
    for (const s of list) this.note(s);
  }

  /** Lays the panel out from the clouds known and loads what it shows. */
  apply() {
    const layout = cloudLayout([...this.clouds.values()], { pair: this.pairSel.value, single: this.nameSel.value, keepPair: this.pairBase });
    this.el.hidden = layout.pairs.length === 0 && layout.singles.length === 0;
    this.el.classList.toggle('has-pair', layout.pairs.length > 0);
    syncOptions(this.pairSel, layout.pairs.map((p) => p.base), (b) => `${b} (current | goal)`);
    this.pairSel.hidden = this.pairSelLabel.hidden = layout.pairs.length < 2;
    syncOptions(this.nameSel, layout.singles.map((s) => s.name), (n) => n || '(unnamed)');
    this.pairEl.hidden = !layout.pair;
    this.singleEl.hidden = !layout.single;

    if (layout.pair) {
      const { base } = layout.pair;
      if (base !== this.pairBase) {
        this.pairBase = base;
        this.pairFramed = false; // another pair: framed anew once both halves are in
      }
      this.pairEl.dataset.base = base;
      this.pairTitle.textContent = base;
      this.current.load(layout.pair.current);
      this.goal.load(layout.pair.goal);
    }
    if (layout.single) this.single.load(layout.single);
  }

  /** The halves of the pair shown now whose cloud is in their viewer. */
  pairHalvesIn() {
    return [[this.current, 'current'], [this.goal, 'goal']]
      .filter(([s, role]) => s.viewer?.cloud && s.shown?.name === `${this.pairBase}_${role}`)
      .map(([s]) => s);
  }

  /** A half of the pair was drawn: until both are in, frame what is in on the union of their
   * bounds, so that the two viewers show one scene at one scale. */
  pairShown() {
    if (this.pairFramed) return;
    const halves = this.pairHalvesIn();
    if (halves.length === 0) return;
    this.framePair(halves);
    this.pairFramed = halves.length === 2;
  }

  framePair(halves = this.pairHalvesIn()) {
    const b = unionBounds(halves.map((s) => s.viewer.bounds()));
    this.syncing = true;
    try {
      for (const s of halves) s.viewer.fitBounds(b);
    } finally {
      this.syncing = false;
    }
  }

  /** One half's camera moved: the other takes the same view. */
  syncCameras(moved) {
    if (this.syncing) return;
    this.syncing = true;
    try {
      for (const s of [this.current, this.goal]) if (s.viewer && s.viewer !== moved && s.viewer.cloud) s.viewer.copyViewFrom(moved);
    } finally {
      this.syncing = false;
    }
  }

  resetView() {
    if (this.single.viewer) this.single.viewer.resetView();
    const halves = this.pairHalvesIn();
    if (halves.length) this.framePair(halves);
  }

  destroy() {
    for (const s of [this.current, this.goal, this.single]) s.destroy();
  }
}

/** The select's options: 'latest' then one per value, in order; the selection is kept while
 * its value is still offered (else back to 'latest'). */
function syncOptions(select, values, label) {
  const have = [...select.options].slice(1).map((o) => o.value);
  if (have.length === values.length && have.every((v, i) => v === values[i])) return;
  const keep = select.value;
  setChildren(select, h('option', { value: '' }, 'latest'), values.map((v) => h('option', { value: v }, label(v))));
  select.value = values.includes(keep) ? keep : '';
}
