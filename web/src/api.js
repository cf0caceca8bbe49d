// The HTTP client of the dashboard: JSON requests, problem+json errors, and Bearer tokens.
// On a 401 the user is asked for a token once (one dialog however many requests failed); it
// is kept in localStorage and sent as `Authorization: Bearer`. EventSource cannot send
// headers, so stream URLs carry it as `?access_token=` (see withToken). A live session's
// control token (returned once, by the submission) is another thing: it is kept per job in
// sessionStorage (getControlToken / setControlToken) and sent as `X-Control-Token`.

import { askForToken } from './ui/token_dialog.js';

const TOKEN_KEY = 'reorient.token';

export class ApiError extends Error {
  /**
   * @param {number} status HTTP status (0: network failure)
   * @param {{title?: string, detail?: string, field?: string, errors?: {field: string, detail: string}[]}} problem
   */
  constructor(status, problem) {
    const p = problem || {};
    super(p.detail || p.title || `HTTP ${status}`);
    this.status = status;
    this.title = p.title || '';
    this.detail = p.detail || '';
    this.field = typeof p.field === 'string' ? p.field : '';
    /** every problem of an invalid spec (the server's `errors`), each with its field */
    this.errors = Array.isArray(p.errors)
      ? p.errors.filter((x) => x && typeof x.field === 'string').map((x) => ({ field: x.field, detail: String(x.detail ?? '') }))
      : [];
  }
}

export function getToken() {
  try {
    return localStorage.getItem(TOKEN_KEY) || '';
  } catch {
    return '';
  }
}

export function setToken(token) {
  try {
    if (token) localStorage.setItem(TOKEN_KEY, token);
    else localStorage.removeItem(TOKEN_KEY);
  } catch {
    // storage disabled: the token lives for this page only
  }
  memoryToken = token || '';
}

let memoryToken = '';
let pendingPrompt = null;
let declined = false;

const currentToken = () => getToken() || memoryToken;

/** Ask for a token after a 401 answered a request made with `rejected`. True: retry. */
async function obtainToken(rejected) {
  if (currentToken() && currentToken() !== rejected) return true; // another prompt answered
  if (declined) return false;
  if (!pendingPrompt) {
    pendingPrompt = askForToken(rejected ? 'The server rejected the stored token.' : 'This server requires an API token.')
      .then((t) => {
        if (t) setToken(t);
        else declined = true;
        return Boolean(t);
      })
      .finally(() => {
        pendingPrompt = null;
      });
  }
  return pendingPrompt;
}

/** Let the user set or clear the token by hand (the header's "Token" button). */
export async function changeToken() {
  const t = await askForToken('Set the API token for this server (empty to clear).', true);
  if (t !== null) {
    setToken(t);
    declined = false;
  }
  return t;
}

async function problemFrom(res) {
  let problem = { title: res.statusText };
  const type = res.headers.get('Content-Type') || '';
  try {
    if (type.includes('json')) problem = await res.json();
    else {
      const text = await res.text();
      if (text) problem = { title: res.statusText, detail: text.slice(0, 500) };
    }
  } catch {
    // keep the status text
  }
  return new ApiError(res.status, problem);
}

/**
 * @param {string} path e.g. "/api/jobs"
 * @param {{method?: string, body?: any, headers?: Record<string,string>,
 *          as?: 'json'|'text'|'blob'|'arrayBuffer'|'response', signal?: AbortSignal,
 *          meta?: boolean, prompt?: boolean}} [opts]
 *   meta: resolve to {status, headers, body} (the response's status and Headers with the body
 *   read `as` asked), and take a 304 (If-None-Match matched) as an answer: {status: 304,
 *   headers, body: null}. prompt (default true): ask for the API token on a 401; false: throw
 *   the 401 as it is (a 401 that is not about the API token, e.g. a session's control token).
 */
