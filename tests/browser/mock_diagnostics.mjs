// The mock server's diagnostics kinds (test fixture): the five diagnostics.* kinds with the
// real kinds' source and settings keys (a subset), computing the documents of
// engine/diagnostics/rotation_diagnostics.h for the analytic embedder z = scale * vec(R), whose
// latent distance is scale * 2√2 sin(θ/2) for a rotation by θ. The t-SNE layout is made up
// (three arms, radius by angle); the symmetry renders are the mock's fake frames.

const OBJECTS = ['peach', 'pear', 'rubiks_cube', 'tuna_can', 'medium_clamp', 'scissors', 'large_marker'];
const AXES = ['X', 'Y', 'Z'];
const PAIRS = [[0, 1], [1, 2], [2, 0]];

const source = (objects) => ({
  analytic: { type: 'boolean', default: true, description: 'the analytic embedder z = scale * vec(R) (the only source of the mock)' },
  analytic_scale: { type: 'number', exclusiveMinimum: 0, default: 1, description: 'scale of the analytic embedder' },
  label: { type: 'string', default: '', description: 'label of the embedder in the figures' },
  objects: { type: 'array', items: { type: 'string', enum: OBJECTS }, minItems: 1, default: objects, description: 'objects to diagnose' },
});
const grid = (step, extra = {}) => ({
  type: 'object', additionalProperties: false,
  properties: {
    max_degrees: { type: 'number', exclusiveMinimum: 0, maximum: 360, default: 180 },
    step_degrees: { type: 'number', exclusiveMinimum: 0, default: step },
    resamplings: { type: 'integer', minimum: 1, default: 1 },
    seed: { type: 'integer', minimum: 0, default: 7 },
    ...extra,
  },
});
const schema = (props) => ({ type: 'object', additionalProperties: false, properties: props });

export const DIAGNOSTIC_KINDS = [
  { kind: 'diagnostics.sweep', description: 'Rotation sweep surfaces (mock: analytic embedder)', schema: schema({ ...source(['peach']), sweep: grid(30) }) },
  { kind: 'diagnostics.axis_cosine', description: 'Axis-delta cosine (mock: analytic embedder)', schema: schema({ ...source(['peach']), axis_cosine: grid(30) }) },
  { kind: 'diagnostics.tsne', description: 't-SNE of rotation samples (mock: a made-up layout)', schema: schema({ ...source(['peach']), samples: grid(20) }) },
  {
    kind: 'diagnostics.symmetry', description: 'Symmetry stress (mock: analytic embedder)',
    schema: schema({
      ...source(['scissors']),
      symmetry: grid(30, { threshold: { type: 'number', minimum: -1, maximum: 1, default: 0.4 }, top_k: { type: 'integer', minimum: 1, default: 5 } }),
      render_pairs: { type: 'integer', minimum: 0, default: 2 },
    }),
  },
  {
    kind: 'diagnostics.calibration', description: 'Calibration of latent distance vs angle (mock: analytic embedder + noise)',
    schema: schema({
      ...source(['peach']),
      calibration: schema({ pairs: { type: 'integer', minimum: 2, default: 64 }, bins: { type: 'integer', minimum: 1, default: 8 }, seed: { type: 'integer', minimum: 0, default: 17 } }),
    }),
  },
].map((k) => ({ ...k, steps: 4, stepMs: 100, diagnostic: true }));

// ---- rotations -------------------------------------------------------------------------------

function rot(axis, deg) {
  const t = (deg * Math.PI) / 180;
  const c = Math.cos(t);
  const s = Math.sin(t);
  if (axis === 0) return [1, 0, 0, 0, c, -s, 0, s, c];
  if (axis === 1) return [c, 0, s, 0, 1, 0, -s, 0, c];
  return [c, -s, 0, s, c, 0, 0, 0, 1];
}

function mul(a, b) {
  const o = new Array(9).fill(0);
  for (let i = 0; i < 3; i++) for (let j = 0; j < 3; j++) for (let k = 0; k < 3; k++) o[3 * i + j] += a[3 * i + k] * b[3 * k + j];
  return o;
}

const I = [1, 0, 0, 0, 1, 0, 0, 0, 1];
const delta = (r, scale) => r.map((v, i) => scale * (v - I[i]));
const norm = (v) => Math.hypot(...v);
const cosine = (a, b) => {
  const n = norm(a) * norm(b);
  return n > 1e-12 ? a.reduce((s, x, i) => s + x * b[i], 0) / n : null;
};
const geodesicDeg = (r) => (Math.acos(Math.min(1, Math.max(-1, (r[0] + r[4] + r[8] - 1) / 2))) * 180) / Math.PI;

function anglesFrom(start, step, max) {
  const out = [];
  for (let a = start; a <= max + 1e-9; a += step) out.push(Number(a.toFixed(6)));
  return out;
}

