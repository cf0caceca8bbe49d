// Readers of the server's job, metric, artifact, snapshot and preset documents, in the shapes
// api/openapi.yaml gives them (tests/browser/contract.test.mjs keeps the two in step). They
// never throw on a missing optional field or a malformed value.

import { apiPath } from '../api.js';
import { toDate } from './format.js';

/** Job states after which nothing more happens until a resume. */
export const TERMINAL_STATES = new Set(['succeeded', 'failed', 'cancelled', 'interrupted']);
/** States in which a job can be resumed from its last checkpoint. */
export const RESUMABLE_STATES = new Set(['interrupted', 'cancelled', 'failed']);
/** Filter choices on the job list (the server may report others; they show as they are). */
export const KNOWN_STATES = ['queued', 'running', 'succeeded', 'failed', 'cancelled', 'interrupted'];

export const isTerminal = (state) => TERMINAL_STATES.has(state);

const num = (v) => (typeof v === 'number' && Number.isFinite(v) ? v : null);

/**
 * A job as the dashboard uses it, from a Job document (`GET /api/jobs/{id}`, the items of
 * `GET /api/jobs`): `progress` {fraction, message, eta_s}, times in seconds since the epoch,
 * the config in `spec.config`.
 */
export function normalizeJob(raw) {
  const j = raw && typeof raw === 'object' ? raw : {};
  const p = j.progress && typeof j.progress === 'object' ? j.progress : {};
  let fraction = num(p.fraction);
  if (fraction !== null) fraction = Math.min(1, Math.max(0, fraction));
  const state = typeof j.state === 'string' ? j.state : 'unknown';
  return {
    id: j.id === undefined || j.id === null ? '' : String(j.id),
    kind: typeof j.kind === 'string' ? j.kind : '',
    name: typeof j.name === 'string' ? j.name : '',
    state,
    fraction: state === 'succeeded' ? 1 : fraction,
    message: typeof p.message === 'string' ? p.message : '',
    eta: num(p.eta_s),
    created: toDate(j.created_at),
    started: toDate(j.started_at),
    finished: toDate(j.finished_at),
    error: typeof j.error === 'string' ? j.error : '',
    cancelRequested: j.cancel_requested === true,
    config: j.spec?.config ?? null,
    raw: j,
  };
}

/** Jobs and their total from `GET /api/jobs` ({jobs: [...], total}). */
export function normalizeJobList(doc) {
  const jobs = (Array.isArray(doc?.jobs) ? doc.jobs : []).map(normalizeJob);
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

/** One metric point ({step, name, value}, as in a metric row or a `metric` event), or null. */
export function metricPoint(m) {
  const step = num(m?.step);
  const value = num(m?.value);
  return typeof m?.name === 'string' && step !== null && value !== null ? { name: m.name, step, value } : null;
}

/**
 * Metric points from a page of `GET /api/jobs/{id}/metrics` ({metrics: [{id, step, name,
 * value, wall_time}], next_after_id}).
 * @returns {{step:number, name:string, value:number}[]}
 */
export function normalizeMetrics(doc) {
  return (Array.isArray(doc?.metrics) ? doc.metrics : []).map(metricPoint).filter(Boolean);
}

const METRIC_PAGES_MAX = 50; // x the server's page (10,000 rows by default)

/**
 * Every metric point of a job, following the server's `next_after_id` paging cursor. `lastId`
 * is the largest row id (metric rows are events; null when there are none): the event stream
 * can start after it instead of replaying every metric. `read(path)` fetches one page (api.js get).
 */
export async function fetchMetrics(id, read) {
  const points = [];
  let lastId = null;
  let after = null;
  for (let page = 0; page < METRIC_PAGES_MAX; page++) {
    const doc = await read(apiPath('getMetrics', { id }, { after_id: after }));
    points.push(...normalizeMetrics(doc));
    for (const row of Array.isArray(doc?.metrics) ? doc.metrics : []) {
      if (Number.isSafeInteger(row?.id) && (lastId === null || row.id > lastId)) lastId = row.id;
    }
    after = doc?.next_after_id ?? null;
    if (after === null) break;
  }
  return { points, lastId };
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

/** Artifacts ({path, size}) from `GET /api/jobs/{id}/artifacts` ({artifacts: [...]}). */
export function normalizeArtifacts(doc) {
  return (Array.isArray(doc?.artifacts) ? doc.artifacts : [])
    .filter((a) => typeof a?.path === 'string' && a.path !== '')
    .map((a) => ({ path: a.path, size: num(a.size) }));
}

/** A snapshot descriptor ({sid, kind, name, step}) from a `snapshot` event or a listing, or null. */
export function normalizeSnapshot(s) {
  if (!s || typeof s !== 'object' || s.sid === undefined || s.sid === null) return null;
  return { sid: String(s.sid), kind: String(s.kind ?? ''), name: String(s.name ?? ''), step: num(s.step) ?? 0 };
}

/** Snapshots from `GET /api/jobs/{id}/snapshots` ({snapshots: [...]}, newest first). */
export function normalizeSnapshotList(doc) {
  return (Array.isArray(doc?.snapshots) ? doc.snapshots : []).map(normalizeSnapshot).filter(Boolean);
}

/** Presets from `GET /api/presets` ({presets: [{name, file, spec} | {name, file, error}]}):
 * the valid ones, each with its label (the preset's name) and spec. */
export function normalizePresets(doc) {
  const out = [];
  for (const p of Array.isArray(doc?.presets) ? doc.presets : []) {
    const spec = p?.spec;
    if (!spec || typeof spec !== 'object' || typeof spec.kind !== 'string') continue;
    const label = typeof p.name === 'string' && p.name ? p.name : spec.kind;
    out.push({ label, title: typeof spec.name === 'string' ? spec.name : '', spec: { kind: spec.kind, name: spec.name, config: spec.config ?? {} } });
  }
  return out;
}
