// Calibration view: latent distance against geodesic angle for random pairs (scatter), the
// least-squares fit line, the ideal line y = x, and the mean ± std of each angle bin; next to
// it Pearson, Spearman, R², slope and intercept. `ctx.ranges` (report) fixes the axes' ranges.

import { calibrationRanges } from '../lib/diagnostics.js';
import { formatNumber } from '../lib/format.js';
import { h } from './dom.js';
import { PlotChart, band, gaps, joinTables } from './plot_chart.js';

export function mount(host, d, ctx = {}) {
  // the scatter sorted by angle (uPlot wants ascending x)
  const order = d.angle.map((_, i) => i).filter((i) => Number.isFinite(d.angle[i]) && Number.isFinite(d.distance[i]));
  order.sort((i, j) => d.angle[i] - d.angle[j]);
  const xs = order.map((i) => d.angle[i]);
  const ys = order.map((i) => d.distance[i]);
  const { slope, intercept } = d.fit;
  const x0 = 0;
  const x1 = Math.PI;
  const fitLine = [[x0, x1], Number.isFinite(slope) ? [intercept + slope * x0, intercept + slope * x1] : [null, null]];
  const ideal = [[x0, x1], [x0, x1]];
  const bins = d.binned.centre.map((c, i) => i).filter((i) => Number.isFinite(d.binned.centre[i]));
  const bx = bins.map((i) => d.binned.centre[i]);
  const bm = gaps(bins.map((i) => d.binned.mean[i]));
  const [bu, bl] = band(bins.map((i) => d.binned.mean[i]), bins.map((i) => d.binned.std[i]));
  const tables = [[xs, ys], [fitLine[0], fitLine[1]], [ideal[0], ideal[1]]];
  if (bx.length) tables.push([bx, bm, bu, bl]);
  const data = joinTables(tables);
  const series = [
    { label: 'pairs', color: '#5c7cfa', kind: 'points', size: 4 },
    { label: `fit ${formatNumber(slope)}·θ + ${formatNumber(intercept)}`, color: '#d9480f', width: 2 },
    { label: 'ideal y = θ', color: '#868e96', dash: [5, 4], width: 1 },
  ];
  const bands = [];
  if (bx.length) {
    series.push({ label: 'bin mean', color: '#2b8a3e', width: 2, showPoints: true });
    series.push({ label: '+ std', color: '#2b8a3e', kind: 'band-edge' }, { label: '− std', color: '#2b8a3e', kind: 'band-edge' });
    bands.push({ upper: 4, lower: 5, color: '#2b8a3e' });
  }
  const r = ctx.ranges ?? calibrationRanges(d);
  const chart = new PlotChart({
    name: 'calibration', title: `${d.object}: latent distance vs geodesic angle`,
    xLabel: d.xLabel, yLabel: d.yLabel, x: data[0], ys: data.slice(1), series, bands,
    xRange: [r.x.lo, r.x.hi], yRange: [r.y.lo, r.y.hi * 1.05], height: 260,
  });
  chart.el.dataset.points = String(xs.length);
  const stat = (label, v, title = '') => h('tr', { title }, h('th', { scope: 'row' }, label), h('td', { className: 'num mono' }, typeof v === 'number' ? formatNumber(v) : String(v)));
  const stats = h('table', { className: 'data diag-stats' }, h('tbody', {},
    stat('Pearson r', d.pearson, 'linear correlation of distance and angle'),
    stat('Spearman ρ', d.spearman, 'rank correlation: monotonic in the angle'),
    stat('R²', d.fit.r2, 'of the least-squares line'),
    stat('slope', slope, 'latent distance per radian (1: calibrated)'),
    stat('intercept', intercept),
    stat('pairs', xs.length),
    stat('bins', bx.length)));
  const el = h('div', { className: 'diag-view diag-calibration' }, h('div', { className: 'diag-chart-row' }, chart.el, stats));
  host.append(el);
  return {
    el,
    destroy() {
      chart.destroy();
      el.remove();
    },
  };
}
