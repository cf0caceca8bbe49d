// Tolerant readers of the server's job, metric and artifact documents. The server may grow or
// rename optional fields; these functions accept the shapes listed next to each and never
// throw on a missing optional field.

import { toDate } from './format.js';

/** Job states after which nothing more happens until a resume. */
export const TERMINAL_STATES = new Set(['succeeded', 'failed', 'cancelled', 'canceled', 'interrupted']);
/** States in which a job can be resumed from its last checkpoint. */
export const RESUMABLE_STATES = new Set(['interrupted', 'cancelled', 'canceled', 'failed']);
/** Filter choices on the job list (the server may report others; they show as they are). */
export const KNOWN_STATES = ['queued', 'running', 'succeeded', 'failed', 'cancelled', 'interrupted'];

export const isTerminal = (state) => TERMINAL_STATES.has(String(state || '').toLowerCase());

function num(v) {
  const n = typeof v === 'string' && v.trim() !== '' ? Number(v) : v;
  return typeof n === 'number' && Number.isFinite(n) ? n : null;
}

/**
 * A job as the dashboard uses it. Accepts `progress` as a fraction or as an object
 * {fraction|value, message, eta_s}, times as ISO strings or unix seconds, and `id` as a number
 * or string.
 */
export function normalizeJob(raw) {
  const j = raw && typeof raw === 'object' ? raw : {};
  let fraction = null;
  let message = typeof j.message === 'string' ? j.message : '';
  let eta = num(j.eta_s ?? j.eta_seconds ?? j.eta);
  const p = j.progress;
  if (p && typeof p === 'object') {
    fraction = num(p.fraction ?? p.value ?? p.progress);
    if (typeof p.message === 'string') message = p.message;
    eta = eta ?? num(p.eta_s ?? p.eta);
  } else {
    fraction = num(p);
  }
  if (fraction === null) fraction = num(j.fraction);
  if (fraction !== null) fraction = Math.min(1, Math.max(0, fraction));
  const state = String(j.state ?? j.status ?? 'unknown').toLowerCase();
  return {
    id: j.id === undefined || j.id === null ? '' : String(j.id),
    kind: String(j.kind ?? j.spec?.kind ?? ''),
    name: String(j.name ?? j.spec?.name ?? ''),
    state,
    fraction: state === 'succeeded' ? 1 : fraction,
    message,
    eta,
    created: toDate(j.created_at ?? j.created ?? j.submitted_at),
    started: toDate(j.started_at ?? j.started),
    finished: toDate(j.finished_at ?? j.ended_at ?? j.finished),
    error: typeof j.error === 'string' ? j.error : j.error?.detail ?? j.error?.message ?? '',
    cancelRequested: j.cancel_requested === true,
    config: j.config ?? j.spec?.config ?? null,
    raw: j,
  };
}

/** Jobs from `GET /api/jobs`: an array, or {jobs|items: [...], total}. */
export function normalizeJobList(doc) {
  const list = Array.isArray(doc) ? doc : doc?.jobs ?? doc?.items ?? doc?.data ?? [];
  const jobs = (Array.isArray(list) ? list : []).map(normalizeJob);
  const total = num(doc?.total) ?? jobs.length;
  return { jobs, total };
}

/**
 * Seconds left: the server's figure when it gives one, else extrapolated from the time since
 * the start and the fraction done. null when unknown.
 */
export function estimateEta(job, now = Date.now()) {
  if (isTerminal(job.state)) return null;
  if (job.eta !== null && job.eta !== undefined) return job.eta;
  if (!job.started || !(job.fraction > 0.01) || job.fraction >= 1) return null;
  const elapsed = (now - job.started.getTime()) / 1000;
  if (!(elapsed > 0)) return null;
  return (elapsed / job.fraction) * (1 - job.fraction);
}

/**
 * Metric points from `GET /api/jobs/{id}/metrics`. Accepts {metrics: [{step,name,value}]},
 * a bare array of such points, {series: {name: [{step,value}] | [[step,value]]}}, or
 * {name: [...]} maps of the same.
 * @returns {{step:number, name:string, value:number}[]}
 */
