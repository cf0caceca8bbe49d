// One uPlot line chart per metric name. The job's own run is drawn raw (faint) and smoothed;
// overlaid runs are drawn smoothed only. The container's `data-points` attribute holds the
// number of points of the job's own series and `data-run-points` those of every run, own run
// first, comma-separated (tests and people can read them).
//
// A chart of a group of metrics (lib/series.js metricGroups) is the same chart with one line per
// metric instead of one per run: `data-group` instead of `data-metric`, and each line on its own
// y scale (its `scale`, an axis each: the first on the left, the second on the right).

import uPlot from 'uplot';
import 'uplot/dist/uPlot.min.css';
import { ema } from '../lib/series.js';
import { formatNumber } from '../lib/format.js';
import { h } from './dom.js';

export const RUN_COLORS = ['#1f6feb', '#d9480f', '#2b8a3e', '#ae3ec9', '#0c8599', '#e67700', '#5c7cfa', '#c2255c'];

const HEIGHT = 200;

export class MetricChart {
  /**
   * @param {string} name metric name (or a group's key)
   * @param {{caption?: string, group?: boolean}} [opts] caption (default: the name); group: a
   *   chart of several metrics (data-group instead of data-metric)
   */
  constructor(name, { caption = name, group = false } = {}) {
    this.name = name;
    this.plotEl = h('div', { className: 'chart-plot' });
    this.el = h('figure', { className: 'chart', dataset: { [group ? 'group' : 'metric']: name, points: '0' } },
      h('figcaption', {}, caption), this.plotEl);
    this.plot = null;
    this.signature = '';
    this.width = 0;
  }

  /**
   * @param {{label: string, steps: number[], values: number[], own: boolean, color: string,
   *          scale?: string, axis?: string}[]} runs scale: the y scale of the line (default 'y');
   *   axis: that scale's axis label
   * @param {number} smoothing EMA weight in [0, 1)
   */
  update(runs, smoothing) {
    const own = runs.find((r) => r.own);
    this.el.dataset.points = String(own ? own.steps.length : 0);
    this.el.dataset.runPoints = runs.map((r) => r.steps.length).join(',');
    const tables = [];
    const series = [{ label: 'step' }];
    const scales = [];
    for (const r of runs) {
      if (r.steps.length === 0) continue;
      const scale = r.scale ?? 'y';
      if (!scales.some((s) => s.scale === scale)) scales.push({ scale, label: r.axis ?? '', color: r.color });
      if (r.own && smoothing > 0) {
        tables.push([r.steps, r.values, ema(r.values, smoothing)]);
        series.push({ label: `${r.label} (raw)`, scale, stroke: fade(r.color), width: 1, spanGaps: true, value: (u, v) => formatNumber(v) });
        series.push({ label: r.label, scale, stroke: r.color, width: 2, spanGaps: true, value: (u, v) => formatNumber(v) });
      } else {
        tables.push([r.steps, smoothing > 0 ? ema(r.values, smoothing) : r.values]);
        series.push({ label: r.label, scale, stroke: r.color, width: r.own ? 1.5 : 1.5, spanGaps: true, value: (u, v) => formatNumber(v) });
      }
    }
    // the y axes' labels, one per scale (read by tests; uPlot draws them on the canvas)
    this.el.dataset.axes = scales.length > 1 ? scales.map((s) => s.label).join('|') : '';
    if (tables.length === 0) {
      this.destroyPlot();
      return;
    }
    const data = tables.length === 1 ? tables[0] : uPlot.join(tables);
    const signature = series.map((s) => s.label + s.stroke + s.scale).join('|');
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
          ...yAxes(scales),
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

/** One y axis per scale: the usual one when there is one; with several, the first on the left,
 * the others on the right, each labelled and coloured like its line. */
function yAxes(scales) {
  const values = (u, vals) => vals.map(formatNumber);
  if (scales.length <= 1) {
    return [{ scale: scales[0]?.scale ?? 'y', size: 56, stroke: '#555', grid: { stroke: '#eee' }, ticks: { stroke: '#ddd' }, values }];
  }
  return scales.map((s, i) => ({
    scale: s.scale, side: i === 0 ? 3 : 1, label: s.label, labelSize: 14, size: 56, stroke: s.color,
    grid: { show: i === 0, stroke: '#eee' }, ticks: { stroke: '#ddd' }, values,
  }));
}

function fade(hex) {
  return `${hex}55`;
}
