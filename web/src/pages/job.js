// One job: header (state, progress, ETA, cancel / resume / delete), live metric charts with
// EMA smoothing and overlaid runs, the diagnostics views (when the job wrote diagnostic JSON
// artifacts), the latest point cloud, the latest frame, the log tail, the artifacts and the
// resolved config. History comes over REST; live updates over SSE.

import { ApiError, apiPath, del, downloadWithToken, get, hasToken, post } from '../api.js';
import { JobStream } from '../events.js';
import { decodeCloud } from '../lib/cloud.js';
import { formatBytes, formatDateTime, formatDuration, formatNumber } from '../lib/format.js';
import {
  RESUMABLE_STATES,
  estimateEta,
  isTerminal,
  metricPoint,
  normalizeArtifacts,
  normalizeJob,
  normalizeJobList,
  normalizeMetrics,
  normalizeSnapshot,
  normalizeSnapshotList,
} from '../lib/jobs.js';
import { SeriesSet } from '../lib/series.js';
import { MetricChart, RUN_COLORS } from '../ui/chart.js';
import { DiagnosticsPanel } from '../ui/diagnostics_panel.js';
import { h, progressBar, setChildren, stateBadge } from '../ui/dom.js';

const JOB_POLL_MS = 5000;
const METRIC_PAGES_MAX = 50; // x the server's page (10,000 rows by default)
const LOG_TAIL_LINES = 1000;

/**
 * Every metric point of a job, following the server's `next_after_id` paging cursor. `lastId`
 * is the largest event id among the rows (metric rows are events; null when the server gives
 * no ids): the event stream can start after it instead of replaying every metric.
 */
async function fetchMetrics(id) {
  const points = [];
  let lastId = null;
  let after = null;
  for (let page = 0; page < METRIC_PAGES_MAX; page++) {
    const doc = await get(apiPath('getMetrics', { id }, { after_id: after }));
    points.push(...normalizeMetrics(doc));
    for (const row of Array.isArray(doc?.metrics) ? doc.metrics : []) {
      if (Number.isSafeInteger(row?.id) && (lastId === null || row.id > lastId)) lastId = row.id;
    }
    after = doc?.next_after_id ?? null;
    if (after === null) break;
  }
  return { points, lastId };
}

