// The job page's point-cloud view: the newest cloud snapshot (or the newest of the chosen
// name) in the three.js viewer (cloud_viewer.js, loaded on first use), point size, colours.
// Hidden until the job has published a cloud.
//
// A panel of pages/job.js: constructor(ctx) builds `el`; note(snapshot) takes a cloud snapshot
// (lib/jobs.js normalizeSnapshot) from the listing or the stream; destroy().
// ctx: the page's {jobId, alive()}.

import { apiPath, get } from '../api.js';
import { decodeCloud } from '../lib/cloud.js';
import { h } from './dom.js';

export class CloudPanel {
  constructor(ctx) {
    this.ctx = ctx;
    /** newest cloud snapshot per name */
    this.clouds = new Map();
    this.latest = null;
    this.viewer = null;
    this.viewerLoading = null;
    this.inFlight = false;
    this.pending = null;
    this.shown = null;
    this.nameSel = h('select', { id: 'cloud-name' }, h('option', { value: '' }, 'latest'));
    this.pointSize = h('input', { type: 'range', id: 'point-size', min: '1', max: '10', step: '0.5', value: '3' });
    this.colorMode = h('select', { id: 'color-mode' },
      h('option', { value: 'true' }, 'true colours'), h('option', { value: 'groups' }, 'per-cloud colours'));
    const resetView = h('button', { type: 'button', className: 'secondary', onclick: () => this.viewer?.resetView() }, 'Reset view');
    this.box = h('div', { className: 'cloud-view', id: 'cloud-view' });
    this.caption = h('p', { className: 'caption' }, 'No point cloud yet.');
    this.el = h('section', { className: 'panel', 'aria-labelledby': 'cloud-h', hidden: true },
      h('div', { className: 'section-head' }, h('h2', { id: 'cloud-h' }, 'Point cloud'),
        h('div', { className: 'controls' },
          h('label', { htmlFor: 'cloud-name' }, 'Snapshot'), this.nameSel,
          h('label', { htmlFor: 'point-size' }, 'Point size'), this.pointSize,
          h('label', { htmlFor: 'color-mode' }, 'Colours'), this.colorMode, resetView)),
      this.box, this.caption);
    this.nameSel.addEventListener('change', () => {
      const snap = this.wanted();
      if (snap) this.load(snap);
    });
    this.pointSize.addEventListener('input', () => this.viewer?.setPointSize(Number(this.pointSize.value)));
    this.colorMode.addEventListener('change', () => this.viewer?.setColorMode(this.colorMode.value));
  }

  wanted() {
    return this.nameSel.value ? this.clouds.get(this.nameSel.value) : this.latest;
  }

  /** A cloud snapshot {sid, kind, name, step}: shown when it is the one wanted. */
  note(snap) {
    const prev = this.clouds.get(snap.name);
    if (prev && prev.step > snap.step) return;
    if (!prev) this.nameSel.append(h('option', { value: snap.name }, snap.name || '(unnamed)'));
    this.el.hidden = false; // shown once the job has published a cloud
    this.clouds.set(snap.name, snap);
    if (!this.latest || snap.step >= this.latest.step) this.latest = snap;
    const want = this.wanted();
    if (want) this.load(want);
  }

  /** Snapshots of a listing (any order). */
  noteAll(list) {
    for (const s of list) this.note(s);
  }

  async ensureViewer() {
    if (this.viewer) return this.viewer;
    if (!this.viewerLoading) {
      this.viewerLoading = import('./cloud_viewer.js').then((m) => {
        if (!m.webglAvailable()) throw new Error('WebGL is not available in this browser.');
        if (!this.ctx.alive()) return null;
        this.viewer = new m.CloudViewer(this.box);
        this.viewer.setPointSize(Number(this.pointSize.value));
        this.viewer.setColorMode(this.colorMode.value);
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
      this.box.dataset.sid = snap.sid;
      this.box.dataset.points = String(cloud.count);
      this.caption.textContent = `${snap.name || 'cloud'} · step ${snap.step} · ${cloud.count.toLocaleString()} points` +
        (cloud.groups.length > 1 ? ` in ${cloud.groups.length} clouds` : '');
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
