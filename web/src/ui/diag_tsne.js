// t-SNE view (paper Fig. "t-SNE", appendix "Qualitative Angle t-SNE"): the 2-D embedding of
// single-axis rotation samples on a canvas, coloured by rotation angle (blue 0° → red max) or
// by axis, with one marker per axis (X circle, Y triangle, Z square), axis groups that can be
// hidden, optional lines joining successive angles of one axis and resampling, and a hover
// read-out. `ctx.maxDeg` (report) fixes the angle colour scale.

import { AXES, AXIS_COLORS, colorAt } from '../lib/diagnostics.js';
import { formatNumber } from '../lib/format.js';
import { ColorBar } from './color_bar.js';
import { h } from './dom.js';

const HEIGHT = 340;
const PAD = 14;
const MARKER = 4.2;

function drawMarker(g, axis, x, y, r) {
  g.beginPath();
  if (axis === 'Y') {
    g.moveTo(x, y - r * 1.2);
    g.lineTo(x + r * 1.1, y + r * 0.8);
    g.lineTo(x - r * 1.1, y + r * 0.8);
    g.closePath();
  } else if (axis === 'Z') {
    g.rect(x - r * 0.9, y - r * 0.9, r * 1.8, r * 1.8);
  } else {
    g.arc(x, y, r, 0, 2 * Math.PI);
  }
  g.fill();
  g.stroke();
}

/** A small canvas with the marker of `axis` (legend). */
function markerIcon(axis, color) {
  const c = h('canvas', { width: 14, height: 14, className: 'marker-icon', 'aria-hidden': 'true' });
  const g = c.getContext('2d');
  if (g) {
    g.fillStyle = color;
    g.strokeStyle = 'rgba(0,0,0,0.55)';
    drawMarker(g, axis, 7, 7, 4.5);
  }
  return c;
}

