// The job page's log tail (the last LOG_TAIL_LINES lines of `GET .../log`), kept scrolled to
// the bottom while the reader is there.
//
// A panel of pages/job.js: constructor(ctx) builds `el`; load() reads the tail; schedule()
// reads it soon (coalescing the `log` events of a burst). ctx: the page's {jobId, alive(), later}.

import { ApiError, apiPath, get } from '../api.js';
import { lastLines } from '../lib/format.js';
import { h } from './dom.js';

export const LOG_TAIL_LINES = 1000;

export class LogPanel {
  constructor(ctx) {
    this.ctx = ctx;
    this.timer = 0;
    this.pre = h('pre', { className: 'log', id: 'job-log', tabIndex: 0, 'aria-label': 'job log' });
    this.el = h('section', { className: 'panel', 'aria-labelledby': 'log-h' },
      h('div', { className: 'section-head' }, h('h2', { id: 'log-h' }, 'Log')), this.pre);
  }

  schedule() {
    if (this.timer) return;
    this.timer = this.ctx.later(() => {
      this.timer = 0;
      this.load();
    }, 500);
  }

  async load() {
    try {
      const text = await get(apiPath('getLog', { id: this.ctx.jobId }, { tail: LOG_TAIL_LINES }), { as: 'text' });
      if (!this.ctx.alive()) return;
      const pre = this.pre;
      const atBottom = pre.scrollTop + pre.clientHeight >= pre.scrollHeight - 8;
      pre.textContent = lastLines(text, LOG_TAIL_LINES) || '(empty)';
      if (atBottom) pre.scrollTop = pre.scrollHeight;
    } catch (e) {
      if (this.ctx.alive() && !(e instanceof ApiError && e.status === 404)) this.pre.textContent = `Cannot load the log: ${e.message}`;
    }
  }
}