export async function request(path, opts = {}) {
  const { method = 'GET', body, headers = {}, as = 'json', signal, meta = false, prompt = true } = opts;
  let payload = body;
  const h = new Headers(headers);
  if (body !== undefined && typeof body !== 'string' && !(body instanceof Blob)) {
    payload = JSON.stringify(body);
    h.set('Content-Type', 'application/json');
  }
  for (let attempt = 0; ; attempt++) {
    const token = currentToken();
    if (token) h.set('Authorization', `Bearer ${token}`);
    else h.delete('Authorization');
    let res;
    try {
      res = await fetch(path, { method, headers: h, body: payload, signal, cache: 'no-store' });
    } catch (e) {
      if (e?.name === 'AbortError') throw e;
      throw new ApiError(0, { title: 'Network error', detail: `cannot reach the server (${e?.message || e})` });
    }
    if (res.status === 401 && prompt && attempt === 0 && (await obtainToken(token))) continue;
    if (meta && res.status === 304) return { status: 304, headers: res.headers, body: null };
    if (!res.ok) throw await problemFrom(res);
    const content = await readBody(res, as);
    return meta ? { status: res.status, headers: res.headers, body: content } : content;
  }
}

async function readBody(res, as) {
  if (as === 'response') return res;
  if (as === 'text') return res.text();
  if (as === 'blob') return res.blob();
  if (as === 'arrayBuffer') return res.arrayBuffer();
  if (res.status === 204) return null;
  const text = await res.text();
  return text ? JSON.parse(text) : null;
}

export const get = (path, opts) => request(path, opts);
export const post = (path, body, opts = {}) => request(path, { ...opts, method: 'POST', body });
export const del = (path, opts = {}) => request(path, { ...opts, method: 'DELETE' });

// ---- the contract with api/openapi.yaml ---------------------------------------------------

/** The fields of a job document (schemas Job / JobDetail) that lib/jobs.js normalizeJob reads. */
const JOB_READS = ['id', 'kind', 'name', 'state', 'created_at', 'started_at', 'finished_at', 'progress.fraction',
  'progress.message', 'progress.eta_s', 'error', 'cancel_requested', 'summary', 'spec.config'];

/**
 * Every endpoint the dashboard calls, keyed by its operationId in api/openapi.yaml: the method,
 * the path template, the query parameters and request headers the client sends, the response
 * headers it reads (readHeaders) and the fields of the (JSON, 2xx)
 * response it reads (`a.b`: property b of property a; `a[]`: each item of array a; `[]`: each
 * item of a top-level array). Requests are built from this table only (apiPath), and
 * tests/browser/contract.test.mjs checks it against openapi.yaml and the mock server, so the
 * client, the document and the mock cannot drift apart unnoticed.
 */
export const ENDPOINTS = {
  getVersion: { method: 'GET', path: '/api/version', reads: ['version'] },
  listKinds: { method: 'GET', path: '/api/kinds', reads: ['[].kind', '[].description', '[].schema', '[].defaults'] },
  listPresets: { method: 'GET', path: '/api/presets', reads: ['presets[].name', 'presets[].spec.kind', 'presets[].spec.name', 'presets[].spec.config'] },
  listJobs: { method: 'GET', path: '/api/jobs', query: ['state', 'kind', 'limit'], reads: [...JOB_READS.map((f) => `jobs[].${f}`), 'total'] },
  submitJob: { method: 'POST', path: '/api/jobs', headers: ['Idempotency-Key'], reads: ['id', 'control_token'] },
  getJob: { method: 'GET', path: '/api/jobs/{id}', reads: JOB_READS },
  deleteJob: { method: 'DELETE', path: '/api/jobs/{id}', reads: [] },
  cancelJob: { method: 'POST', path: '/api/jobs/{id}/cancel', reads: ['state', 'cancel_requested'] },
  resumeJob: { method: 'POST', path: '/api/jobs/{id}/resume', reads: ['state'] },
  getMetrics: { method: 'GET', path: '/api/jobs/{id}/metrics', query: ['after_id'],
    reads: ['metrics[].id', 'metrics[].step', 'metrics[].name', 'metrics[].value', 'next_after_id'] },
  streamEvents: { method: 'GET', path: '/api/jobs/{id}/events', query: ['last_event_id'], reads: [] },
  getLog: { method: 'GET', path: '/api/jobs/{id}/log', query: ['tail'], reads: [] },
  listArtifacts: { method: 'GET', path: '/api/jobs/{id}/artifacts', reads: ['artifacts[].path', 'artifacts[].size'] },
  getArtifact: { method: 'GET', path: '/api/jobs/{id}/artifacts/{path}', reads: [] },
  listSnapshots: { method: 'GET', path: '/api/jobs/{id}/snapshots', query: ['kind', 'limit'], reads: ['snapshots[].sid', 'snapshots[].kind', 'snapshots[].name', 'snapshots[].step'] },
  getCloud: { method: 'GET', path: '/api/jobs/{id}/clouds/{sid}', reads: [] },
  getLatestFrame: { method: 'GET', path: '/api/jobs/{id}/frames/latest', query: ['name'], headers: ['If-None-Match'],
    readHeaders: ['ETag', 'X-Snapshot-Step'], reads: [] },
  sendControl: { method: 'POST', path: '/api/jobs/{id}/controls', headers: ['X-Control-Token'], reads: ['control_id', 'job_id', 'control'] },
};

