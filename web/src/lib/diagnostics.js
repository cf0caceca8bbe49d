// DOM-free side of the representation diagnostics (engine/diagnostics/rotation_diagnostics.h,
// rotation_tsne.cpp): which artifacts hold them, tolerant readers of their JSON documents, the
// blue-to-red colour map, shared value ranges for side-by-side views, the numbers of the
// report's compare table, and the pairing of two jobs' diagnostics.
//
// Documents carry "diagnostic", "object", "embedder" and "settings"; arrays are plain numbers
// with null where a value is undefined (read here as NaN). Angles are degrees, except the
// calibration's angle_rad.

/** The diagnostics in display order: id (the document's "diagnostic"), artifact prefix, title. */
export const DIAGNOSTICS = [
  { id: 'rotation_sweep', prefix: 'sweep', title: 'Rotation sweep' },
  { id: 'axis_delta_cosine', prefix: 'axis_cosine', title: 'Axis-delta cosine' },
  { id: 'rotation_tsne', prefix: 'tsne', title: 'Rotation t-SNE' },
  { id: 'symmetry_stress', prefix: 'symmetry', title: 'Symmetry stress' },
  { id: 'calibration', prefix: 'calibration', title: 'Calibration' },
];

const BY_PREFIX = new Map(DIAGNOSTICS.map((d) => [d.prefix, d]));
const BY_ID = new Map(DIAGNOSTICS.map((d) => [d.id, d]));
const ARTIFACT_RE = /^(sweep|axis_cosine|tsne|symmetry|calibration)_(.+)\.json$/;

export const diagnosticInfo = (id) => BY_ID.get(id) ?? { id, prefix: id, title: id };

/** Axis pairs of the sweeps and the cross-axis cosines, as the engine orders them. */
export const AXIS_PAIRS = ['X-Y', 'Y-Z', 'Z-X'];
export const AXES = ['X', 'Y', 'Z'];

/** "X-Y" as shown: "X–Y". */
export const pairLabel = (key) => String(key).replace('-', '–');

/**
 * The diagnostic JSON artifacts among a job's artifacts (normalizeArtifacts entries), in
 * display order (diagnostic, then object). Files under a folder (snapshots/) are not theirs.
 * @returns {{path: string, size: number|null, diagnostic: string, prefix: string, object: string}[]}
 */
export function diagnosticArtifacts(list) {
  const out = [];
  for (const a of Array.isArray(list) ? list : []) {
    const path = typeof a === 'string' ? a : a?.path;
    if (typeof path !== 'string' || path.includes('/')) continue;
    const m = path.match(ARTIFACT_RE);
    if (!m) continue;
    const d = BY_PREFIX.get(m[1]);
    out.push({ path, size: typeof a === 'object' && Number.isFinite(a?.size) ? a.size : null, diagnostic: d.id, prefix: d.prefix, object: m[2] });
  }
  const order = (id) => DIAGNOSTICS.findIndex((d) => d.id === id);
  out.sort((x, y) => order(x.diagnostic) - order(y.diagnostic) || x.object.localeCompare(y.object));
  return out;
}

// ---- readers -------------------------------------------------------------------------------

const num = (v) => (typeof v === 'number' && Number.isFinite(v) ? v : Number.NaN);
const numbers = (a) => (Array.isArray(a) ? a.map(num) : []);
const matrix = (m) => (Array.isArray(m) ? m.map(numbers) : []);
const str = (v, d = '') => (typeof v === 'string' ? v : d);
const obj = (v) => (v && typeof v === 'object' && !Array.isArray(v) ? v : {});
const axisName = (v) => (typeof v === 'string' ? v.toUpperCase() : typeof v === 'number' ? AXES[v] ?? String(v) : '');

/** The embedder's short description: its label, else its type (and preset). */
export function embedderLabel(embedder) {
  const e = obj(embedder);
  if (typeof e.label === 'string' && e.label) return e.label;
  const t = str(e.type, 'embedder');
  return e.preset ? `${t} ${e.preset}` : t;
}

function common(doc, id) {
  return { diagnostic: id, object: str(doc.object), embedder: obj(doc.embedder), label: embedderLabel(doc.embedder), settings: obj(doc.settings) };
}

