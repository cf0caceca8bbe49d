// The job list: id, kind, name, state, progress with ETA, created time; filters by state and
// kind (kept in the URL: #/?state=running&kind=encoder.train); refreshed every 2 s. Two jobs
// ticked in the id column open side by side in the report (#/report?a=..&b=..).

import { apiPath, get } from '../api.js';
import { KNOWN_STATES, estimateEta, normalizeJobList } from '../lib/jobs.js';
import { formatDateTime, formatDuration } from '../lib/format.js';
import { h, progressBar, setChildren, stateBadge } from '../ui/dom.js';

const REFRESH_MS = 2000;

export function mountJobs(root, params) {
  const filter = { state: params.get('state') || '', kind: params.get('kind') || '' };
  const stateSel = h('select', { id: 'filter-state', onchange: () => setFilter('state', stateSel.value) },
    h('option', { value: '' }, 'all states'), KNOWN_STATES.map((s) => h('option', { value: s }, s)));
  const kindSel = h('select', { id: 'filter-kind', onchange: () => setFilter('kind', kindSel.value) },
    h('option', { value: '' }, 'all kinds'));
  const status = h('p', { className: 'status-line', 'aria-live': 'polite' });
  const body = h('tbody');
  const table = h('table', { className: 'data jobs' },
    h('caption', { className: 'visually-hidden' }, 'Jobs'),
    h('thead', {}, h('tr', {},
      ['id', 'kind', 'name', 'state', 'progress', 'created'].map((c) => h('th', { scope: 'col' }, c)))),
    body);
  const empty = h('div', { className: 'empty', hidden: true });
  /** ticked job ids, in the order they were ticked (at most two) */
  const selected = [];
  const reportBtn = h('button', { type: 'button', id: 'report-selected', className: 'secondary', disabled: true,
    title: 'tick two jobs to compare their diagnostics', onclick: () => {
      if (selected.length === 2) location.hash = `#/report?a=${encodeURIComponent(selected[0])}&b=${encodeURIComponent(selected[1])}`;
    } }, 'Report');
  const syncReport = () => {
    reportBtn.disabled = selected.length !== 2;
    reportBtn.textContent = selected.length === 2 ? `Report ${selected[0]} vs ${selected[1]}` : 'Report';
  };

  root.append(
    h('div', { className: 'page-head' },
      h('h1', {}, 'Jobs'),
      h('div', { className: 'filters' },
        h('label', { htmlFor: 'filter-state' }, 'State'), stateSel,
        h('label', { htmlFor: 'filter-kind' }, 'Kind'), kindSel),
      h('div', { className: 'actions page-actions' }, reportBtn, h('a', { className: 'button', href: '#/submit' }, 'New job'))),
    table, empty, status);

  let timer = 0;
  let alive = true;
  let inFlight = null;
  const knownKinds = new Set();

  function setFilter(k, v) {
    filter[k] = v;
    const q = new URLSearchParams(Object.entries(filter).filter(([, x]) => x));
    history.replaceState(null, '', `#/${q.toString() ? `?${q}` : ''}`);
    refresh();
  }

  function syncKindOptions() {
    const have = new Set([...kindSel.options].map((o) => o.value));
    for (const k of [...knownKinds].sort()) if (!have.has(k)) kindSel.append(h('option', { value: k }, k));
    kindSel.value = filter.kind;
    if (filter.state && ![...stateSel.options].some((o) => o.value === filter.state)) {
      stateSel.append(h('option', { value: filter.state }, filter.state));
    }
    stateSel.value = filter.state;
  }

  get(apiPath('listKinds'))
    .then((kinds) => {
      for (const k of Array.isArray(kinds) ? kinds : []) if (k?.kind) knownKinds.add(k.kind);
      if (alive) syncKindOptions();
    })
    .catch(() => {});
  if (filter.kind) knownKinds.add(filter.kind);
  syncKindOptions();

  async function refresh() {
    clearTimeout(timer);
    if (inFlight) inFlight.abort();
    const ctl = new AbortController();
    inFlight = ctl;
    try {
      const doc = await get(apiPath('listJobs', {}, { limit: 200, state: filter.state, kind: filter.kind }), { signal: ctl.signal });
      if (!alive) return;
      let { jobs, total } = normalizeJobList(doc);
      // the server filters; filter here too in case it ignores a parameter
      jobs = jobs.filter((j) => (!filter.state || j.state === filter.state) && (!filter.kind || j.kind === filter.kind));
      for (const j of jobs) if (j.kind) knownKinds.add(j.kind);
      syncKindOptions();
      render(jobs);
      const more = total > jobs.length ? ` · showing the newest ${jobs.length} of ${total}` : '';
      status.textContent = `Updated ${formatDateTime(Date.now()).slice(11)}${more}`;
      status.classList.remove('error');
    } catch (e) {
      if (e?.name === 'AbortError' || !alive) return;
      status.textContent = `Cannot load jobs: ${e.message}`;
      status.classList.add('error');
    } finally {
      if (inFlight === ctl) inFlight = null;
      if (alive) timer = setTimeout(refresh, REFRESH_MS);
    }
  }

  function render(jobs) {
    const now = Date.now();
    const rows = jobs.map((j) => {
      const eta = estimateEta(j, now);
      const pct = j.fraction === null ? '' : `${Math.round(j.fraction * 100)}%`;
      const link = `#/jobs/${encodeURIComponent(j.id)}`;
      const tick = h('input', { type: 'checkbox', className: 'select-job', checked: selected.includes(j.id),
        'aria-label': `select job ${j.id} for the report`, dataset: { jobId: j.id } });
      tick.addEventListener('change', () => {
        const at = selected.indexOf(j.id);
        if (tick.checked && at < 0) selected.push(j.id);
        if (!tick.checked && at >= 0) selected.splice(at, 1);
        while (selected.length > 2) {
          const dropped = selected.shift();
          const other = body.querySelector(`input.select-job[data-job-id="${CSS.escape(dropped)}"]`);
          if (other) other.checked = false;
        }
        syncReport();
      });
      return h('tr', { dataset: { jobId: j.id, state: j.state } },
        h('td', { className: 'mono id-cell' }, tick, h('a', { href: link }, j.id)),
        h('td', { className: 'mono' }, j.kind),
        h('td', {}, h('a', { href: link, className: 'job-name' }, j.name || '(unnamed)')),
        h('td', {}, stateBadge(j.state)),
        h('td', { className: 'progress-cell' },
          progressBar(j.fraction, `progress of job ${j.id}`),
          h('span', { className: 'progress-text' }, [pct, eta !== null ? `ETA ${formatDuration(eta)}` : ''].filter(Boolean).join(' · '))),
        h('td', { className: 'nowrap' }, j.created ? h('time', { dateTime: j.created.toISOString() }, formatDateTime(j.created)) : ''));
    });
    setChildren(body, rows);
    table.hidden = jobs.length === 0;
    empty.hidden = jobs.length !== 0;
    if (jobs.length === 0) {
      setChildren(empty, filter.state || filter.kind ? 'No jobs match these filters.' : h('span', {}, 'No jobs yet. ', h('a', { href: '#/submit' }, 'Submit one'), '.'));
    }
  }

  refresh();
  return () => {
    alive = false;
    clearTimeout(timer);
    if (inFlight) inFlight.abort();
  };
}