/** The fields of an error answer (schema Problem) that ApiError reads. */
export const PROBLEM_READS = ['title', 'detail', 'field'];

/**
 * The URL of an endpoint of ENDPOINTS: path parameters filled in (escaped; `path` may hold
 * slashes, escaped per segment), then the query parameters given (null / undefined / '' are
 * left out). Throws on an unknown endpoint, a missing path parameter or an undeclared query
 * parameter, so every request the client makes is one the table declares.
 * @param {keyof typeof ENDPOINTS} op
 */
export function apiPath(op, params = {}, query = {}) {
  const ep = ENDPOINTS[op];
  if (!ep) throw new Error(`unknown endpoint ${op}`);
  const path = ep.path.replace(/\{(\w+)\}/g, (_, k) => {
    const v = params[k];
    if (v === undefined || v === null || v === '') throw new Error(`${op}: no ${k}`);
    return k === 'path' ? String(v).split('/').map(encodeURIComponent).join('/') : encodeURIComponent(String(v));
  });
  const q = new URLSearchParams();
  for (const [k, v] of Object.entries(query)) {
    if (!(ep.query ?? []).includes(k)) throw new Error(`${op}: undeclared query parameter ${k}`);
    if (v !== undefined && v !== null && v !== '') q.set(k, String(v));
  }
  const qs = q.toString();
  return qs ? `${path}?${qs}` : path;
}

/** The URL with the stored token as the `access_token` query parameter (for EventSource). */
export function withToken(url) {
  const u = new URL(url, location.href);
  const token = currentToken();
  if (token) u.searchParams.set('access_token', token);
  return u.pathname + u.search;
}

/** A random Idempotency-Key (crypto.randomUUID needs a secure context; fall back otherwise). */
export function idempotencyKey() {
  if (globalThis.crypto?.randomUUID) {
    try {
      return crypto.randomUUID();
    } catch {
      // insecure context
    }
  }
  const b = new Uint8Array(16);
  crypto.getRandomValues(b);
  return [...b].map((x) => x.toString(16).padStart(2, '0')).join('');
}

/** Save a file fetched with the token header (plain links cannot send it). */
export async function downloadWithToken(path, filename) {
  const blob = await request(path, { as: 'blob' });
  const url = URL.createObjectURL(blob);
  const a = document.createElement('a');
  a.href = url;
  a.download = filename;
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(url), 10_000);
}

export const hasToken = () => Boolean(currentToken());

// ---- a live session's control token -----------------------------------------------------------

const controlKey = (jobId) => `reorient.control.${jobId}`;
const memoryControl = new Map();

/** The control token of job `jobId` this browser tab holds ('' when none). */
export function getControlToken(jobId) {
  try {
    const t = sessionStorage.getItem(controlKey(jobId));
    if (t) return t;
  } catch {
    // storage disabled: the page's memory only
  }
  return memoryControl.get(String(jobId)) || '';
}

/** Keep (or with '' forget) the control token of job `jobId` for this tab. */
export function setControlToken(jobId, token) {
  const t = typeof token === 'string' ? token.trim() : '';
  if (t) memoryControl.set(String(jobId), t);
  else memoryControl.delete(String(jobId));
  try {
    if (t) sessionStorage.setItem(controlKey(jobId), t);
    else sessionStorage.removeItem(controlKey(jobId));
  } catch {
    // storage disabled
  }
}
