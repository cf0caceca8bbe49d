// Symmetry-stress view (appendix "Symmetry Stress Cases"): the cross-axis rotation pairs whose
// embedding displacements are nearly parallel (cosine at or above the threshold, best first),
// or the best pair when none is, as a table, and the job's renders of the top pairs (reference
// and both rotated clouds, then their overlay). ctx.fetchImage(path) → object URL.

import { pairName } from '../lib/diagnostics.js';
import { formatNumber } from '../lib/format.js';
import { h } from './dom.js';

const deg = (v) => (Number.isFinite(v) ? `${formatNumber(v)}°` : '');

export function mount(host, d, ctx = {}) {
  const urls = [];
  const rows = d.pairs.length ? d.pairs : d.best ? [d.best] : [];
  const below = d.pairs.length === 0;
  const cosineCell = (c) => h('td', { className: 'num mono cosine-cell' },
    h('span', { className: 'cosine-bar', style: { width: `${Math.max(0, Math.min(1, Number.isFinite(c) ? c : 0)) * 100}%` }, 'aria-hidden': 'true' }),
    h('span', { className: 'cosine-value' }, formatNumber(c)));
  const body = h('tbody', {}, rows.map((p, i) => h('tr', { dataset: { rank: String(i + 1) } },
    h('td', { className: 'num' }, below ? 'best' : String(i + 1)),
    h('td', { className: 'mono' }, `${p.axis1} ${deg(p.deg1)}`),
    h('td', { className: 'mono' }, `${p.axis2} ${deg(p.deg2)}`),
    cosineCell(p.cosine),
    h('td', { className: 'num mono' }, deg(p.geodesic)),
    h('td', { className: 'num mono' }, formatNumber(p.distance1)),
    h('td', { className: 'num mono' }, formatNumber(p.distance2)),
    h('td', {}, p.image ? h('a', { href: '#', className: 'render-link', dataset: { image: p.image }, onclick: (e) => {
      e.preventDefault();
      document.getElementById(figureId(p.image))?.scrollIntoView({ block: 'nearest', behavior: 'smooth' });
    } }, 'render') : ''))));
  const table = h('table', { className: 'data symmetry-pairs' },
    h('thead', {}, h('tr', {}, ['#', 'rotation 1', 'rotation 2', 'cosine', 'geodesic', '|d₁|', '|d₂|', ''].map((c, i) => h('th', { scope: 'col', className: i === 0 || (i >= 3 && i <= 6) ? 'num' : '' }, c)))),
    body);
  const threshold = Number.isFinite(d.threshold) ? formatNumber(d.threshold) : '?';
  const note = h('p', { className: 'caption' }, below
    ? `No cross-axis pair reaches cosine ${threshold}; the best one is shown.`
    : `${d.above} cross-axis pair${d.above === 1 ? '' : 's'} with cosine ≥ ${threshold}${d.above > d.pairs.length ? ` (the top ${d.pairs.length} listed)` : ''}; ` +
      'cosine of the displacements d = z(R) − z(I) of the resampling-mean embeddings.');
  const figures = h('div', { className: 'symmetry-renders' });
  const el = h('div', { className: 'diag-view diag-symmetry', dataset: { pairs: String(rows.length) } }, note, table, figures);
  host.append(el);

  const figureId = (image) => `render-${ctx.idPrefix ?? ''}${image.replace(/[^a-z0-9_-]/gi, '_')}`;
  for (const r of d.renders) {
    const img = h('img', { className: 'diag-image', alt: `renders of ${d.object}: ${pairName(r)}`, loading: 'lazy' });
    const fig = h('figure', { className: 'symmetry-render', id: figureId(r.image) }, img,
      h('figcaption', {}, `${pairName(r)} · cosine ${formatNumber(r.cosine)} · geodesic ${deg(r.geodesic)}`));
    figures.append(fig);
    if (ctx.fetchImage) {
      ctx.fetchImage(r.image).then((url) => {
        urls.push(url);
        img.src = url;
      }).catch((e) => {
        fig.append(h('p', { className: 'caption error' }, `Cannot load ${r.image}: ${e.message}`));
      });
    }
  }
  return {
    el,
    destroy() {
      for (const u of urls) URL.revokeObjectURL(u);
      el.remove();
    },
  };
}