/** A rotation sweep: angles and, per axis pair, mean/std grids indexed [y][x]. */
export function readSweep(doc) {
  const angles = numbers(doc.angles_deg);
  const surfaces = [];
  for (const s of Array.isArray(doc.surfaces) ? doc.surfaces : []) {
    const axes = Array.isArray(s?.axes) ? s.axes.map(axisName) : [axisName(s?.x_axis), axisName(s?.y_axis)];
    const mean = matrix(s?.mean);
    if (axes.length !== 2 || mean.length === 0) continue;
    const std = matrix(s?.std);
    surfaces.push({ key: `${axes[0]}-${axes[1]}`, xAxis: axes[0], yAxis: axes[1], composition: str(s.composition), mean, std });
  }
  if (angles.length < 2 || surfaces.length === 0) return null;
  return { ...common(doc, 'rotation_sweep'), angles, surfaces, resamplings: num(doc.resamplings), value: str(doc.value, '|z(R) - z(I)|') };
}

const meanStd = (e) => ({ mean: numbers(e?.mean), std: numbers(e?.std) });

/** Axis-delta cosines: cross-axis at each angle, same-axis adjacent angles, displacement norms. */
export function readAxisCosine(doc) {
  const angles = numbers(doc.angles_deg);
  const cross = (Array.isArray(doc.cross_axis) ? doc.cross_axis : []).map((c) => {
    const axes = Array.isArray(c?.axes) ? c.axes.map(axisName) : ['?', '?'];
    return { key: `${axes[0]}-${axes[1]}`, ...meanStd(c) };
  });
  const same = (Array.isArray(doc.same_axis) ? doc.same_axis : []).map((c) => ({
    axis: axisName(c?.axis), angles: numbers(c?.angles_deg), from: numbers(c?.from_deg), ...meanStd(c),
  }));
  const norm = (Array.isArray(doc.displacement_norm) ? doc.displacement_norm : []).map((c) => ({ axis: axisName(c?.axis), ...meanStd(c) }));
  if (angles.length === 0 || cross.length === 0) return null;
  return { ...common(doc, 'axis_delta_cosine'), angles, cross, same, norm, resamplings: num(doc.resamplings) };
}

/** t-SNE points {x, y, axis, deg, resampling} and the KL trace. */
export function readTsne(doc) {
  const points = [];
  for (const p of Array.isArray(doc.points) ? doc.points : []) {
    const x = num(p?.x);
    const y = num(p?.y);
    if (!Number.isFinite(x) || !Number.isFinite(y)) continue;
    points.push({ x, y, axis: axisName(p.axis), deg: num(p.deg), resampling: Number.isFinite(p?.resampling) ? p.resampling : 0 });
  }
  if (points.length === 0) return null;
  const settings = obj(doc.settings);
  const degs = points.map((p) => p.deg).filter(Number.isFinite);
  const maxDeg = Number.isFinite(settings.max_degrees) ? settings.max_degrees : degs.length ? Math.max(...degs) : 180;
  const kl = (Array.isArray(doc.kl) ? doc.kl : []).map((k) => ({ iteration: num(k?.iteration), kl: num(k?.kl) })).filter((k) => Number.isFinite(k.kl));
  return { ...common(doc, 'rotation_tsne'), points, maxDeg, kl, tsne: obj(doc.tsne), iterations: num(doc.iterations_done), seconds: num(doc.seconds) };
}

function readPair(p) {
  if (!p || typeof p !== 'object') return null;
  return {
    axis1: axisName(p.axis1), deg1: num(p.deg1), axis2: axisName(p.axis2), deg2: num(p.deg2),
    cosine: num(p.cosine), geodesic: num(p.geodesic_deg), distance1: num(p.distance1), distance2: num(p.distance2),
    image: typeof p.image === 'string' ? p.image : '',
  };
}

/** "X 110° vs Z 135°" */
export const pairName = (p) => (p ? `${p.axis1} ${fmtDeg(p.deg1)} vs ${p.axis2} ${fmtDeg(p.deg2)}` : '');
const fmtDeg = (d) => `${Number.isFinite(d) ? Number(d.toFixed(1)) : '?'}°`;
const samePair = (a, b) => a && b && a.axis1 === b.axis1 && a.axis2 === b.axis2 && a.deg1 === b.deg1 && a.deg2 === b.deg2;

/** Symmetry stress: pairs above the threshold (best first), the best pair, the renders. */
export function readSymmetry(doc) {
  const pairs = (Array.isArray(doc.pairs) ? doc.pairs : []).map(readPair).filter(Boolean);
  const best = readPair(doc.best);
  const renders = (Array.isArray(doc.renders) ? doc.renders : []).map(readPair).filter((r) => r && r.image);
  // a pair's render, found by its axes and angles
  for (const p of [...pairs, best]) {
    if (!p || p.image) continue;
    const r = renders.find((x) => samePair(x, p));
    if (r) p.image = r.image;
  }
  if (!best && pairs.length === 0) return null;
  return {
    ...common(doc, 'symmetry_stress'), pairs, best, renders, threshold: num(doc.threshold ?? doc.settings?.threshold),
    above: Number.isFinite(doc.pairs_above_threshold) ? doc.pairs_above_threshold : pairs.length, angles: numbers(doc.angles_deg),
  };
}

