// The report: two jobs' diagnostics side by side (#/report?a=ID&b=ID), e.g. a trained encoder's
// against an untrained one's. A column may hold several jobs (a=3,4: the sweep job and the
// calibration job of one encoder). Rows pair the same diagnostic of the same object; the two
// views of a row share their scales (one colour range for the sweeps, common axes for the
// charts, one angle scale for the t-SNEs) and follow each other (axis pair, camera). A compare
// table on top lists the summary numbers of both columns and their difference.

import { ApiError, apiPath, get } from '../api.js';
import {
  compareRows,
  diagnosticArtifacts,
  diagnosticInfo,
  pairDiagnostics,
  parseIdList,
  sharedScales,
} from '../lib/diagnostics.js';
import { formatNumber } from '../lib/format.js';
import { isTerminal, normalizeArtifacts, normalizeJob, normalizeJobList } from '../lib/jobs.js';
import { ViewLink, imageFetcher, loadDiagnostic, viewModule } from '../ui/diag_views.js';
import { h, setChildren, stateBadge } from '../ui/dom.js';

const POLL_MS = 3000;
const SIDES = ['a', 'b'];

export function mountReport(root, params) {
  let alive = true;
  const ids = { a: parseIdList(params.get('a')), b: parseIdList(params.get('b')) };
  const pickers = {};
  for (const side of SIDES) {
    const sel = h('select', { id: `report-${side}` }, h('option', { value: '' }, 'choose a job…'));
    // the current choice shows before the job list arrives
    if (ids[side].length) sel.append(h('option', { value: ids[side].join(',') }, `job ${ids[side].join(', ')}`));
    sel.value = ids[side].join(',');
    sel.addEventListener('change', () => go({ ...ids, [side]: parseIdList(sel.value) }));
    pickers[side] = sel;
  }
  const swap = h('button', { type: 'button', className: 'secondary', id: 'report-swap', onclick: () => go({ a: ids.b, b: ids.a }) }, 'Swap');
  const heads = h('div', { className: 'report-heads' });
  const status = h('p', { className: 'status-line', 'aria-live': 'polite' });
  const compareBody = h('tbody');
  const compareSection = h('section', { className: 'panel', 'aria-labelledby': 'compare-h', hidden: true },
    h('div', { className: 'section-head' }, h('h2', { id: 'compare-h' }, 'Summary')),
    h('table', { className: 'data compare' },
      h('thead', {}, h('tr', {},
        h('th', { scope: 'col' }, 'diagnostic'), h('th', { scope: 'col' }, 'quantity'),
        h('th', { scope: 'col', className: 'num' }, 'A'), h('th', { scope: 'col', className: 'num' }, 'B'),
        h('th', { scope: 'col', className: 'num' }, 'B − A'))),
      compareBody));
  const rowsHost = h('div', { className: 'report-rows' });
  const empty = h('p', { className: 'empty', hidden: true });
  root.append(
    h('div', { className: 'page-head' }, h('h1', {}, 'Report'),
      h('div', { className: 'filters' },
        h('label', { htmlFor: 'report-a' }, 'A'), pickers.a,
        h('label', { htmlFor: 'report-b' }, 'B'), pickers.b, swap)),
    heads, status, compareSection, empty, rowsHost);

  function go(next) {
    const q = new URLSearchParams();
    for (const side of SIDES) if (next[side].length) q.set(side, next[side].join(','));
    location.hash = `#/report${q.toString() ? `?${q.toString().replace(/%2C/g, ',')}` : ''}`;
  }

  // ---- job choices -------------------------------------------------------------------------
  get(apiPath('listJobs', {}, { limit: 200 })).then((doc) => {
    if (!alive) return;
    const { jobs } = normalizeJobList(doc);
    // diagnostics jobs first, newest first within each group (the server's order)
    const rank = (j) => (j.kind.startsWith('diagnostics.') ? 0 : 1);
    const sorted = [...jobs].sort((x, y) => rank(x) - rank(y));
    for (const side of SIDES) {
      const sel = pickers[side];
      const value = ids[side].join(',');
      const options = sorted.map((j) => h('option', { value: j.id }, `${j.id} · ${j.name || '(unnamed)'} · ${j.kind} · ${j.state}`));
      if (value && !sorted.some((j) => j.id === value)) options.unshift(h('option', { value }, `jobs ${ids[side].join(', ')}`));
      setChildren(sel, h('option', { value: '' }, 'choose a job…'), options);
      sel.value = value;
    }
  }).catch(() => {});

  // ---- loading -----------------------------------------------------------------------------
  /** side -> [{job, artifacts, error}] */
  const jobs = { a: [], b: [] };
  let signature = '';
  let views = [];
  let timer = 0;
  const fetchers = new Map();
  const fetcherOf = (id) => {
    if (!fetchers.has(id)) fetchers.set(id, imageFetcher(id));
    return fetchers.get(id);
  };

  async function loadJob(id) {
    try {
      const [raw, arts] = await Promise.all([get(apiPath('getJob', { id })), get(apiPath('listArtifacts', { id }))]);
      return { id, job: normalizeJob(raw), artifacts: diagnosticArtifacts(normalizeArtifacts(arts)), error: '' };
    } catch (e) {
      return { id, job: null, artifacts: [], error: e instanceof ApiError && e.status === 404 ? `no job ${id}` : e.message };
    }
  }

  async function refresh() {
    clearTimeout(timer);
    const loaded = {};
    for (const side of SIDES) loaded[side] = await Promise.all(ids[side].map(loadJob));
    if (!alive) return;
    jobs.a = loaded.a;
    jobs.b = loaded.b;
    renderHeads();
    const sig = JSON.stringify(SIDES.map((s) => jobs[s].map((j) => [j.id, j.artifacts.map((a) => `${a.path}:${a.size}`)])));
    if (sig !== signature) {
      signature = sig;
      await renderBody();
    }
    if (!alive) return;
    const running = SIDES.some((s) => jobs[s].some((j) => j.job && !isTerminal(j.job.state)));
    if (running) timer = setTimeout(refresh, POLL_MS);
  }

  function renderHeads() {
    setChildren(heads, SIDES.map((side) => h('div', { className: 'report-head', dataset: { side } },
      h('span', { className: 'side-tag' }, side.toUpperCase()),
      ids[side].length === 0
        ? h('p', { className: 'empty' }, 'Choose a job above.')
        : jobs[side].map((j) => h('p', { className: 'report-job' },
          j.job
            ? [h('a', { href: `#/jobs/${encodeURIComponent(j.id)}` }, `${j.id} · ${j.job.name || '(unnamed)'}`), ' ',
              h('span', { className: 'mono' }, j.job.kind), ' ', stateBadge(j.job.state)]
            : h('span', { className: 'error' }, `Job ${j.id}: ${j.error}`))))));
  }

  async function renderBody() {
    for (const v of views) v.destroy();
    views = [];
    rowsHost.replaceChildren();
    status.textContent = 'Loading the diagnostics…';
    status.classList.remove('error');
    const items = {};
    const failures = [];
    for (const side of SIDES) {
      const all = await Promise.all(jobs[side].flatMap((j) => j.artifacts.map((a) => loadDiagnostic(j.id, a).catch((e) => {
        failures.push(`${j.id}/${a.path}: ${e.message}`);
        return null;
      }))));
      items[side] = all.filter(Boolean);
    }
    if (!alive) return;
    const pairs = pairDiagnostics(items.a, items.b);
    renderCompare(pairs);
    status.textContent = failures.length ? `Could not read ${failures.join('; ')}` : '';
    status.classList.toggle('error', failures.length > 0);
    empty.hidden = pairs.length > 0;
    empty.textContent = ids.a.length + ids.b.length === 0
      ? 'Choose two jobs, or select two on the job list and press "Report".'
      : 'These jobs have no diagnostics (yet): run diagnostics.sweep, .axis_cosine, .tsne, .symmetry or .calibration jobs.';
    for (const p of pairs) {
      const info = diagnosticInfo(p.diagnostic);
      const cells = {};
      for (const side of SIDES) cells[side] = h('div', { className: 'report-cell', dataset: { side } });
      const scaleBox = h('input', { type: 'checkbox', checked: true, className: 'shared-scale' });
      const scaled = p.a && p.b && p.diagnostic !== 'symmetry_stress';
      const row = h('section', { className: 'panel report-row', dataset: { key: p.key, diagnostic: p.diagnostic, object: p.object } },
        h('div', { className: 'section-head' }, h('h2', {}, `${info.title} · ${p.object}`),
          scaled ? h('label', { className: 'check controls', title: 'one colour scale and common axes for both columns' }, scaleBox, 'shared scale') : null),
        h('div', { className: 'report-pair' }, cells.a, cells.b));
      rowsHost.append(row);
      let mod;
      try {
        mod = await viewModule(p.diagnostic);
      } catch (e) {
        for (const side of SIDES) setChildren(cells[side], h('p', { className: 'caption error' }, e.message));
        continue;
      }
      if (!alive) return;
      const ctl = { mounted: [], destroy() { for (const v of this.mounted) v.destroy(); this.mounted = []; } };
      const mountCells = () => {
        ctl.destroy();
        const shared = { ...(scaleBox.checked ? sharedScales(p.diagnostic, p.a?.data, p.b?.data) : {}), link: new ViewLink() };
        row.dataset.shared = String(scaleBox.checked);
        for (const side of SIDES) {
          const item = p[side];
          const cell = cells[side];
          cell.replaceChildren();
          if (!item) {
            cell.append(h('p', { className: 'empty' }, `${side.toUpperCase()} has no ${info.title} of ${p.object}.`));
            continue;
          }
          cell.append(h('p', { className: 'report-cell-head' }, h('span', { className: 'side-tag' }, side.toUpperCase()),
            ` job ${item.jobId} · ${item.data.label}`));
          ctl.mounted.push(mod.mount(cell, item.data, { ...shared, fetchImage: fetcherOf(item.jobId), idPrefix: `${side}-${item.jobId}-` }));
          cell.dataset.ready = 'true';
        }
      };
      scaleBox.addEventListener('change', mountCells);
      mountCells();
      views.push(ctl);
    }
  }

  function renderCompare(pairs) {
    const rows = compareRows(pairs.map((p) => ({ ...p, a: p.a?.data ?? null, b: p.b?.data ?? null })));
    compareSection.hidden = rows.length === 0;
    const show = (v) => (typeof v === 'number' ? formatNumber(v) : v === null || v === undefined ? '—' : String(v));
    let last = '';
    setChildren(compareBody, rows.map((r) => {
      const first = r.row !== last;
      last = r.row;
      return h('tr', { className: first ? 'group-start' : '', dataset: { row: r.row, key: r.key } },
        h('th', { scope: 'row' }, first ? `${diagnosticInfo(r.diagnostic).title} · ${r.object}` : ''),
        h('td', { title: r.hint || '' }, r.label),
        h('td', { className: 'num mono', dataset: { side: 'a' } }, show(r.a)),
        h('td', { className: 'num mono', dataset: { side: 'b' } }, show(r.b)),
        h('td', { className: 'num mono' }, r.delta === null ? '' : `${r.delta > 0 ? '+' : ''}${formatNumber(r.delta)}`));
    }));
  }

  document.title = 'Report · reorient';
  renderHeads();
  refresh();
  return () => {
    alive = false;
    clearTimeout(timer);
    for (const v of views) v.destroy();
    views = [];
  };
}
