// The job page's latest rendered frame (`GET .../frames/latest?name=`). Hidden until the job
// has published a frame; the frame is asked for only once a frame snapshot is known (from the
// snapshot listing or a `snapshot` event), and by that snapshot's name, so a job without frames
// makes no request that 404s and the image shown is the one the snapshot announced.
//
// A panel of pages/job.js: constructor(ctx) builds `el`; note(snapshot) takes a frame snapshot
// (lib/jobs.js normalizeSnapshot) and shows the newest frame; refresh() reads it again when
// one is known; destroy(). ctx: the page's {jobId, alive()}.

import { ApiError, apiPath, get } from '../api.js';
import { h } from './dom.js';

export class FramePanel {
  constructor(ctx) {
    this.ctx = ctx;
    this.snap = null;
    this.url = '';
    this.loading = false;
    this.again = false;
    this.img = h('img', { className: 'frame', id: 'frame-image', alt: 'latest rendered frame', hidden: true });
    this.caption = h('p', { className: 'caption' }, 'No frame yet.');
    this.el = h('section', { className: 'panel', 'aria-labelledby': 'frame-h', hidden: true },
      h('div', { className: 'section-head' }, h('h2', { id: 'frame-h' }, 'Latest frame')), this.img, this.caption);
  }

  /** A frame snapshot {sid, kind, name, step}: the newest is fetched and shown. */
  note(snap) {
    if (!this.snap || snap.step >= this.snap.step) this.snap = snap;
    this.load();
  }

  /** Reads the newest frame again (after the job ended), if the job has published any. */
  refresh() {
    if (this.snap) this.load();
  }

  async load() {
    if (this.loading) {
      this.again = true;
      return;
    }
    this.loading = true;
    try {
      const snap = this.snap;
      const blob = await get(apiPath('getLatestFrame', { id: this.ctx.jobId }, { name: snap.name }), { as: 'blob' });
      if (!this.ctx.alive()) return;
      const url = URL.createObjectURL(blob);
      await new Promise((resolve, reject) => {
        this.img.onload = resolve;
        this.img.onerror = () => reject(new Error('the image does not decode'));
        this.img.src = url;
      });
      if (this.url) URL.revokeObjectURL(this.url);
      this.url = url;
      this.img.hidden = false;
      this.el.hidden = false; // shown once the job has published a frame
      this.img.dataset.sid = snap.sid;
      this.caption.textContent = `${snap.name || 'frame'} · step ${snap.step}`;
    } catch (e) {
      if (!this.ctx.alive()) return;
      // a 404: the frame's file is gone (pruned); the next snapshot brings another
      if (!(e instanceof ApiError && e.status === 404)) {
        this.caption.textContent = `Cannot load the frame: ${e.message}`;
        this.el.hidden = false;
      }
    } finally {
      this.loading = false;
      if (this.again && this.ctx.alive()) {
        this.again = false;
        this.load();
      }
    }
  }

  destroy() {
    if (this.url) URL.revokeObjectURL(this.url);
  }
}
