// One job's page, composed of panels (web/src/ui/*_panel.js): the header (state, progress,
// ETA, cancel / resume / delete), for a live session (`sim.interactive`) the session panel
// (its live view, goal gizmo, controls and readouts), the summary, the diagnostics views (when
// the job wrote diagnostic JSON artifacts), the live metric charts, the latest point cloud, the
// latest frame, the log tail, the artifacts and the resolved config. The page holds the job
// document, reads it over REST (polled while the job runs) and feeds the panels from the live
// event stream.
//
// Each panel is built with the page's context `ctx` ({jobId, alive(), later(fn, ms),
// showError(text), job(), reload()}), shows itself as `el`, and is told about the job
// (render), about snapshots (note) or events (onEvent), and to destroy() itself when the page
// goes.

import { ApiError, apiPath, get } from '../api.js';
import { JobStream } from '../events.js';
import { isTerminal, metricPoint, normalizeJob, normalizeSnapshot, normalizeSnapshotList } from '../lib/jobs.js';
import { ArtifactsPanel } from '../ui/artifacts_panel.js';
import { CloudPanel } from '../ui/cloud_panel.js';
import { DiagnosticsPanel } from '../ui/diagnostics_panel.js';
import { h } from '../ui/dom.js';
import { FramePanel } from '../ui/frame_panel.js';
import { JobHeaderPanel } from '../ui/job_header_panel.js';
import { ConfigPanel, SummaryPanel } from '../ui/job_summary_panel.js';
import { LogPanel } from '../ui/log_panel.js';
import { MetricsPanel } from '../ui/metrics_panel.js';
import { SessionPanel } from '../ui/session_panel.js';

/** The kind whose page has the live session panel. */
const SESSION_KIND = 'sim.interactive';

const JOB_POLL_MS = 5000;
/** Clouds read from the listing: the newest of each name is among them unless a job publishes
 * hundreds of names. */
const CLOUD_LISTING = 500;