/** A seeded xorshift32 in [0, 1): the mocks' deterministic noise (also used by mock_server). */
export function rng(seed) {
  let s = (seed >>> 0) || 1;
  return () => {
    s ^= s << 13;
    s ^= s >>> 17;
    s ^= s << 5;
    return (s >>> 0) / 4294967296;
  };
}

// ---- statistics ------------------------------------------------------------------------------

const mean = (xs) => xs.reduce((a, b) => a + b, 0) / xs.length;
function pearson(x, y) {
  const mx = mean(x);
  const my = mean(y);
  let sxy = 0;
  let sxx = 0;
  let syy = 0;
  for (let i = 0; i < x.length; i++) {
    sxy += (x[i] - mx) * (y[i] - my);
    sxx += (x[i] - mx) ** 2;
    syy += (y[i] - my) ** 2;
  }
  return sxy / Math.sqrt(sxx * syy);
}
const ranks = (x) => {
  const order = x.map((v, i) => [v, i]).sort((a, b) => a[0] - b[0]);
  const r = new Array(x.length);
  order.forEach(([, i], k) => {
    r[i] = k;
  });
  return r;
};
function linearFit(x, y) {
  const mx = mean(x);
  const my = mean(y);
  let sxy = 0;
  let sxx = 0;
  for (let i = 0; i < x.length; i++) {
    sxy += (x[i] - mx) * (y[i] - my);
    sxx += (x[i] - mx) ** 2;
  }
  const slope = sxy / sxx;
  const intercept = my - slope * mx;
  const ssr = y.reduce((s, v, i) => s + (v - (intercept + slope * x[i])) ** 2, 0);
  const sst = y.reduce((s, v) => s + (v - my) ** 2, 0);
  return { slope, intercept, r2: 1 - ssr / sst };
}

// ---- the documents ---------------------------------------------------------------------------

function embedder(config) {
  return { type: 'analytic', function: 'scale * vec(R)', scale: config.analytic_scale, label: config.label || 'analytic' };
}

function sweepDoc(object, config) {
  const s = config.sweep;
  const angles = anglesFrom(0, s.step_degrees, s.max_degrees);
  const surfaces = PAIRS.map(([a, b]) => {
    const m = angles.map((y) => angles.map((x) => norm(delta(mul(rot(a, x), rot(b, y)), config.analytic_scale))));
    return {
      axes: [AXES[a], AXES[b]], x_axis: AXES[a], y_axis: AXES[b], composition: `R = R_${AXES[a]}(x) * R_${AXES[b]}(y)`,
      layout: 'mean[row = y angle index][col = x angle index]', mean: m, std: m.map((row) => row.map(() => 0)),
    };
  });
  const summary = Object.fromEntries(surfaces.map((f) => [`${f.axes.join('')}_max`, Math.max(...f.mean.flat())]));
  return { doc: { diagnostic: 'rotation_sweep', object, embedder: embedder(config), settings: s, value: '|z(R) - z(I)|', resamplings: s.resamplings, angles_deg: angles, surfaces }, summary };
}

function axisCosineDoc(object, config) {
  const s = config.axis_cosine;
  const angles = anglesFrom(s.step_degrees, s.step_degrees, s.max_degrees);
  const d = AXES.map((_, a) => angles.map((t) => delta(rot(a, t), config.analytic_scale)));
  const zeros = (n) => new Array(n).fill(0);
  const cross = PAIRS.map(([a, b]) => ({ axes: [AXES[a], AXES[b]], mean: angles.map((_, k) => cosine(d[a][k], d[b][k])), std: zeros(angles.length) }));
  const same = AXES.map((axis, a) => ({
    axis, from_deg: angles.slice(0, -1), angles_deg: angles.slice(1),
    mean: angles.slice(1).map((_, k) => cosine(d[a][k], d[a][k + 1])), std: zeros(angles.length - 1),
  }));
  const displacement = AXES.map((axis, a) => ({ axis, mean: d[a].map(norm), std: zeros(angles.length) }));
  return {
    doc: { diagnostic: 'axis_delta_cosine', object, embedder: embedder(config), settings: s, resamplings: s.resamplings, angles_deg: angles, displacement: 'd_a(theta) = z(R_a(theta)) - z(I)', cross_axis: cross, same_axis: same, displacement_norm: displacement },
    summary: { mean_cross_axis_cosine: mean(cross.map((c) => mean(c.mean))) },
  };
}

function tsneDoc(object, config) {
  const s = config.samples;
  const r = rng(s.seed + 3);
  const angles = anglesFrom(0, s.step_degrees, s.max_degrees);
  const points = [];
  for (let res = 0; res < s.resamplings; res++) {
    AXES.forEach((axis, a) => {
      for (const deg of angles) {
        const phi = (a * 2 * Math.PI) / 3 + 0.6 * (deg / s.max_degrees);
        const rad = 4 + 60 * (deg / s.max_degrees);
        points.push({ x: rad * Math.cos(phi) + 3 * (r() - 0.5), y: rad * Math.sin(phi) + 3 * (r() - 0.5), axis, deg, resampling: res });
      }
    });
  }
  const kl = [50, 100, 150, 200].map((iteration, i) => ({ iteration, kl: 3 / (i + 1) }));
  return {
    doc: { diagnostic: 'rotation_tsne', object, embedder: embedder(config), settings: s, tsne: { perplexity: 5, iterations: 200 }, points, kl, learning_rate: 200, iterations_done: 200, seconds: 0.01 },
    summary: { points: points.length, final_kl: kl[kl.length - 1].kl },
  };
}

