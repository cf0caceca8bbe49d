// One uPlot line chart per metric name. The job's own run is drawn raw (faint) and smoothed;
// overlaid runs are drawn smoothed only. The container's `data-points` attribute holds the
// number of points of the job's own series and `data-run-points` those of every run, own run
// first, comma-separated (tests and people can read them).

import uPlot from 'uplot';
import 'uplot/dist/uPlot.min.css';
import { ema } from '../lib/series.js';
import { formatNumber } from '../lib/format.js';
import { h } from './dom.js';

export const RUN_COLORS = ['#1f6feb', '#d9480f', '#2b8a3e', '#ae3ec9', '#0c8599', '#e67700', '#5c7cfa', '#c2255c'];

const HEIGHT = 200;

export class MetricChart {
  /** @param {string} name metric name */
  constructor(name) {
    this.name = name;
    this.plotEl = h('div', { className: 'chart-plot' });
    this.el = h('figure', { className: 'chart', dataset: { metric: name, points: '0' } },
      h('figcaption', {}, name), this.plotEl);
    this.plot = null;
    this.signature = '';
    this.width = 0;
  }

  /**
   * @param {{label: string, steps: number[], values: number[], own: boolean, color: string}[]} runs
   * @param {number} smoothing EMA weight in [0, 1)
   */
  update(runs, smoothing) {
    const own = runs.find((r) => r.own);
    this.el.dataset.points = String(own ? own.steps.length : 0);
    this.el.dataset.runPoints = runs.map((r) => r.steps.length).join(',');
    const tables = [];
    const series = [{ label: 'step' }];
    for (const r of runs) {
      if (r.steps.length === 0) continue;
      if (r.own && smoothing > 0) {
        tables.push([r.steps, r.values, ema(r.values, smoothing)]);
        series.push({ label: `${r.label} (raw)`, stroke: fade(r.color), width: 1, spanGaps: true, value: (u, v) => formatNumber(v) });
        series.push({ label: r.label, stroke: r.color, width: 2, spanGaps: true, value: (u, v) => formatNumber(v) });
      } else {
        tables.push([r.steps, smoothing > 0 ? ema(r.values, smoothing) : r.values]);
        series.push({ label: r.label, stroke: r.color, width: r.own ? 1.5 : 1.5, spanGaps: true, value: (u, v) => formatNumber(v) });
      }
    }
    if (tables.length === 0) {
      this.destroyPlot();
      return;
    }
    const data = tables.length === 1 ? tables[0] : uPlot.join(tables);
    const signature = series.map((s) => s.label + s.stroke).join('|');
    const width = this.measure();
    if (!this.plot || signature !== this.signature) {
      this.destroyPlot();
      this.signature = signature;
      this.plot = new uPlot({
        width,
        height: HEIGHT,
        series,
        scales: { x: { time: false } },
        axes: [
          { label: 'step', size: 36, labelSize: 14, stroke: '#555', grid: { stroke: '#eee' }, ticks: { stroke: '#ddd' } },
          { size: 56, stroke: '#555', grid: { stroke: '#eee' }, ticks: { stroke: '#ddd' }, values: (u, vals) => vals.map(formatNumber) },
        ],
        legend: { live: true },
        cursor: { drag: { x: true, y: false } },
      }, data, this.plotEl);
      this.width = width;
    } else {
      this.plot.setData(data);
    }
  }

  measure() {
    return Math.max(240, Math.floor(this.plotEl.clientWidth || this.el.clientWidth || 400));
  }

  resize() {
    if (!this.plot) return;
    const w = this.measure();
    if (w !== this.width) {
      this.width = w;
      this.plot.setSize({ width: w, height: HEIGHT });
    }
  }

  destroyPlot() {
    if (this.plot) this.plot.destroy();
    this.plot = null;
    this.signature = '';
  }

  destroy() {
    this.destroyPlot();
    this.el.remove();
  }
}

function fade(hex) {
  return `${hex}55`;
}