/** Calibration: the pairs (angle in rad, latent distance), the fit, correlations, the bins. */
export function readCalibration(doc) {
  const angle = numbers(doc.angle_rad);
  const distance = numbers(doc.distance);
  const n = Math.min(angle.length, distance.length);
  const fit = obj(doc.fit);
  const b = obj(doc.binned);
  return n === 0 ? null : {
    ...common(doc, 'calibration'), angle: angle.slice(0, n), distance: distance.slice(0, n),
    fit: { slope: num(fit.slope), intercept: num(fit.intercept), r2: num(fit.r2) },
    pearson: num(doc.pearson), spearman: num(doc.spearman),
    binned: { centre: numbers(b.centre), mean: numbers(b.mean), std: numbers(b.std), count: numbers(b.count) },
    xLabel: str(doc.x, 'geodesic angle (rad)'), yLabel: str(doc.y, 'latent distance |z1 - z2|'),
  };
}

const READERS = { rotation_sweep: readSweep, axis_delta_cosine: readAxisCosine, rotation_tsne: readTsne, symmetry_stress: readSymmetry, calibration: readCalibration };

/** Any diagnostic document, by its "diagnostic" field (or `hint`, the artifact's kind); null
 * when it is not one or holds nothing to show. */
export function readDiagnostic(doc, hint = '') {
  if (!doc || typeof doc !== 'object' || Array.isArray(doc)) return null;
  const id = typeof doc.diagnostic === 'string' && READERS[doc.diagnostic] ? doc.diagnostic : hint;
  const read = READERS[id];
  return read ? read(doc) : null;
}

// ---- colours and ranges --------------------------------------------------------------------

/** Blue (low) → sky → sand → orange → red (high); every stop far from the light backgrounds. */
export const COLORMAP_STOPS = [
  [0, [38, 57, 178]],
  [0.3, [66, 152, 226]],
  [0.55, [236, 214, 104]],
  [0.8, [238, 121, 52]],
  [1, [178, 24, 36]],
];

/** The colour map at t in [0, 1] (clamped; NaN: grey) as [r, g, b] bytes. */
export function colorAt(t) {
  if (!Number.isFinite(t)) return [150, 150, 150];
  const x = Math.min(1, Math.max(0, t));
  for (let i = 1; i < COLORMAP_STOPS.length; i++) {
    const [t1, c1] = COLORMAP_STOPS[i];
    if (x <= t1) {
      const [t0, c0] = COLORMAP_STOPS[i - 1];
      const f = (x - t0) / (t1 - t0);
      return [0, 1, 2].map((k) => Math.round(c0[k] + f * (c1[k] - c0[k])));
    }
  }
  return COLORMAP_STOPS[COLORMAP_STOPS.length - 1][1].slice();
}

/** The colour map as a CSS gradient towards `direction` (low at the start). */
export function colormapGradient(direction = 'to top') {
  const stops = COLORMAP_STOPS.map(([t, c]) => `rgb(${c.join(',')}) ${Math.round(t * 100)}%`);
  return `linear-gradient(${direction}, ${stops.join(', ')})`;
}

/** Three well-separated colours for the axes / axis pairs X, Y, Z (X–Y, Y–Z, Z–X). */
export const AXIS_COLORS = ['#d9480f', '#2b8a3e', '#1f6feb'];

/** {lo, hi} of the finite values in any nesting of arrays (null when there is none). */
export function finiteRange(...values) {
  let lo = Infinity;
  let hi = -Infinity;
  const walk = (v) => {
    if (Array.isArray(v)) for (const x of v) walk(x);
    else if (typeof v === 'number' && Number.isFinite(v)) {
      if (v < lo) lo = v;
      if (v > hi) hi = v;
    }
  };
  walk(values);
  return lo <= hi ? { lo, hi } : null;
}

/** The value range of sweeps' mean surfaces (every axis pair of every sweep given): one colour
 * scale for surfaces that are compared. hi > lo always. */
export function sweepRange(sweeps) {
  const r = finiteRange(sweeps.filter(Boolean).map((s) => s.surfaces.map((f) => f.mean)));
  if (!r) return { lo: 0, hi: 1 };
  return r.hi > r.lo ? r : { lo: r.lo, hi: r.lo + (Math.abs(r.lo) || 1) };
}

