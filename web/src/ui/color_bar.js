// A vertical colour bar of the diagnostics' colour map (lib/diagnostics.js): the gradient, low at
// the bottom, with round tick values and a title. `set(lo, hi)` relabels it.

import { colormapGradient, niceTicks } from '../lib/diagnostics.js';
import { formatNumber } from '../lib/format.js';
import { h, setChildren } from './dom.js';

export class ColorBar {
  /** @param {string} title e.g. "distance" or "angle (deg)" */
  constructor(title, format = formatNumber) {
    this.format = format;
    this.ticks = h('div', { className: 'color-bar-ticks' });
    this.el = h('figure', { className: 'color-bar', role: 'img' },
      h('figcaption', {}, title),
      h('div', { className: 'color-bar-body' }, h('div', { className: 'color-bar-ramp', style: { background: colormapGradient('to top') } }), this.ticks));
    this.title = title;
  }

  set(lo, hi) {
    this.lo = lo;
    this.hi = hi;
    const span = hi - lo || 1;
    const ticks = niceTicks(lo, hi, 5);
    setChildren(this.ticks, ticks.map((v) => h('span', { className: 'color-bar-tick', style: { bottom: `${((v - lo) / span) * 100}%` } }, this.format(v))));
    this.el.dataset.lo = String(lo);
    this.el.dataset.hi = String(hi);
    this.el.setAttribute('aria-label', `colour scale ${this.title}: blue ${this.format(lo)} to red ${this.format(hi)}`);
  }
}
