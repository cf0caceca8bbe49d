// A static uPlot x/y chart for the diagnostics: lines, scatter points and mean ± std bands, on
// data that is read once (no streaming). The container's `data-points` holds the number of
// points of the first series, `data-chart` its name; it follows the container's width.

import uPlot from 'uplot';
import 'uplot/dist/uPlot.min.css';
import { meanStdBand } from '../lib/diagnostics.js';
import { formatNumber } from '../lib/format.js';
import { h } from './dom.js';

const AXIS = { stroke: '#555', grid: { stroke: '#eee' }, ticks: { stroke: '#ddd' } };

/** A series' faint fill colour: "#rrggbb" + alpha. */
export const fill = (hex, alpha = '2a') => `${hex}${alpha}`;

/**
 * Series kinds: {label, color, kind: 'line' | 'points' | 'band-edge', dash, width, size}.
 * Bands: [{upper, lower, color}] indices into `series` (0-based, the x column excluded).
 */
export class PlotChart {
  /**
   * @param {{name: string, title: string, xLabel: string, yLabel: string,
   *          x: number[], ys: (number|null)[][], series: object[], bands?: object[],
   *          xRange?: [number, number], yRange?: [number, number]|null, height?: number,
   *          xValues?: (v: number) => string}} o
   */
  constructor(o) {
    this.o = o;
    this.plotEl = h('div', { className: 'chart-plot' });
    this.el = h('figure', { className: 'chart plot-chart', dataset: { chart: o.name, points: String(countFinite(o.ys[0])) } },
      h('figcaption', {}, o.title), this.plotEl);
    this.plot = null;
    this.width = 0;
    this.resizeObserver = new ResizeObserver(() => this.resize());
    this.resizeObserver.observe(this.el);
  }

  /** Draws once the element is in the document (its width is known). */
  draw() {
    const o = this.o;
    this.destroyPlot();
    const width = this.measure();
    const series = [{ label: o.xLabel, value: (u, v) => (o.xValues ? o.xValues(v) : formatNumber(v)) }];
    for (const s of o.series) {
      const base = { label: s.label, stroke: s.color, width: s.width ?? 1.5, spanGaps: true, value: (u, v) => formatNumber(v) };
      if (s.dash) base.dash = s.dash;
      if (s.kind === 'points') {
        Object.assign(base, { paths: () => null, points: { show: true, size: s.size ?? 5, stroke: s.color, fill: fill(s.color, '99'), width: 1 } });
      } else if (s.kind === 'band-edge') {
        Object.assign(base, { stroke: fill(s.color, '55'), width: 1, points: { show: false } });
      } else {
        base.points = { show: s.showPoints ?? false, size: 5, fill: s.color };
      }
      series.push(base);
    }
    const bands = (o.bands || []).map((b) => ({ series: [b.upper + 1, b.lower + 1], fill: fill(b.color, '22') }));
    const scale = (range) => (range ? { range: () => range } : {});
    this.plot = new uPlot({
      width,
      height: o.height ?? 220,
      series,
      bands,
      scales: { x: { time: false, ...scale(o.xRange) }, y: scale(o.yRange) },
      axes: [
        { ...AXIS, label: o.xLabel, size: 38, labelSize: 16, values: (u, vals) => vals.map((v) => (o.xValues ? o.xValues(v) : formatNumber(v))) },
        { ...AXIS, label: o.yLabel, size: 58, labelSize: 16, values: (u, vals) => vals.map(formatNumber) },
      ],
      legend: { live: true },
      cursor: { drag: { x: true, y: false } },
    }, [o.x, ...o.ys], this.plotEl);
    // the band edges only shape the band: no legend entries of their own
    const rows = this.plot.root.querySelectorAll('.u-legend .u-series');
    o.series.forEach((s, i) => {
      if (s.kind === 'band-edge' && rows[i + 1]) rows[i + 1].style.display = 'none';
    });
    this.width = width;
  }

  measure() {
    return Math.max(240, Math.floor(this.el.clientWidth || 400));
  }

  resize() {
    if (!this.el.isConnected) return;
    if (!this.plot) return this.draw();
    const w = this.measure();
    if (w !== this.width) {
      this.width = w;
      this.plot.setSize({ width: w, height: this.o.height ?? 220 });
    }
  }

  destroyPlot() {
    if (this.plot) this.plot.destroy();
    this.plot = null;
  }

  destroy() {
    this.resizeObserver.disconnect();
    this.destroyPlot();
    this.el.remove();
  }
}

function countFinite(a) {
  let n = 0;
  for (const v of a || []) if (typeof v === 'number' && Number.isFinite(v)) n++;
  return n;
}

/** uPlot.join of tables [[xs, ys...], ...] with ascending xs: one x column, nulls where a
 * table has no value. */
export const joinTables = (tables) => (tables.length === 1 ? tables[0] : uPlot.join(tables));

/** NaN → null (uPlot's gap). */
export const gaps = (a) => a.map((v) => (Number.isFinite(v) ? v : null));

/** mean ± std as two arrays (null where the mean is undefined). */
export const band = meanStdBand;