/** Union of ranges ({lo, hi} or null), null when all are null. */
export function unionRange(...ranges) {
  const rs = ranges.flat().filter((r) => r && Number.isFinite(r.lo) && Number.isFinite(r.hi));
  if (rs.length === 0) return null;
  return { lo: Math.min(...rs.map((r) => r.lo)), hi: Math.max(...rs.map((r) => r.hi)) };
}

/** Round tick values covering [lo, hi] (about `count` of them), all inside the range. */
export function niceTicks(lo, hi, count = 5) {
  if (!Number.isFinite(lo) || !Number.isFinite(hi)) return [];
  if (hi <= lo) return [lo];
  const raw = (hi - lo) / Math.max(1, count - 1);
  const mag = 10 ** Math.floor(Math.log10(raw));
  // the first round step not much below the even one (a few more ticks rather than too few)
  const step = [1, 2, 2.5, 5, 10].map((m) => m * mag).find((s) => s >= raw * 0.7) ?? 10 * mag;
  const out = [];
  const eps = step * 1e-9;
  for (let v = Math.ceil((lo - eps) / step) * step; v <= hi + eps; v += step) out.push(Math.abs(v) < eps ? 0 : Number(v.toPrecision(12)));
  return out;
}

/** Degree ticks for an angle axis 0..max: multiples of 30 or 45 (or of the grid) that fit. */
export function degreeTicks(min, max) {
  const span = max - min;
  const step = [15, 30, 45, 60, 90, 120, 180].find((s) => span / s <= 6) ?? Math.ceil(span / 6);
  const out = [];
  for (let v = Math.ceil(min / step) * step; v <= max + 1e-9; v += step) out.push(v);
  return out;
}

/** mean ± std of a curve as [upper, lower] (null where the mean is undefined). */
export function meanStdBand(mean, std) {
  const up = [];
  const lo = [];
  for (let i = 0; i < mean.length; i++) {
    const m = mean[i];
    const s = Number.isFinite(std?.[i]) ? std[i] : 0;
    up.push(Number.isFinite(m) ? m + s : null);
    lo.push(Number.isFinite(m) ? m - s : null);
  }
  return [up, lo];
}

/** The y ranges of the axis-cosine charts (cross, same, norm), bands included. */
export function axisCosineRanges(d) {
  const spread = (list) => finiteRange(list.map((c) => meanStdBand(c.mean, c.std)));
  return { cross: spread(d.cross), same: spread(d.same), norm: spread(d.norm) };
}

/** The x (angle, rad) and y (distance) ranges of a calibration, bins' std included. */
export function calibrationRanges(d) {
  const y = finiteRange(d.distance, meanStdBand(d.binned.mean, d.binned.std));
  return { x: { lo: 0, hi: Math.PI }, y: { lo: 0, hi: y && y.hi > 0 ? y.hi : 1 } };
}

/**
 * What two views of one diagnostic share so they read on one scale (either side may be null):
 * sweeps one colour/height range, axis cosines and calibrations common axis ranges, t-SNEs one
 * angle colour scale. Passed as the views' ctx.
 */
export function sharedScales(diagnostic, a, b) {
  const both = [a, b].filter(Boolean);
  switch (diagnostic) {
    case 'rotation_sweep':
      return { range: sweepRange(both) };
    case 'axis_delta_cosine': {
      const rs = both.map(axisCosineRanges);
      return { ranges: { cross: unionRange(rs.map((r) => r.cross)), same: unionRange(rs.map((r) => r.same)), norm: unionRange(rs.map((r) => r.norm)) } };
    }
    case 'calibration': {
      const rs = both.map(calibrationRanges);
      return { ranges: { x: unionRange(rs.map((r) => r.x)), y: unionRange(rs.map((r) => r.y)) } };
    }
    case 'rotation_tsne':
      return { maxDeg: Math.max(...both.map((d) => d.maxDeg)) };
    default:
      return {};
  }
}

// ---- numbers for the compare table -----------------------------------------------------------

const meanOf = (xs) => {
  const f = xs.filter(Number.isFinite);
  return f.length ? f.reduce((a, b) => a + b, 0) / f.length : Number.NaN;
};
const maxOf = (xs) => {
  const f = xs.flat(Infinity).filter(Number.isFinite);
  return f.length ? Math.max(...f) : Number.NaN;
};

/**
 * The summary numbers of a read diagnostic, for the report's compare table:
 * [{key, label, value (number or string), hint}]. Keys are stable across jobs.
 */