export function mount(host, d, ctx = {}) {
  const maxDeg = ctx.maxDeg ?? d.maxDeg;
  const axesPresent = AXES.filter((a) => d.points.some((p) => p.axis === a));
  const shown = new Set(axesPresent);
  const colorMode = h('select', { className: 'tsne-color' }, h('option', { value: 'angle' }, 'by angle'), h('option', { value: 'axis' }, 'by axis'));
  const connect = h('input', { type: 'checkbox' });
  const toggles = axesPresent.map((a, i) => {
    const box = h('input', { type: 'checkbox', checked: true, dataset: { axis: a } });
    box.addEventListener('change', () => {
      if (box.checked) shown.add(a);
      else shown.delete(a);
      draw();
    });
    return h('label', { className: 'check' }, box, markerIcon(a, AXIS_COLORS[i % 3]), `${a} axis`);
  });
  const canvas = h('canvas', { className: 'tsne-canvas', role: 'img', 'aria-label': `t-SNE of ${d.points.length} rotation samples` });
  const bar = new ColorBar('angle (deg)');
  bar.set(0, maxDeg);
  const readout = h('p', { className: 'caption readout', 'aria-live': 'polite' }, 'Hover a point for its rotation.');
  const kl = d.kl.length ? d.kl[d.kl.length - 1].kl : Number.NaN;
  const caption = h('p', { className: 'caption' },
    `${d.points.length} samples · ${Number.isFinite(d.iterations) ? `${d.iterations} iterations · ` : ''}` +
    `${Number.isFinite(kl) ? `final KL ${formatNumber(kl)} · ` : ''}perplexity ${formatNumber(d.tsne.perplexity)}`);
  const el = h('div', { className: 'diag-view diag-tsne', dataset: { points: String(d.points.length) } },
    h('div', { className: 'controls' }, h('span', {}, 'Colour'), colorMode, toggles,
      h('label', { className: 'check' }, connect, 'join angles')),
    h('div', { className: 'tsne-wrap' }, canvas, bar.el), readout, caption);
  host.append(el);
  colorMode.addEventListener('change', () => {
    bar.el.hidden = colorMode.value !== 'angle';
    draw();
  });
  connect.addEventListener('change', () => draw());

  // data → canvas: one scale for both axes (t-SNE distances are what matters)
  const xs = d.points.map((p) => p.x);
  const ys = d.points.map((p) => p.y);
  const bounds = { x0: Math.min(...xs), x1: Math.max(...xs), y0: Math.min(...ys), y1: Math.max(...ys) };
  let layout = null;
  function place(w, hgt) {
    const sx = (w - 2 * PAD) / (bounds.x1 - bounds.x0 || 1);
    const sy = (hgt - 2 * PAD) / (bounds.y1 - bounds.y0 || 1);
    const s = Math.min(sx, sy);
    const ox = (w - s * (bounds.x1 - bounds.x0)) / 2;
    const oy = (hgt - s * (bounds.y1 - bounds.y0)) / 2;
    layout = { w, h: hgt, at: (p) => [ox + (p.x - bounds.x0) * s, hgt - (oy + (p.y - bounds.y0) * s)] };
  }

  const fillOf = (p) => {
    if (colorMode.value === 'axis') return AXIS_COLORS[Math.max(0, AXES.indexOf(p.axis)) % 3];
    const [r, g, b] = colorAt(p.deg / (maxDeg || 1));
    return `rgb(${r},${g},${b})`;
  };

  let hovered = null;
  function draw() {
    const w = Math.max(200, Math.floor(canvas.clientWidth || 400));
    const dpr = Math.min(window.devicePixelRatio || 1, 2);
    if (canvas.width !== Math.round(w * dpr) || canvas.height !== Math.round(HEIGHT * dpr)) {
      canvas.width = Math.round(w * dpr);
      canvas.height = Math.round(HEIGHT * dpr);
    }
    place(w, HEIGHT);
    const g = canvas.getContext('2d');
    if (!g) return;
    g.setTransform(dpr, 0, 0, dpr, 0, 0);
    g.clearRect(0, 0, w, HEIGHT);
    g.fillStyle = '#fbfbfc';
    g.fillRect(0, 0, w, HEIGHT);
    const visible = d.points.filter((p) => shown.has(p.axis));
    el.dataset.visible = String(visible.length);
    if (connect.checked) {
      // one polyline per (axis, resampling), in angle order
      const runs = new Map();
      for (const p of visible) {
        const k = `${p.axis}/${p.resampling}`;
        if (!runs.has(k)) runs.set(k, []);
        runs.get(k).push(p);
      }
      g.lineWidth = 1;
      for (const [k, run] of runs) {
        run.sort((a, b) => a.deg - b.deg);
        g.strokeStyle = `${AXIS_COLORS[Math.max(0, AXES.indexOf(k[0])) % 3]}66`;
        g.beginPath();
        run.forEach((p, i) => {
          const [x, y] = layout.at(p);
          if (i === 0) g.moveTo(x, y);
          else g.lineTo(x, y);
        });
        g.stroke();
      }
    }
    g.lineWidth = 0.8;
    g.strokeStyle = 'rgba(0,0,0,0.5)';
    for (const p of visible) {
      const [x, y] = layout.at(p);
      g.fillStyle = fillOf(p);
      drawMarker(g, p.axis, x, y, p === hovered ? MARKER * 1.6 : MARKER);
    }
  }

  canvas.addEventListener('pointermove', (e) => {
    if (!layout) return;
    const r = canvas.getBoundingClientRect();
    const mx = e.clientX - r.left;
    const my = e.clientY - r.top;
    let best = null;
    let bestD = 10 * 10;
    for (const p of d.points) {
      if (!shown.has(p.axis)) continue;
      const [x, y] = layout.at(p);
      const dd = (x - mx) ** 2 + (y - my) ** 2;
      if (dd < bestD) {
        bestD = dd;
        best = p;
      }
    }
    if (best !== hovered) {
      hovered = best;
      readout.textContent = best ? `${best.axis} axis, ${formatNumber(best.deg)}° (resampling ${best.resampling})` : 'Hover a point for its rotation.';
      draw();
    }
  });
  canvas.addEventListener('pointerleave', () => {
    if (hovered) {
      hovered = null;
      draw();
    }
  });

  const resize = new ResizeObserver(() => draw());
  resize.observe(canvas);
  return {
    el,
    destroy() {
      resize.disconnect();
      el.remove();
    },
  };
}
