// Rotation-sweep view (paper Fig. "rotation sweep", appendix "Rotation Surface Plots"): the mean
// embedding distance |z(R) − z(I)| over a grid of two-axis rotations as an interactive 3D
// surface, one axis pair at a time (X–Y, Y–Z, Z–X), with a colour bar and a hover read-out of
// mean ± std. Without WebGL it shows the job's PNG heat maps instead.
//
// ctx: {range: {lo, hi}} a common colour/height scale (the report's two columns);
//      {link} an event hub (ui/diag_views.js) shared by linked views: the axis pair and the
//      camera follow the other column; {fetchImage(path)} → object URL of an artifact.

import { pairLabel, sweepRange } from '../lib/diagnostics.js';
import { formatNumber } from '../lib/format.js';
import { ColorBar } from './color_bar.js';
import { webglAvailable } from './viewer_base.js';
import { h } from './dom.js';
import { SurfaceViewer } from './surface_viewer.js';

export function mount(host, d, ctx = {}) {
  const range = ctx.range ?? sweepRange([d]);
  let current = d.surfaces[0].key;
  const buttons = d.surfaces.map((s) => h('button', {
    type: 'button', className: 'segment', dataset: { surface: s.key }, 'aria-pressed': String(s.key === current),
    onclick: () => select(s.key, true),
  }, pairLabel(s.key)));
  const reset = h('button', { type: 'button', className: 'secondary', onclick: () => viewer?.resetView() }, 'Reset view');
  const box = h('div', { className: 'surface-view' });
  const bar = new ColorBar('distance');
  bar.set(range.lo, range.hi);
  const readout = h('p', { className: 'caption readout', 'aria-live': 'polite' }, 'Hover the surface for values.');
  const caption = h('p', { className: 'caption' });
  const el = h('div', { className: 'diag-view diag-sweep', dataset: { surface: current } },
    h('div', { className: 'controls' }, h('span', {}, 'Axis pair'), h('div', { className: 'segments', role: 'group', 'aria-label': 'axis pair' }, buttons), reset),
    h('div', { className: 'surface-wrap' }, box, bar.el), readout, caption);
  host.append(el);

  let viewer = null;
  let fallbackUrl = '';
  const surfaceOf = (key) => d.surfaces.find((s) => s.key === key) ?? d.surfaces[0];
  const withAngles = (s) => ({ ...s, angles: d.angles });

  function describe() {
    const s = surfaceOf(current);
    const shared = ctx.range ? ' (scale shared with the other column)' : '';
    caption.textContent = `${s.composition || `R = R_${s.xAxis}(x) · R_${s.yAxis}(y)`} · value ${d.value} · ` +
      `${Number.isFinite(d.resamplings) ? `${d.resamplings} resampling${d.resamplings === 1 ? '' : 's'} · ` : ''}colour and height ${formatNumber(range.lo)}–${formatNumber(range.hi)}${shared}`;
  }

  function select(key, fromUser) {
    if (!d.surfaces.some((s) => s.key === key)) return;
    current = key;
    el.dataset.surface = key;
    for (const b of buttons) b.setAttribute('aria-pressed', String(b.dataset.surface === key));
    if (viewer) viewer.setSurface(withAngles(surfaceOf(key)));
    describe();
    if (fromUser && ctx.link) ctx.link.emit('surface', key, api);
  }

  if (webglAvailable()) {
    viewer = new SurfaceViewer(box);
    viewer.setRange(range.lo, range.hi);
    viewer.setSurface(withAngles(surfaceOf(current)));
    viewer.onHover((p) => {
      const s = surfaceOf(current);
      readout.textContent = p
        ? `${s.xAxis} ${formatNumber(p.x)}°, ${s.yAxis} ${formatNumber(p.y)}°: ${formatNumber(p.mean)}${Number.isFinite(p.std) ? ` ± ${formatNumber(p.std)}` : ''}`
        : 'Hover the surface for values.';
    });
    viewer.onViewChange((v) => ctx.link?.emit('view', v, api));
  } else {
    box.classList.add('fallback');
    readout.textContent = 'WebGL is not available: the heat maps the job drew instead.';
    reset.hidden = true;
    for (const b of buttons) b.disabled = true;
    if (ctx.fetchImage) {
      ctx.fetchImage(`sweep_${d.object}.png`).then((url) => {
        fallbackUrl = url;
        box.append(h('img', { src: url, alt: `rotation sweep heat maps of ${d.object}`, className: 'diag-image' }));
      }).catch(() => {});
    }
  }
  describe();

  const api = {
    el,
    /** Another linked view changed: follow it. */
    follow(type, value) {
      if (type === 'surface') select(value, false);
      else if (type === 'view' && viewer) viewer.setView(value);
    },
    destroy() {
      ctx.link?.off(api);
      if (viewer) viewer.dispose();
      if (fallbackUrl) URL.revokeObjectURL(fallbackUrl);
      el.remove();
    },
  };
  ctx.link?.on(api);
  return api;
}