export function diagnosticMetrics(d) {
  if (!d) return [];
  const rows = [];
  const add = (key, label, value, hint = '') => rows.push({ key, label, value, hint });
  switch (d.diagnostic) {
    case 'calibration':
      add('pearson', 'Pearson r', d.pearson, 'latent distance vs geodesic angle');
      add('spearman', 'Spearman ρ', d.spearman);
      add('r2', 'R² of the linear fit', d.fit.r2);
      add('slope', 'fit slope (per rad)', d.fit.slope, '1 when distance equals the angle');
      add('intercept', 'fit intercept', d.fit.intercept);
      add('pairs', 'pairs', d.angle.length);
      break;
    case 'rotation_sweep':
      for (const s of d.surfaces) {
        add(`${s.key}.max`, `${pairLabel(s.key)} max distance`, maxOf(s.mean));
        add(`${s.key}.mean`, `${pairLabel(s.key)} mean distance`, meanOf(s.mean.flat()));
      }
      add('grid', 'grid', `${d.angles.length}×${d.angles.length}, 0–${d.angles[d.angles.length - 1]}°`);
      break;
    case 'axis_delta_cosine':
      for (const c of d.cross) add(`cross.${c.key}`, `cross-axis cosine ${pairLabel(c.key)} (mean)`, meanOf(c.mean), 'low: axes separated');
      add('cross.all', 'cross-axis cosine (mean of pairs)', meanOf(d.cross.map((c) => meanOf(c.mean))));
      add('same.all', 'same-axis adjacent cosine (mean)', meanOf(d.same.map((c) => meanOf(c.mean))), 'near 1: smooth along an axis');
      break;
    case 'rotation_tsne':
      add('points', 'points', d.points.length);
      add('final_kl', 'final KL divergence', d.kl.length ? d.kl[d.kl.length - 1].kl : Number.NaN);
      add('iterations', 'iterations', d.iterations);
      break;
    case 'symmetry_stress':
      add('above', `pairs with cosine ≥ ${Number.isFinite(d.threshold) ? d.threshold : '?'}`, d.above);
      add('best.cosine', 'best cross-axis cosine', d.best ? d.best.cosine : Number.NaN, 'high: rotations about different axes look alike');
      add('best.pair', 'best pair', d.best ? pairName(d.best) : '');
      break;
    default:
      break;
  }
  return rows;
}

// ---- pairing two jobs ----------------------------------------------------------------------

export const diagnosticKey = (d) => `${d.diagnostic}:${d.object}`;

/**
 * Aligns two sides' diagnostics (arrays of items with `diagnostic` and `object`): one row per
 * (diagnostic, object) present on either side, in display order, with `a` and `b` (null where
 * that side lacks it). A later item with the same key replaces an earlier one on its side.
 */
export function pairDiagnostics(as, bs) {
  const rows = new Map();
  const put = (side, list) => {
    for (const d of list || []) {
      if (!d) continue;
      const key = diagnosticKey(d);
      if (!rows.has(key)) rows.set(key, { key, diagnostic: d.diagnostic, object: d.object, a: null, b: null });
      rows.get(key)[side] = d;
    }
  };
  put('a', as);
  put('b', bs);
  const order = (id) => {
    const i = DIAGNOSTICS.findIndex((d) => d.id === id);
    return i < 0 ? DIAGNOSTICS.length : i;
  };
  return [...rows.values()].sort((x, y) => order(x.diagnostic) - order(y.diagnostic) || x.object.localeCompare(y.object));
}

/** The compare table: for each paired row, each metric key of either side, values a and b
 * and their difference b - a where both are numbers. */
export function compareRows(pairs) {
  const out = [];
  for (const p of pairs) {
    const ma = diagnosticMetrics(p.a);
    const mb = diagnosticMetrics(p.b);
    const keys = [...new Set([...ma.map((m) => m.key), ...mb.map((m) => m.key)])];
    for (const key of keys) {
      const a = ma.find((m) => m.key === key);
      const b = mb.find((m) => m.key === key);
      const va = a ? a.value : null;
      const vb = b ? b.value : null;
      const delta = typeof va === 'number' && typeof vb === 'number' && Number.isFinite(va) && Number.isFinite(vb) ? vb - va : null;
      out.push({ row: p.key, diagnostic: p.diagnostic, object: p.object, key, label: (a ?? b).label, hint: (a ?? b).hint, a: va, b: vb, delta });
    }
  }
  return out;
}

/** Job ids from a report parameter: "3", "3,5" (several jobs in one column), blanks dropped. */
export function parseIdList(s) {
  return String(s ?? '').split(',').map((x) => x.trim()).filter(Boolean);
}
