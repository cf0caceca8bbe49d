// Axis-delta cosine view (paper Sec. 3.2, appendix "Rotation axis Diagnostics"): with
// d_a(θ) = z(R_a(θ)) − z(I), the cosine of d_a(θ) and d_b(θ) for the axis pairs (low: the
// encoder separates the axes), the cosine of d_a at adjacent angles (near 1: smooth along an
// axis), and |d_a(θ)|; each a mean over resamplings with a ± std band. `ctx.ranges` (report)
// gives common y ranges.

import { AXIS_COLORS, axisCosineRanges, pairLabel } from '../lib/diagnostics.js';
import { formatNumber } from '../lib/format.js';
import { h } from './dom.js';
import { PlotChart, band, gaps, joinTables } from './plot_chart.js';

const deg = (v) => (Number.isFinite(v) ? `${formatNumber(v)}°` : '');
/** A cosine axis spans at least this much (a flat curve near 0.97 stays readable). */
const MIN_COSINE_SPAN = 0.05;

function chartOf(name, title, yLabel, curves, keyOf, xOf, range, minSpan = 0) {
  const tables = [];
  const series = [];
  const bands = [];
  curves.forEach((c, i) => {
    const x = xOf(c);
    const n = Math.min(x.length, c.mean.length);
    if (n === 0) return;
    const [up, lo] = band(c.mean.slice(0, n), c.std.slice(0, n));
    tables.push([x.slice(0, n), gaps(c.mean.slice(0, n)), up, lo]);
    const color = AXIS_COLORS[i % AXIS_COLORS.length];
    const at = series.length;
    series.push({ label: keyOf(c), color, width: 2, showPoints: true },
      { label: `${keyOf(c)} + std`, color, kind: 'band-edge' }, { label: `${keyOf(c)} − std`, color, kind: 'band-edge' });
    bands.push({ upper: at + 1, lower: at + 2, color });
  });
  if (tables.length === 0) return null;
  const data = joinTables(tables);
  let yRange = null;
  if (range) {
    const mid = (range.lo + range.hi) / 2;
    const half = Math.max((range.hi - range.lo) / 2, minSpan / 2, 1e-9) * 1.08;
    yRange = [mid - half, mid + half];
  }
  return new PlotChart({
    name, title, xLabel: 'rotation angle θ (deg)', yLabel, x: data[0], ys: data.slice(1), series, bands,
    yRange, xValues: deg, height: 210,
  });
}

export function mount(host, d, ctx = {}) {
  const r = ctx.ranges ?? axisCosineRanges(d);
  const charts = [
    chartOf('axis_cosine_cross', 'Cross-axis, same angle: cos(d_a(θ), d_b(θ))', 'cosine', d.cross, (c) => pairLabel(c.key), () => d.angles, r.cross, MIN_COSINE_SPAN),
    chartOf('axis_cosine_same', 'Same axis, adjacent angles: cos(d_a(θ−Δ), d_a(θ))', 'cosine', d.same, (c) => c.axis, (c) => c.angles, r.same, MIN_COSINE_SPAN),
    chartOf('axis_cosine_norm', 'Displacement norm |d_a(θ)|', 'distance', d.norm, (c) => c.axis, () => d.angles, r.norm),
  ].filter(Boolean);
  const el = h('div', { className: 'diag-view diag-axis-cosine' }, h('div', { className: 'diag-chart-grid' }, charts.map((c) => c.el)));
  host.append(el);
  return {
    el,
    destroy() {
      for (const c of charts) c.destroy();
      el.remove();
    },
  };
}
