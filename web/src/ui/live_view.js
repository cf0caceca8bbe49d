// The live session's view: the newest frame of the session's `live` camera, fetched in a loop
// (`GET .../frames/latest?name=live` with If-None-Match, so an unchanged frame is a 304 and no
// bytes). One request at a time: a frame published while one is in flight is not queued, the
// next request simply gets the newest (frames are dropped, never piled up). The loop polls
// about twice per frame of the session's frame rate while it runs (lib/session.js
// framePollDelay), slower while paused or queued, is woken at once by a `snapshot` event of a
// newer frame, reads the last frame once the job has ended and stops, and stops when the page
// goes. Each frame drawn is reported with its step (X-Snapshot-Step) and the time it was drawn
// (performance.now()), which the panel's latency tracker needs.
//
// Started only once a frame of that name is known (the snapshot listing or a `snapshot`
// event), so a session that has not drawn yet makes no request that 404s.

import { ApiError, apiPath, get } from '../api.js';
import { framePollDelay } from '../lib/session.js';
import { h } from './dom.js';

export const LIVE_FRAME = 'live';

export class LiveView {
  /**
   * @param {object} ctx the page's context ({jobId, alive()})
   * @param {{status: () => {state: string, paused: boolean, frameRate: number},
   *          onFrame: (f: {step: number, at: number, sid: string}) => void}} hooks
   */
  constructor(ctx, hooks) {
    this.ctx = ctx;
    this.hooks = hooks;
    this.known = null; // the newest `live` snapshot announced
    this.etag = '';
    this.step = null;
    this.shown = 0;
    this.recent = []; // display times of the last second's frames (fps)
    this.started = false;
    this.stopped = false;
    this.wakeUp = null;
    this.woken = false;
    this.abort = new AbortController();
    this.canvas = h('canvas', { className: 'live-frame', id: 'session-frame', width: 480, height: 360, role: 'img', 'aria-label': 'live view of the session' });
    this.caption = h('p', { className: 'caption', id: 'session-frame-caption' }, 'Waiting for the session\'s first frame…');
    this.el = h('figure', { className: 'live-view' }, this.canvas, this.caption);
  }

  /** A `live` frame snapshot {sid, step} was announced: start the loop, or wake it. */
  note(snap) {
    if (!this.known || snap.step >= this.known.step) this.known = snap;
    if (!this.started) {
      this.started = true;
      this.run();
    } else if (this.step === null || snap.step > this.step) {
      this.wake();
    }
  }

  /** Something changed (a newer frame, the job's state): ask now rather than after the wait. */
  wake() {
    this.woken = true;
    if (this.wakeUp) this.wakeUp();
  }

  sleep(ms) {
    return new Promise((resolve) => {
      if (this.woken) {
        resolve();
        return;
      }
      const t = setTimeout(done, ms);
      const self = this;
      function done() {
        clearTimeout(t);
        self.wakeUp = null;
        resolve();
      }
      this.wakeUp = done;
    });
  }

  async run() {
    let finalRead = false;
    let failures = 0;
    while (this.ctx.alive() && !this.stopped) {
      this.woken = false;
      const t0 = performance.now();
      const status = this.hooks.status();
      const delay = framePollDelay(status);
      try {
        await this.fetchOnce();
        failures = 0;
      } catch (e) {
        if (e?.name === 'AbortError' || !this.ctx.alive()) return;
        failures++;
        // a 404: the frame was pruned between the listing and the read; the next one comes
        if (!(e instanceof ApiError && e.status === 404)) this.caption.textContent = `Cannot load the live frame: ${e.message}`;
      }
      if (delay === null) {
        // the job ended: the read above was made after it, so it got the last frame
        if (finalRead) break;
        finalRead = true;
        continue;
      }
      const wait = failures ? Math.min(5000, 500 * 2 ** Math.min(failures, 4)) : delay - (performance.now() - t0);
      if (wait > 0) await this.sleep(wait);
    }
  }

  /** One read: a new frame is drawn (true), an unchanged one is a 304 (false). */
  async fetchOnce() {
    const res = await get(apiPath('getLatestFrame', { id: this.ctx.jobId }, { name: LIVE_FRAME }), {
      as: 'blob', meta: true, signal: this.abort.signal, headers: this.etag ? { 'If-None-Match': this.etag } : {},
    });
    if (res.status === 304 || !this.ctx.alive()) return false;
    const header = res.headers.get('X-Snapshot-Step');
    const step = header !== null && header !== '' && Number.isFinite(Number(header)) ? Number(header) : this.known?.step ?? 0;
    const sid = res.headers.get('X-Snapshot-Id') ?? '';
    const bitmap = await createImageBitmap(res.body);
    if (!this.ctx.alive() || this.stopped) {
      bitmap.close();
      return false;
    }
    if (this.canvas.width !== bitmap.width || this.canvas.height !== bitmap.height) {
      this.canvas.width = bitmap.width;
      this.canvas.height = bitmap.height;
    }
    this.canvas.getContext('2d').drawImage(bitmap, 0, 0);
    bitmap.close();
    const at = performance.now();
    this.etag = res.headers.get('ETag') ?? '';
    this.step = step;
    this.shown++;
    this.recent.push(at);
    while (this.recent.length && this.recent[0] < at - 1000) this.recent.shift();
    Object.assign(this.canvas.dataset, { step: String(step), sid, frames: String(this.shown) });
    this.caption.textContent = `step ${step} · ${this.shown} frame${this.shown === 1 ? '' : 's'} shown · ${this.recent.length} fps`;
    this.hooks.onFrame({ step, at, sid });
    return true;
  }

  destroy() {
    this.stopped = true;
    this.abort.abort();
    if (this.wakeUp) this.wakeUp();
  }
}
