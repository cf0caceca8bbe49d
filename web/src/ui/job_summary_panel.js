// The job page's summary (summary.json of the run, from the job document) and resolved config.
// Panels of pages/job.js: `el`; render(job) shows a job (lib/jobs.js normalizeJob).

import { formatNumber } from '../lib/format.js';
import { h, setChildren } from './dom.js';

/** The summary's entries ([key, value]); none when it is not an object. */
export const summaryEntries = (summary) => (summary && typeof summary === 'object' && !Array.isArray(summary) ? Object.entries(summary) : []);

/** A summary value as text, or null when it is too big to show inline (it is folded). */
export function summaryText(v) {
  if (typeof v === 'number') return formatNumber(v);
  if (typeof v === 'string' || typeof v === 'boolean' || v === null) return String(v);
  if (Array.isArray(v) && v.length <= 8 && v.every((x) => typeof x === 'number')) return `[${v.map(formatNumber).join(', ')}]`;
  return JSON.stringify(v, null, 1).length <= 80 ? JSON.stringify(v) : null;
}

export class SummaryPanel {
  constructor() {
    this.body = h('tbody');
    this.shown = '';
    this.el = h('section', { className: 'panel', 'aria-labelledby': 'summary-h', hidden: true },
      h('div', { className: 'section-head' }, h('h2', { id: 'summary-h' }, 'Summary')),
      h('table', { className: 'data summary' }, this.body));
  }

  render(job) {
    const entries = summaryEntries(job.raw.summary);
    const key = JSON.stringify(entries);
    if (key === this.shown) return;
    this.shown = key;
    // scalars and short number lists inline; anything bigger folded (evaluation tables...)
    const show = (v) => {
      const text = summaryText(v);
      if (text !== null) return text;
      const size = Array.isArray(v) ? `${v.length} items` : `${Object.keys(v).length} keys`;
      return h('details', {}, h('summary', {}, size), h('pre', { className: 'summary-json' }, JSON.stringify(v, null, 1)));
    };
    setChildren(this.body, entries.map(([k, v]) => h('tr', {}, h('th', { scope: 'row' }, k), h('td', { className: 'mono' }, show(v)))));
    this.el.hidden = entries.length === 0;
  }
}

export class ConfigPanel {
  constructor() {
    this.pre = h('pre', { className: 'config mono' });
    this.el = h('details', { className: 'panel config-panel' }, h('summary', {}, 'Config'), this.pre);
  }

  render(job) {
    if (job.config && !this.pre.textContent) this.pre.textContent = JSON.stringify(job.config, null, 2);
  }
}