function symmetryDoc(object, config, render) {
  const s = config.symmetry;
  const angles = anglesFrom(s.step_degrees, s.step_degrees, s.max_degrees);
  const d = AXES.map((_, a) => angles.map((t) => delta(rot(a, t), config.analytic_scale)));
  const all = [];
  for (const [a, b] of PAIRS) {
    angles.forEach((x, i) => angles.forEach((y, j) => {
      const c = cosine(d[a][i], d[b][j]);
      if (c === null) return;
      all.push({ axis1: AXES[a], deg1: x, axis2: AXES[b], deg2: y, cosine: c, geodesic_deg: geodesicDeg(mul(rot(a, x), rot(b, -y))), distance1: norm(d[a][i]), distance2: norm(d[b][j]) });
    }));
  }
  all.sort((p, q) => q.cosine - p.cosine);
  const above = all.filter((p) => p.cosine >= s.threshold);
  const pairs = above.slice(0, s.top_k);
  const shown = pairs.slice(0, config.render_pairs);
  if (shown.length === 0 && config.render_pairs > 0 && all.length) shown.push(all[0]);
  const images = [];
  const renders = shown.map((p, k) => {
    const image = `symmetry_${object}_pair${k}.png`;
    images.push([image, render(k)]);
    return { ...p, image };
  });
  return {
    doc: { diagnostic: 'symmetry_stress', object, embedder: embedder(config), settings: s, angles_deg: angles, threshold: s.threshold, pairs, pairs_above_threshold: above.length, best: all[0] ?? null, renders },
    images,
    summary: { pairs_above_threshold: above.length, best: all[0] ?? null },
  };
}

function calibrationDoc(object, config) {
  const s = config.calibration;
  const r = rng(s.seed + object.length);
  const angle = [];
  const distance = [];
  for (let i = 0; i < s.pairs; i++) {
    const t = Math.PI * r();
    angle.push(t);
    distance.push(config.analytic_scale * 2 * Math.SQRT2 * Math.sin(t / 2) * (1 + 0.06 * (r() - 0.5)));
  }
  const fit = linearFit(angle, distance);
  const centre = [];
  const bm = [];
  const bs = [];
  const count = [];
  for (let b = 0; b < s.bins; b++) {
    const lo = (Math.PI * b) / s.bins;
    const hi = (Math.PI * (b + 1)) / s.bins;
    const ys = distance.filter((_, i) => angle[i] >= lo && angle[i] < hi);
    centre.push((lo + hi) / 2);
    count.push(ys.length);
    const m = ys.length ? mean(ys) : null;
    bm.push(m);
    bs.push(ys.length > 1 ? Math.sqrt(ys.reduce((a, y) => a + (y - m) ** 2, 0) / (ys.length - 1)) : ys.length ? 0 : null);
  }
  const p = pearson(angle, distance);
  const sp = pearson(ranks(angle), ranks(distance));
  return {
    doc: {
      diagnostic: 'calibration', object, embedder: embedder(config), settings: s, x: 'geodesic angle (rad)', y: 'latent distance |z1 - z2|',
      angle_rad: angle, distance, fit, pearson: p, spearman: sp, binned: { centre, mean: bm, std: bs, count },
    },
    summary: { r2: fit.r2, slope: fit.slope, pearson: p, spearman: sp },
  };
}

const MAKERS = {
  'diagnostics.sweep': ['sweep', sweepDoc],
  'diagnostics.axis_cosine': ['axis_cosine', axisCosineDoc],
  'diagnostics.tsne': ['tsne', tsneDoc],
  'diagnostics.symmetry': ['symmetry', symmetryDoc],
  'diagnostics.calibration': ['calibration', calibrationDoc],
};

/**
 * The artifacts ([path, Buffer]) and summary of a finished mock diagnostics job.
 * @param {(k: number) => Buffer} render a PNG for the k-th symmetry render
 */
export function runDiagnostic(kind, config, render) {
  const [prefix, make] = MAKERS[kind];
  const artifacts = [];
  const objects = {};
  for (const object of config.objects) {
    const r = make(object, config, render);
    for (const img of r.images ?? []) artifacts.push(img);
    artifacts.push([`${prefix}_${object}.json`, Buffer.from(JSON.stringify(r.doc, null, 1))]);
    objects[object] = r.summary;
  }
  const paths = artifacts.map(([p]) => p);
  return { artifacts, summary: { status: 'succeeded', embedder: embedder(config), objects, artifacts: paths } };
}