export function normalizeMetrics(doc) {
  const out = [];
  const push = (name, step, value) => {
    const s = num(step);
    const v = typeof value === 'number' ? value : num(value);
    if (typeof name === 'string' && s !== null && v !== null) out.push({ name, step: s, value: v });
  };
  const fromPoints = (arr, name) => {
    for (const p of arr) {
      if (Array.isArray(p)) push(name, p[0], p[1]);
      else if (p && typeof p === 'object') push(p.name ?? name, p.step ?? p.x, p.value ?? p.y);
    }
  };
  if (Array.isArray(doc)) fromPoints(doc, undefined);
  else if (doc && typeof doc === 'object') {
    if (Array.isArray(doc.metrics)) fromPoints(doc.metrics, undefined);
    else {
      const map = doc.series && typeof doc.series === 'object' ? doc.series : doc.metrics && typeof doc.metrics === 'object' ? doc.metrics : doc;
      for (const [name, arr] of Object.entries(map)) if (Array.isArray(arr)) fromPoints(arr, name);
    }
  }
  return out;
}

/** Metric points from the `format=csv` body (`step,name,value,wall_time`). */
export function parseMetricsCsv(text) {
  const lines = text.split(/\r?\n/).filter((l) => l.trim() !== '');
  if (lines.length === 0) return [];
  const head = lines[0].split(',').map((h) => h.trim());
  const idx = (k) => head.indexOf(k);
  const [is, iname, iv] = [idx('step'), idx('name'), idx('value')];
  if (is < 0 || iname < 0 || iv < 0) return [];
  const out = [];
  for (const line of lines.slice(1)) {
    const c = line.split(',');
    const step = Number(c[is]);
    const value = Number(c[iv]);
    if (Number.isFinite(step) && Number.isFinite(value)) out.push({ step, name: c[iname], value });
  }
  return out;
}

/** Artifacts from `GET /api/jobs/{id}/artifacts`: an array or {artifacts|files: [...]};
 * entries {path, size} or plain path strings. */
export function normalizeArtifacts(doc) {
  const list = Array.isArray(doc) ? doc : doc?.artifacts ?? doc?.files ?? doc?.items ?? [];
  return (Array.isArray(list) ? list : [])
    .map((a) => (typeof a === 'string' ? { path: a, size: null } : { path: String(a?.path ?? a?.name ?? ''), size: num(a?.size ?? a?.bytes) }))
    .filter((a) => a.path !== '');
}

/** Snapshot descriptors ({sid, kind, name, step}) from an event or a snapshot listing. */
export function normalizeSnapshot(s) {
  if (!s || typeof s !== 'object') return null;
  const sid = s.sid ?? s.id;
  if (sid === undefined || sid === null) return null;
  return { sid: String(sid), kind: String(s.kind ?? ''), name: String(s.name ?? ''), step: num(s.step) ?? 0 };
}

export function normalizeSnapshotList(doc) {
  const list = Array.isArray(doc) ? doc : doc?.snapshots ?? doc?.items ?? [];
  return (Array.isArray(list) ? list : []).map(normalizeSnapshot).filter(Boolean);
}

/** Presets from `GET /api/presets`: an array (or {presets: [...]}) of {name, spec} or
 * {name, kind, config} (a spec with a name). */
export function normalizePresets(doc) {
  const list = Array.isArray(doc) ? doc : doc?.presets ?? [];
  const out = [];
  for (const p of Array.isArray(list) ? list : []) {
    if (!p || typeof p !== 'object') continue;
    const spec = p.spec && typeof p.spec === 'object' ? p.spec : p;
    if (typeof spec.kind !== 'string') continue;
    const label = String(p.name ?? p.file ?? p.path ?? spec.name ?? spec.kind).replace(/^.*\//, '').replace(/\.json$/, '');
    out.push({ label, title: typeof spec.name === 'string' ? spec.name : '', spec: { kind: spec.kind, name: spec.name, config: spec.config ?? {} } });
  }
  return out;
}