export function mountJob(root, jobId) {
  let alive = true;
  let job = null;
  const timers = new Set();
  const ctx = {
    jobId,
    alive: () => alive,
    job: () => job,
    showError: (text) => header.showError(text),
    later(fn, ms) {
      const t = setTimeout(() => {
        timers.delete(t);
        if (alive) fn();
      }, ms);
      timers.add(t);
      return t;
    },
    reload: () => loadJob(),
  };

  const header = new JobHeaderPanel(ctx, {
    patch: (answer) => setJob({ ...job?.raw, ...answer }),
    reload: () => loadJob(),
    resumed: () => {
      openStream();
      pollJob();
    },
  });
  const summary = new SummaryPanel();
  const config = new ConfigPanel();
  const diagnostics = new DiagnosticsPanel(jobId);
  const metrics = new MetricsPanel(ctx);
  const cloud = new CloudPanel(ctx);
  const frame = new FramePanel(ctx);
  const log = new LogPanel(ctx);
  const artifacts = new ArtifactsPanel(ctx, (list) => diagnostics.update(list));
  /** the live session panel, once the job is known to be a session */
  let session = null;
  const sessionHost = h('div', { className: 'session-host' });

  root.append(header.el, sessionHost, summary.el, diagnostics.el, metrics.el,
    h('div', { className: 'two-col media' }, cloud.el, frame.el),
    h('div', { className: 'two-col' }, log.el, artifacts.el),
    config.el);

  /** The job document changed: every panel that shows it follows. */
  function setJob(raw) {
    job = normalizeJob(raw);
    if (!session && job.kind === SESSION_KIND && alive) {
      session = new SessionPanel(ctx);
      sessionHost.append(session.el);
    }
    if (session) session.render(job);
    header.render(job);
    summary.render(job);
    config.render(job);
    diagnostics.setKind(job.kind);
  }

  async function loadJob() {
    try {
      const raw = await get(apiPath('getJob', { id: jobId }));
      if (!alive) return null;
      const wasTerminal = job ? isTerminal(job.state) : null;
      setJob(raw);
      if (wasTerminal === false && isTerminal(job.state)) onFinished();
      return job;
    } catch (e) {
      if (!alive) return null;
      if (e instanceof ApiError && e.status === 404) {
        root.replaceChildren(h('div', { className: 'page-head' }, h('h1', {}, `No job ${jobId}`)),
          h('p', {}, 'The server has no such job. ', h('a', { href: '#/' }, 'Back to the list'), '.'));
        alive = false;
        cleanup();
      } else {
        header.showError(`Cannot load the job: ${e.message}`);
      }
      return null;
    }
  }

  function pollJob() {
    loadJob().finally(() => {
      if (alive && job && !isTerminal(job.state)) ctx.later(pollJob, JOB_POLL_MS);
    });
  }

  function onFinished() {
    artifacts.load();
    log.load();
    frame.refresh();
  }

  function noteSnapshot(s) {
    if (s.kind === 'cloud') cloud.note(s);
    else if (s.kind === 'frame' && session?.showsFrame(s)) session.noteFrame(s); // its live view, not the frame panel
    else if (s.kind === 'frame') frame.note(s);
  }

  /** The snapshots published so far (the stream brings new ones): the newest clouds and the
   * newest frame, each kind listed on its own so that the many clouds of a long run do not
   * push its frames out of the listing's newest-first page. */
  async function loadSnapshots() {
    const list = (kind, limit) => get(apiPath('listSnapshots', { id: jobId }, { kind, limit }))
      .then(normalizeSnapshotList, () => []); // none to show
    const [clouds, frames] = await Promise.all([list('cloud', CLOUD_LISTING), list('frame', 1)]);
    if (!alive) return;
    cloud.noteAll(clouds.filter((s) => s.kind === 'cloud'));
    for (const s of frames) if (s.kind === 'frame') noteSnapshot(s);
  }

  function onEvent(type, data) {
    if (!alive) return;
    switch (type) {
      case 'metric':
        metrics.onEvent(type, data);
        if (session) session.onMetric(metricPoint(data));
        break;
      case 'progress':
        if (job && data && typeof data === 'object') {
          const progress = { fraction: data.fraction ?? job.fraction, message: data.message ?? job.message, eta_s: data.eta_s ?? null };
          setJob({ ...job.raw, progress });
        }
        break;
      case 'state':
        if (data && typeof data === 'object') {
          const wasTerminal = job ? isTerminal(job.state) : false;
          const { state } = data;
          // a job that runs again (resume) no longer shows the error of its last attempt;
          // `job`: the whole document, from JobStream's look-up at the stream's end
          const patch = data.job && typeof data.job === 'object' ? data.job
            : { state, error: data.error ?? (isTerminal(state) ? job?.raw.error : null) };
          if (job) setJob({ ...job.raw, ...patch });
          if (isTerminal(state ?? job?.state) && !wasTerminal) {
            loadJob();
            onFinished();
          }
        }
        break;
      case 'snapshot': {
        const s = normalizeSnapshot(data);
        if (s) noteSnapshot(s);
        break;
      }
      case 'artifact':
        artifacts.schedule();
        break;
      case 'log':
        log.schedule();
        break;
      default:
        break;
    }
  }

  let stream = null;
  let streamFrom = null;
  function openStream() {
    if (stream) stream.close();
    stream = new JobStream(jobId, onEvent, (status) => header.setStreamStatus(status), stream ? stream.lastId : streamFrom);
  }

  let cleaned = false;
  function cleanup() {
    if (cleaned) return;
    cleaned = true;
    alive = false;
    if (stream) stream.close();
    for (const t of timers) clearTimeout(t);
    timers.clear();
    metrics.destroy();
    cloud.destroy();
    frame.destroy();
    diagnostics.destroy();
    if (session) session.destroy();
  }

  // The history first, then the stream from the last metric read: every event up to it is
  // reflected in the REST reads made after it (job, snapshots, log, artifacts), so nothing is
  // missed and a long run's metrics are not replayed over SSE. A job that had already ended
  // needs no stream (until it is resumed).
  (async () => {
    if (!(await loadJob())) return;
    streamFrom = await metrics.loadHistory();
    if (!alive) return;
    if (session) session.seed(metrics.own);
    const [current] = await Promise.all([loadJob(), loadSnapshots(), log.load(), artifacts.load()]);
    if (!alive || !current) return;
    if (!isTerminal(current.state)) {
      openStream();
      ctx.later(pollJob, JOB_POLL_MS);
    }
  })();

  return cleanup;
}