export function mountJob(root, jobId) {
  let alive = true;
  let job = null;
  const timers = new Set();
  const later = (fn, ms) => {
    const t = setTimeout(() => {
      timers.delete(t);
      if (alive) fn();
    }, ms);
    timers.add(t);
    return t;
  };

  // ---- header ------------------------------------------------------------------------------
  const title = h('h1', { className: 'job-title' }, `Job ${jobId}`);
  const meta = h('p', { className: 'job-meta' });
  const badgeHost = h('span', { className: 'job-state' });
  const barHost = h('div', { className: 'job-progress' });
  const progressText = h('span', { className: 'progress-text', id: 'job-progress-text' });
  const message = h('p', { className: 'job-message', 'aria-live': 'polite' });
  const streamStatus = h('span', { className: 'stream-status', title: 'live event stream' });
  const cancelBtn = h('button', { type: 'button', id: 'job-cancel', className: 'danger', onclick: () => act('cancel') }, 'Cancel');
  const resumeBtn = h('button', { type: 'button', id: 'job-resume', onclick: () => act('resume') }, 'Resume');
  const deleteBtn = h('button', { type: 'button', id: 'job-delete', className: 'secondary', onclick: () => remove() }, 'Delete');
  const banner = h('div', { className: 'banner error', role: 'alert', hidden: true });
  const header = h('header', { className: 'job-header' },
    h('div', { className: 'job-head-row' }, title, badgeHost, streamStatus,
      h('div', { className: 'actions' }, cancelBtn, resumeBtn, deleteBtn)),
    meta,
    h('div', { className: 'job-head-row' }, barHost, progressText),
    message, banner);

  // ---- metrics -----------------------------------------------------------------------------
  const own = new SeriesSet();
  /** @type {Map<string, {job: object, set: SeriesSet, color: string}>} */
  const overlays = new Map();
  /** @type {Map<string, MetricChart>} */
  const charts = new Map();
  const smoothing = h('input', { type: 'range', id: 'smoothing', min: '0', max: '0.99', step: '0.01', value: '0.6' });
  const smoothingOut = h('output', { htmlFor: 'smoothing' }, '0.60');
  const overlaySel = h('select', { id: 'overlay-add' }, h('option', { value: '' }, 'Add a run…'));
  const overlayChips = h('ul', { className: 'chips', 'aria-label': 'overlaid runs' });
  const chartGrid = h('div', { className: 'chart-grid' });
  const noMetrics = h('p', { className: 'empty' }, 'No metrics yet.');
  const metricsSection = h('section', { className: 'panel', 'aria-labelledby': 'metrics-h' },
    h('div', { className: 'section-head' }, h('h2', { id: 'metrics-h' }, 'Metrics'),
      h('div', { className: 'controls' },
        h('label', { htmlFor: 'smoothing' }, 'Smoothing'), smoothing, smoothingOut,
        h('label', { htmlFor: 'overlay-add' }, 'Overlay runs'), overlaySel)),
    overlayChips, noMetrics, chartGrid);
  smoothing.addEventListener('input', () => {
    smoothingOut.textContent = Number(smoothing.value).toFixed(2);
    scheduleCharts();
  });
  overlaySel.addEventListener('focus', () => loadOverlayChoices());
  overlaySel.addEventListener('change', () => {
    const id = overlaySel.value;
    overlaySel.value = '';
    if (id) addOverlay(id);
  });

  // ---- point cloud -------------------------------------------------------------------------
  /** latest cloud snapshot per name */
  const clouds = new Map();
  let latestCloud = null;
  let viewer = null;
  let viewerLoading = null;
  let cloudInFlight = false;
  let cloudPending = null;
  let shownCloud = null;
  const cloudSel = h('select', { id: 'cloud-name' }, h('option', { value: '' }, 'latest'));
  const pointSize = h('input', { type: 'range', id: 'point-size', min: '1', max: '10', step: '0.5', value: '3' });
  const colorMode = h('select', { id: 'color-mode' },
    h('option', { value: 'true' }, 'true colours'), h('option', { value: 'groups' }, 'per-cloud colours'));
  const resetView = h('button', { type: 'button', className: 'secondary', onclick: () => viewer?.resetView() }, 'Reset view');
  const cloudBox = h('div', { className: 'cloud-view', id: 'cloud-view' });
  const cloudCaption = h('p', { className: 'caption' }, 'No point cloud yet.');
  const cloudSection = h('section', { className: 'panel', 'aria-labelledby': 'cloud-h', hidden: true },
    h('div', { className: 'section-head' }, h('h2', { id: 'cloud-h' }, 'Point cloud'),
      h('div', { className: 'controls' },
        h('label', { htmlFor: 'cloud-name' }, 'Snapshot'), cloudSel,
        h('label', { htmlFor: 'point-size' }, 'Point size'), pointSize,
        h('label', { htmlFor: 'color-mode' }, 'Colours'), colorMode, resetView)),
    cloudBox, cloudCaption);
  cloudSel.addEventListener('change', () => {
    const snap = cloudSel.value ? clouds.get(cloudSel.value) : latestCloud;
    if (snap) loadCloud(snap);
  });
  pointSize.addEventListener('input', () => viewer?.setPointSize(Number(pointSize.value)));
  colorMode.addEventListener('change', () => viewer?.setColorMode(colorMode.value));

  // ---- frame -------------------------------------------------------------------------------
  const frameImg = h('img', { className: 'frame', id: 'frame-image', alt: 'latest rendered frame', hidden: true });
  const frameCaption = h('p', { className: 'caption' }, 'No frame yet.');
  const frameSection = h('section', { className: 'panel', 'aria-labelledby': 'frame-h', hidden: true },
    h('div', { className: 'section-head' }, h('h2', { id: 'frame-h' }, 'Latest frame')), frameImg, frameCaption);
  let frameUrl = '';
  let frameSnap = null;

  // ---- log, artifacts, config --------------------------------------------------------------
  const logPre = h('pre', { className: 'log', id: 'job-log', tabIndex: 0, 'aria-label': 'job log' });
  const logSection = h('section', { className: 'panel', 'aria-labelledby': 'log-h' },
    h('div', { className: 'section-head' }, h('h2', { id: 'log-h' }, 'Log')), logPre);
  const artifactBody = h('tbody');
  const artifactTable = h('table', { className: 'data artifacts', hidden: true },
    h('thead', {}, h('tr', {}, h('th', { scope: 'col' }, 'path'), h('th', { scope: 'col', className: 'num' }, 'size'))), artifactBody);
  const noArtifacts = h('p', { className: 'empty' }, 'No artifacts yet.');
  const artifactSection = h('section', { className: 'panel', 'aria-labelledby': 'art-h' },
    h('div', { className: 'section-head' }, h('h2', { id: 'art-h' }, 'Artifacts')), artifactTable, noArtifacts);
  const summaryBody = h('tbody');
  const summarySection = h('section', { className: 'panel', 'aria-labelledby': 'summary-h', hidden: true },
    h('div', { className: 'section-head' }, h('h2', { id: 'summary-h' }, 'Summary')),
    h('table', { className: 'data summary' }, summaryBody));
  const configPre = h('pre', { className: 'config mono' });
  const configSection = h('details', { className: 'panel config-panel' }, h('summary', {}, 'Config'), configPre);

  // ---- diagnostics (ui/diagnostics_panel.js) -------------------------------------------------
  const diagnostics = new DiagnosticsPanel(jobId);

  root.append(header, summarySection, diagnostics.el, metricsSection,
    h('div', { className: 'two-col media' }, cloudSection, frameSection),
    h('div', { className: 'two-col' }, logSection, artifactSection),
    configSection);

  // ---- header logic ------------------------------------------------------------------------
  function renderHeader() {
    if (!job) return;
    title.textContent = job.name || `Job ${job.id}`;
    const parts = [`id ${job.id}`, job.kind];
    if (job.created) parts.push(`created ${formatDateTime(job.created)}`);
    if (job.started) parts.push(`started ${formatDateTime(job.started)}`);
    if (job.finished) parts.push(`finished ${formatDateTime(job.finished)}`);
    meta.textContent = parts.join(' · ');
    setChildren(badgeHost, stateBadge(job.state));
    setChildren(barHost, progressBar(job.fraction, 'job progress'));
    const eta = estimateEta(job);
    progressText.textContent = [job.fraction === null ? '' : `${Math.round(job.fraction * 100)}%`,
      eta !== null ? `ETA ${formatDuration(eta)}` : ''].filter(Boolean).join(' · ');
    message.textContent = job.error ? `Error: ${job.error}` : job.message;
    message.classList.toggle('error', Boolean(job.error));
    const terminal = isTerminal(job.state);
    cancelBtn.hidden = terminal;
    // a running job stops at its next check (SIGTERM, then SIGKILL after the grace period)
    const cancelling = job.cancelRequested && !terminal;
    cancelBtn.disabled = cancelling;
    cancelBtn.textContent = cancelling ? 'Cancelling…' : 'Cancel';
    resumeBtn.hidden = !RESUMABLE_STATES.has(job.state);
    deleteBtn.hidden = !terminal;
    if (job.config && !configPre.textContent) configPre.textContent = JSON.stringify(job.config, null, 2);
    renderSummary(job.raw.summary);
    diagnostics.setKind(job.kind);
    document.title = `${job.name || job.id} · reorient`;
  }

  let summaryShown = '';
  function renderSummary(summary) {
    const entries = summary && typeof summary === 'object' && !Array.isArray(summary) ? Object.entries(summary) : [];
    const key = JSON.stringify(entries);
    if (key === summaryShown) return;
    summaryShown = key;
    // scalars and short number lists inline; anything bigger folded (evaluation tables...)
    const show = (v) => {
      if (typeof v === 'number') return formatNumber(v);
      if (typeof v === 'string' || typeof v === 'boolean' || v === null) return String(v);
      if (Array.isArray(v) && v.length <= 8 && v.every((x) => typeof x === 'number')) return `[${v.map(formatNumber).join(', ')}]`;
      const text = JSON.stringify(v, null, 1);
      if (text.length <= 80) return JSON.stringify(v);
      const size = Array.isArray(v) ? `${v.length} items` : `${Object.keys(v).length} keys`;
      return h('details', {}, h('summary', {}, size), h('pre', { className: 'summary-json' }, text));
    };
    setChildren(summaryBody, entries.map(([k, v]) => h('tr', {}, h('th', { scope: 'row' }, k), h('td', { className: 'mono' }, show(v)))));
    summarySection.hidden = entries.length === 0;
  }

  function showError(text) {
    banner.textContent = text;
    banner.hidden = !text;
  }

  async function loadJob() {
    try {
      const raw = await get(apiPath('getJob', { id: jobId }));
      if (!alive) return;
      const wasTerminal = job ? isTerminal(job.state) : null;
      job = normalizeJob(raw);
      renderHeader();
      if (wasTerminal === false && isTerminal(job.state)) onFinished();
      return job;
    } catch (e) {
      if (!alive) return;
      if (e instanceof ApiError && e.status === 404) {
        root.replaceChildren(h('div', { className: 'page-head' }, h('h1', {}, `No job ${jobId}`)),
          h('p', {}, 'The server has no such job. ', h('a', { href: '#/' }, 'Back to the list'), '.'));
        alive = false;
        cleanup();
      } else {
        showError(`Cannot load the job: ${e.message}`);
      }
      return null;
    }
  }

  function pollJob() {
    loadJob().finally(() => {
      if (alive && job && !isTerminal(job.state)) later(pollJob, JOB_POLL_MS);
    });
  }

  async function act(what) {
    showError('');
    const btn = what === 'cancel' ? cancelBtn : resumeBtn;
    btn.disabled = true;
    let keepDisabled = false;
    try {
      const r = await post(apiPath(what === 'cancel' ? 'cancelJob' : 'resumeJob', { id: jobId }));
      if (typeof r?.state === 'string') {
        job = normalizeJob({ ...job?.raw, ...r });
        renderHeader();
      }
      await loadJob();
      keepDisabled = what === 'cancel' && Boolean(job?.cancelRequested) && !isTerminal(job?.state);
      if (what === 'resume') {
        openStream();
        pollJob();
      }
    } catch (e) {
      showError(`${what} failed: ${e.message}`);
    } finally {
      btn.disabled = keepDisabled;
    }
  }

  async function remove() {
    if (!confirm(`Delete job ${jobId} and its files?`)) return;
    try {
      await del(apiPath('deleteJob', { id: jobId }));
      location.hash = '#/';
    } catch (e) {
      showError(`Delete failed: ${e.message}`);
    }
  }

  function onFinished() {
    loadArtifacts();
    loadLog();
    loadFrame();
  }

  // ---- metrics logic -----------------------------------------------------------------------
  let chartTimer = 0;
  function scheduleCharts() {
    if (chartTimer) return;
    chartTimer = later(() => {
      chartTimer = 0;
      renderCharts();
    }, 120);
  }

  function renderCharts() {
    const w = Number(smoothing.value);
    const names = own.names();
    noMetrics.hidden = names.length > 0;
    for (const name of names) {
      let c = charts.get(name);
      if (!c) {
        c = new MetricChart(name);
        charts.set(name, c);
        // keep the grid in name order
        const after = [...charts.keys()].sort().find((n) => n > name && charts.get(n).el.isConnected);
        if (after) chartGrid.insertBefore(c.el, charts.get(after).el);
        else chartGrid.append(c.el);
      }
      const runs = [];
      const s = own.get(name);
      runs.push({ label: job?.name ? `${job.id} ${job.name}` : `job ${jobId}`, steps: s.steps, values: s.values, own: true, color: RUN_COLORS[0] });
      for (const [id, o] of overlays) {
        const os = o.set.get(name);
        if (os) runs.push({ label: o.job.name ? `${id} ${o.job.name}` : `job ${id}`, steps: os.steps, values: os.values, own: false, color: o.color });
      }
      c.update(runs, w);
    }
  }

  function addMetricPoints(points, set) {
    for (const p of points) set.add(p.name, p.step, p.value);
  }

  /** The history; returns the event id the stream can resume after (null: from the start). */
  async function loadMetrics() {
    try {
      const { points, lastId } = await fetchMetrics(jobId);
      addMetricPoints(points, own);
      if (alive) scheduleCharts();
      return lastId;
    } catch (e) {
      if (alive && !(e instanceof ApiError && e.status === 404)) showError(`Cannot load metrics: ${e.message}`);
      return null;
    }
  }

  let overlayChoicesAt = 0;
  async function loadOverlayChoices() {
    if (Date.now() - overlayChoicesAt < 5000) return;
    overlayChoicesAt = Date.now();
    try {
      const { jobs } = normalizeJobList(await get(apiPath('listJobs', {}, { limit: 200 })));
      if (!alive) return;
      const others = jobs.filter((j) => j.id !== jobId && !overlays.has(j.id));
      // the same kind first
      others.sort((a, b) => (b.kind === job?.kind) - (a.kind === job?.kind));
      setChildren(overlaySel, h('option', { value: '' }, 'Add a run…'),
        others.map((j) => h('option', { value: j.id }, `${j.id} · ${j.name || '(unnamed)'} · ${j.kind} · ${j.state}`)));
    } catch {
      // keep the old choices
    }
  }

  async function addOverlay(id) {
    if (overlays.has(id) || overlays.size >= RUN_COLORS.length - 1) return;
    const used = new Set([...overlays.values()].map((o) => o.color));
    const color = RUN_COLORS.slice(1).find((c) => !used.has(c));
    const entry = { job: { id, name: '', state: '' }, set: new SeriesSet(), color };
    overlays.set(id, entry);
    renderChips();
    await refreshOverlay(id);
    overlayChoicesAt = 0;
  }

  async function refreshOverlay(id) {
    const entry = overlays.get(id);
    if (!entry) return;
    try {
      const [raw, metrics] = await Promise.all([get(apiPath('getJob', { id })), fetchMetrics(id)]);
      if (!alive || overlays.get(id) !== entry) return;
      entry.job = normalizeJob(raw);
      entry.set = new SeriesSet();
      addMetricPoints(metrics.points, entry.set);
      renderChips();
      scheduleCharts();
      if (!isTerminal(entry.job.state)) later(() => refreshOverlay(id), JOB_POLL_MS);
    } catch (e) {
      showError(`Cannot load run ${id}: ${e.message}`);
    }
  }

  function renderChips() {
    setChildren(overlayChips, [...overlays].map(([id, o]) => h('li', { className: 'chip' },
      h('span', { className: 'swatch', style: { background: o.color }, 'aria-hidden': 'true' }),
      `${id}${o.job.name ? ` ${o.job.name}` : ''}`,
      h('button', { type: 'button', className: 'chip-remove', 'aria-label': `remove run ${id}`, onclick: () => {
        overlays.delete(id);
        renderChips();
        scheduleCharts();
      } }, '×'))));
  }

  // ---- clouds ------------------------------------------------------------------------------
  function noteCloud(snap) {
    const prev = clouds.get(snap.name);
    if (prev && prev.step > snap.step) return;
    if (!prev) cloudSel.append(h('option', { value: snap.name }, snap.name || '(unnamed)'));
    cloudSection.hidden = false; // shown once the job has published a cloud
    clouds.set(snap.name, snap);
    if (!latestCloud || snap.step >= latestCloud.step) latestCloud = snap;
    const want = cloudSel.value ? clouds.get(cloudSel.value) : latestCloud;
    if (want) loadCloud(want);
  }

  async function ensureViewer() {
    if (viewer) return viewer;
    if (!viewerLoading) {
      viewerLoading = import('../ui/cloud_viewer.js').then((m) => {
        if (!m.webglAvailable()) throw new Error('WebGL is not available in this browser.');
        if (!alive) return null;
        viewer = new m.CloudViewer(cloudBox);
        viewer.setPointSize(Number(pointSize.value));
        viewer.setColorMode(colorMode.value);
        return viewer;
      });
    }
    return viewerLoading;
  }

  async function loadCloud(snap) {
    if (shownCloud && shownCloud.sid === snap.sid) return;
    if (cloudInFlight) {
      cloudPending = snap; // only the newest waiting one is fetched
      return;
    }
    cloudInFlight = true;
    try {
      const buf = await get(apiPath('getCloud', { id: jobId, sid: snap.sid }), { as: 'arrayBuffer' });
      const cloud = decodeCloud(buf);
      const v = await ensureViewer();
      if (!alive || !v) return;
      v.setCloud(cloud);
      shownCloud = snap;
      cloudBox.dataset.sid = snap.sid;
      cloudBox.dataset.points = String(cloud.count);
      cloudCaption.textContent = `${snap.name || 'cloud'} · step ${snap.step} · ${cloud.count.toLocaleString()} points` +
        (cloud.groups.length > 1 ? ` in ${cloud.groups.length} clouds` : '');
    } catch (e) {
      if (alive) cloudCaption.textContent = `Cannot show the cloud: ${e.message}`;
    } finally {
      cloudInFlight = false;
      if (alive && cloudPending) {
        const next = cloudPending;
        cloudPending = null;
        loadCloud(next);
      }
    }
  }

  // ---- frame, log, artifacts ---------------------------------------------------------------
  let frameLoading = false;
  let frameAgain = false;
  async function loadFrame() {
    if (frameLoading) {
      frameAgain = true;
      return;
    }
    frameLoading = true;
    try {
      const blob = await get(apiPath('getLatestFrame', { id: jobId }), { as: 'blob' });
      if (!alive) return;
      const url = URL.createObjectURL(blob);
      await new Promise((resolve, reject) => {
        frameImg.onload = resolve;
        frameImg.onerror = () => reject(new Error('the image does not decode'));
        frameImg.src = url;
      });
      if (frameUrl) URL.revokeObjectURL(frameUrl);
      frameUrl = url;
      frameImg.hidden = false;
      frameSection.hidden = false; // shown once the job has published a frame
      frameCaption.textContent = frameSnap ? `${frameSnap.name || 'frame'} · step ${frameSnap.step}` : `${frameImg.naturalWidth}×${frameImg.naturalHeight}`;
    } catch (e) {
      if (!alive) return;
      if (!(e instanceof ApiError && e.status === 404)) {
        frameCaption.textContent = `Cannot load the frame: ${e.message}`;
        frameSection.hidden = false;
      }
    } finally {
      frameLoading = false;
      if (frameAgain && alive) {
        frameAgain = false;
        loadFrame();
      }
    }
  }

  let logTimer = 0;
  function scheduleLog() {
    if (logTimer) return;
    logTimer = later(() => {
      logTimer = 0;
      loadLog();
    }, 500);
  }

  async function loadLog() {
    try {
      const text = await get(apiPath('getLog', { id: jobId }, { tail: LOG_TAIL_LINES }), { as: 'text' });
      if (!alive) return;
      const lines = text.split('\n');
      const tail = lines.length > LOG_TAIL_LINES + 1 ? lines.slice(-LOG_TAIL_LINES - 1).join('\n') : text;
      const atBottom = logPre.scrollTop + logPre.clientHeight >= logPre.scrollHeight - 8;
      logPre.textContent = tail || '(empty)';
      if (atBottom) logPre.scrollTop = logPre.scrollHeight;
    } catch (e) {
      if (alive && !(e instanceof ApiError && e.status === 404)) logPre.textContent = `Cannot load the log: ${e.message}`;
    }
  }

  let artifactTimer = 0;
  function scheduleArtifacts() {
    if (artifactTimer) return;
    artifactTimer = later(() => {
      artifactTimer = 0;
      loadArtifacts();
    }, 300);
  }

  async function loadArtifacts() {
    try {
      const list = normalizeArtifacts(await get(apiPath('listArtifacts', { id: jobId })));
      if (!alive) return;
      list.sort((a, b) => a.path.localeCompare(b.path));
      setChildren(artifactBody, list.map((a) => {
        const href = apiPath('getArtifact', { id: jobId, path: a.path });
        const filename = a.path.split('/').pop();
        const link = h('a', { href, download: filename, onclick: (e) => {
          if (!hasToken()) return; // a plain link works without a token
          e.preventDefault();
          downloadWithToken(href, filename).catch((err) => showError(`Download failed: ${err.message}`));
        } }, a.path);
        return h('tr', {}, h('td', { className: 'mono' }, link), h('td', { className: 'num' }, a.size === null ? '' : formatBytes(a.size)));
      }));
      artifactTable.hidden = list.length === 0;
      noArtifacts.hidden = list.length > 0;
      diagnostics.update(list);
    } catch (e) {
      if (alive && !(e instanceof ApiError && e.status === 404)) noArtifacts.textContent = `Cannot load artifacts: ${e.message}`;
    }
  }

  async function loadSnapshots() {
    // optional endpoint: the snapshots published so far (the stream brings new ones)
    try {
      const list = normalizeSnapshotList(await get(apiPath('listSnapshots', { id: jobId })));
      for (const s of list) if (s.kind === 'cloud') noteCloud(s);
      const frames = list.filter((s) => s.kind === 'frame');
      if (frames.length) frameSnap = frames.reduce((a, b) => (b.step >= a.step ? b : a));
    } catch {
      // not provided by this server
    }
  }

  // ---- stream ------------------------------------------------------------------------------
  function onEvent(type, data) {
    if (!alive) return;
    switch (type) {
      case 'metric': {
        const p = metricPoint(data);
        if (p) addMetricPoints([p], own);
        scheduleCharts();
        break;
      }
      case 'progress':
        if (job && data && typeof data === 'object') {
          const progress = { fraction: data.fraction ?? job.fraction, message: data.message ?? job.message, eta_s: data.eta_s ?? null };
          job = normalizeJob({ ...job.raw, progress });
          renderHeader();
        }
        break;
      case 'state':
        if (data && typeof data === 'object') {
          const wasTerminal = job ? isTerminal(job.state) : false;
          const { state } = data;
          // a job that runs again (resume) no longer shows the error of its last attempt
          const patch = data.job && typeof data.job === 'object' ? data.job
            : { state, error: data.error ?? (isTerminal(state) ? job?.raw.error : null) };
          if (job) {
            job = normalizeJob({ ...job.raw, ...patch });
            renderHeader();
          }
          if (isTerminal(state ?? job?.state) && !wasTerminal) {
            loadJob();
            onFinished();
          }
        }
        break;
      case 'snapshot': {
        const s = normalizeSnapshot(data);
        if (!s) break;
        if (s.kind === 'cloud') noteCloud(s);
        else if (s.kind === 'frame') {
          frameSnap = s;
          loadFrame();
        }
        break;
      }
      case 'artifact':
        scheduleArtifacts();
        break;
      case 'log':
        scheduleLog();
        break;
      default:
        break;
    }
  }

  let stream = null;
  let streamFrom = null;
  function openStream() {
    if (stream) stream.close();
    stream = new JobStream(jobId, onEvent, (status) => {
      streamStatus.textContent = { connecting: 'connecting…', live: '● live', reconnecting: 'reconnecting…', ended: '', error: 'stream error' }[status] ?? '';
      streamStatus.className = `stream-status ${status}`;
    }, stream ? stream.lastId : streamFrom);
  }

  const resize = new ResizeObserver(() => {
    for (const c of charts.values()) c.resize();
  });
  resize.observe(chartGrid);

  let cleaned = false;
  function cleanup() {
    if (cleaned) return;
    cleaned = true;
    alive = false;
    if (stream) stream.close();
    resize.disconnect();
    for (const t of timers) clearTimeout(t);
    timers.clear();
    for (const c of charts.values()) c.destroy();
    charts.clear();
    if (viewer) viewer.dispose();
    diagnostics.destroy();
    if (frameUrl) URL.revokeObjectURL(frameUrl);
  }

  // The history first, then the stream from the last metric read: every event up to it is
  // reflected in the REST reads made after it (job, snapshots, log, artifacts, frame), so
  // nothing is missed and a long run's metrics are not replayed over SSE. A job that had
  // already ended needs no stream (until it is resumed).
  (async () => {
    if (!(await loadJob())) return;
    streamFrom = await loadMetrics();
    if (!alive) return;
    const [current] = await Promise.all([loadJob(), loadSnapshots(), loadLog(), loadArtifacts(), loadFrame()]);
    if (!alive || !current) return;
    if (!isTerminal(current.state)) {
      openStream();
      later(pollJob, JOB_POLL_MS);
    }
  })();

  return cleanup;
}
