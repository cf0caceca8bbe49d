// Metric series kept sorted by step, with points deduplicated by step (the history fetched over
// REST and the events replayed by the stream may overlap), and debiased EMA smoothing.

export class Series {
  constructor() {
    /** @type {number[]} */ this.steps = [];
    /** @type {number[]} */ this.values = [];
  }

  get length() {
    return this.steps.length;
  }

  /** Insert or replace the value at `step`. Appends in O(1) for increasing steps. */
  add(step, value) {
    const s = this.steps;
    const n = s.length;
    if (n === 0 || step > s[n - 1]) {
      s.push(step);
      this.values.push(value);
      return;
    }
    let lo = 0;
    let hi = n;
    while (lo < hi) {
      const mid = (lo + hi) >> 1;
      if (s[mid] < step) lo = mid + 1;
      else hi = mid;
    }
    if (s[lo] === step) {
      this.values[lo] = value;
    } else {
      s.splice(lo, 0, step);
      this.values.splice(lo, 0, value);
    }
  }
}

/** Series by metric name. */
export class SeriesSet {
  constructor() {
    /** @type {Map<string, Series>} */ this.byName = new Map();
  }

  add(name, step, value) {
    let s = this.byName.get(name);
    if (!s) {
      s = new Series();
      this.byName.set(name, s);
    }
    s.add(step, value);
  }

  get(name) {
    return this.byName.get(name);
  }

  names() {
    return [...this.byName.keys()].sort();
  }
}

/**
 * Exponential moving average with the start-up bias removed (as TensorBoard does):
 * m_t = w m_{t-1} + (1 - w) x_t, shown as m_t / (1 - w^t). Non-finite values pass through and do
 * not disturb the average. weight 0 returns the values unchanged.
 */
export function ema(values, weight) {
  if (!(weight > 0)) return values.slice();
  const w = Math.min(weight, 0.999);
  const out = new Array(values.length);
  let m = 0;
  let k = 0;
  for (let i = 0; i < values.length; i++) {
    const v = values[i];
    if (!Number.isFinite(v)) {
      out[i] = v;
      continue;
    }
    k++;
    m = w * m + (1 - w) * v;
    out[i] = m / (1 - Math.pow(w, k));
  }
  return out;
}

/**
 * Charts that draw related metrics together, besides the one chart per metric: a vision
 * policy's `latent_distance` (|z_cur - z_goal|) with the true `geodesic_distance` (d_R, rad) of
 * the same run, wherever both are logged. Names that differ only there pair up too
 * (`eval/latent_distance_peach` with `eval/geodesic_distance_peach`).
 * @param {string[]} names the job's metric names
 * @returns {{key: string, title: string, members: {name: string, scale: string, axis: string}[]}[]}
 *   by the latent metric's name; `scale`: the member's y scale (one axis each)
 */
export function metricGroups(names) {
  const have = new Set(names);
  const out = [];
  for (const name of [...have].sort()) {
    if (!name.includes(LATENT)) continue;
    const partner = name.replace(LATENT, GEODESIC);
    if (!have.has(partner)) continue;
    out.push({
      key: `${name}+${partner}`,
      title: `${name} vs ${partner}`,
      members: [
        { name, scale: 'latent', axis: name },
        { name: partner, scale: 'geodesic', axis: `${partner} (rad)` },
      ],
    });
  }
  return out;
}

const LATENT = 'latent_distance';
const GEODESIC = 'geodesic_distance';
