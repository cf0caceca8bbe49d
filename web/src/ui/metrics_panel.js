// The job page's live metric charts: one chart per metric name, fed by the history (REST,
// paged) and `metric` events, with EMA smoothing and other runs overlaid; above them, one chart
// per group of related metrics (lib/series.js metricGroups: a vision policy's latent distance
// with the geodesic distance), the job's own lines only, an axis each.
//
// A panel of pages/job.js: constructor(ctx) builds `el`; loadHistory() reads the job's metrics
// (→ the event id the stream can start after); onEvent(type, data) takes the stream's events;
// destroy(). ctx: the page's {jobId, alive(), later(fn, ms), showError(text), job()}.

import { ApiError, apiPath, get } from '../api.js';
import { fetchMetrics as fetchAllMetrics, isTerminal, metricPoint, normalizeJob, normalizeJobList } from '../lib/jobs.js';
import { SeriesSet, metricGroups } from '../lib/series.js';
import { MetricChart, RUN_COLORS } from './chart.js';
import { h, setChildren } from './dom.js';

const JOB_POLL_MS = 5000;
const fetchMetrics = (id) => fetchAllMetrics(id, get);

const addPoints = (points, set) => {
  for (const p of points) set.add(p.name, p.step, p.value);
};

export class MetricsPanel {
  constructor(ctx) {
    this.ctx = ctx;
    this.own = new SeriesSet();
    /** @type {Map<string, {job: object, set: SeriesSet, color: string}>} */
    this.overlays = new Map();
    /** @type {Map<string, MetricChart>} */
    this.charts = new Map();
    /** @type {Map<string, MetricChart>} by group key */
    this.groupCharts = new Map();
    this.chartTimer = 0;
    this.choicesAt = 0;
    this.smoothing = h('input', { type: 'range', id: 'smoothing', min: '0', max: '0.99', step: '0.01', value: '0.6' });
    this.smoothingOut = h('output', { htmlFor: 'smoothing' }, '0.60');
    this.overlaySel = h('select', { id: 'overlay-add' }, h('option', { value: '' }, 'Add a run…'));
    this.chips = h('ul', { className: 'chips', 'aria-label': 'overlaid runs' });
    this.grid = h('div', { className: 'chart-grid' });
    this.groupGrid = h('div', { className: 'chart-grid chart-groups' });
    this.empty = h('p', { className: 'empty' }, 'No metrics yet.');
    this.el = h('section', { className: 'panel', 'aria-labelledby': 'metrics-h' },
      h('div', { className: 'section-head' }, h('h2', { id: 'metrics-h' }, 'Metrics'),
        h('div', { className: 'controls' },
          h('label', { htmlFor: 'smoothing' }, 'Smoothing'), this.smoothing, this.smoothingOut,
          h('label', { htmlFor: 'overlay-add' }, 'Overlay runs'), this.overlaySel)),
      this.chips, this.empty, this.groupGrid, this.grid);
    this.smoothing.addEventListener('input', () => {
      this.smoothingOut.textContent = Number(this.smoothing.value).toFixed(2);
      this.schedule();
    });
    this.overlaySel.addEventListener('focus', () => this.loadChoices());
    this.overlaySel.addEventListener('change', () => {
      const id = this.overlaySel.value;
      this.overlaySel.value = '';
      if (id) this.addOverlay(id);
    });
    this.resizeObserver = new ResizeObserver(() => {
      for (const c of [...this.groupCharts.values(), ...this.charts.values()]) c.resize();
    });
    this.resizeObserver.observe(this.grid);
    this.resizeObserver.observe(this.groupGrid);
  }

  /** The history; returns the event id the stream can resume after (null: from the start). */
  async loadHistory() {
    try {
      const { points, lastId } = await fetchMetrics(this.ctx.jobId);
      addPoints(points, this.own);
      if (this.ctx.alive()) this.schedule();
      return lastId;
    } catch (e) {
      if (this.ctx.alive() && !(e instanceof ApiError && e.status === 404)) this.ctx.showError(`Cannot load metrics: ${e.message}`);
      return null;
    }
  }

  onEvent(type, data) {
    if (type !== 'metric') return;
    const p = metricPoint(data);
    if (p) addPoints([p], this.own);
    this.schedule();
  }

  schedule() {
    if (this.chartTimer) return;
    this.chartTimer = this.ctx.later(() => {
      this.chartTimer = 0;
      this.render();
    }, 120);
  }

  render() {
    const w = Number(this.smoothing.value);
    const job = this.ctx.job();
    const names = this.own.names();
    this.empty.hidden = names.length > 0;
    for (const name of names) {
      let c = this.charts.get(name);
      if (!c) {
        c = new MetricChart(name);
        this.charts.set(name, c);
        // keep the grid in name order
        const after = [...this.charts.keys()].sort().find((n) => n > name && this.charts.get(n).el.isConnected);
        if (after) this.grid.insertBefore(c.el, this.charts.get(after).el);
        else this.grid.append(c.el);
      }
      const s = this.own.get(name);
      const runs = [{ label: job?.name ? `${job.id} ${job.name}` : `job ${this.ctx.jobId}`, steps: s.steps, values: s.values, own: true, color: RUN_COLORS[0] }];
      for (const [id, o] of this.overlays) {
        const os = o.set.get(name);
        if (os) runs.push({ label: o.job.name ? `${id} ${o.job.name}` : `job ${id}`, steps: os.steps, values: os.values, own: false, color: o.color });
      }
      c.update(runs, w);
    }
    for (const g of metricGroups(names)) {
      let c = this.groupCharts.get(g.key);
      if (!c) {
        c = new MetricChart(g.key, { caption: g.title, group: true });
        this.groupCharts.set(g.key, c);
        this.groupGrid.append(c.el); // groups come in name order and only ever grow
      }
      c.update(g.members.map((m, i) => {
        const s = this.own.get(m.name);
        return { label: m.name, steps: s.steps, values: s.values, own: true, color: RUN_COLORS[i], scale: m.scale, axis: m.axis };
      }), w);
    }
  }

  async loadChoices() {
    if (Date.now() - this.choicesAt < 5000) return;
    this.choicesAt = Date.now();
    try {
      const { jobs } = normalizeJobList(await get(apiPath('listJobs', {}, { limit: 200 })));
      if (!this.ctx.alive()) return;
      const kind = this.ctx.job()?.kind;
      const others = jobs.filter((j) => j.id !== this.ctx.jobId && !this.overlays.has(j.id));
      // the same kind first
      others.sort((a, b) => (b.kind === kind) - (a.kind === kind));
      setChildren(this.overlaySel, h('option', { value: '' }, 'Add a run…'),
        others.map((j) => h('option', { value: j.id }, `${j.id} · ${j.name || '(unnamed)'} · ${j.kind} · ${j.state}`)));
    } catch {
      // keep the old choices
    }
  }

  async addOverlay(id) {
    if (this.overlays.has(id) || this.overlays.size >= RUN_COLORS.length - 1) return;
    const used = new Set([...this.overlays.values()].map((o) => o.color));
    const color = RUN_COLORS.slice(1).find((c) => !used.has(c));
    this.overlays.set(id, { job: { id, name: '', state: '' }, set: new SeriesSet(), color });
    this.renderChips();
    await this.refreshOverlay(id);
    this.choicesAt = 0;
  }

  async refreshOverlay(id) {
    const entry = this.overlays.get(id);
    if (!entry) return;
    try {
      const [raw, metrics] = await Promise.all([get(apiPath('getJob', { id })), fetchMetrics(id)]);
      if (!this.ctx.alive() || this.overlays.get(id) !== entry) return;
      entry.job = normalizeJob(raw);
      entry.set = new SeriesSet();
      addPoints(metrics.points, entry.set);
      this.renderChips();
      this.schedule();
      if (!isTerminal(entry.job.state)) this.ctx.later(() => this.refreshOverlay(id), JOB_POLL_MS);
    } catch (e) {
      this.ctx.showError(`Cannot load run ${id}: ${e.message}`);
    }
  }

  renderChips() {
    setChildren(this.chips, [...this.overlays].map(([id, o]) => h('li', { className: 'chip' },
      h('span', { className: 'swatch', style: { background: o.color }, 'aria-hidden': 'true' }),
      `${id}${o.job.name ? ` ${o.job.name}` : ''}`,
      h('button', { type: 'button', className: 'chip-remove', 'aria-label': `remove run ${id}`, onclick: () => {
        this.overlays.delete(id);
        this.renderChips();
        this.schedule();
      } }, '×'))));
  }

  destroy() {
    this.resizeObserver.disconnect();
    for (const c of [...this.groupCharts.values(), ...this.charts.values()]) c.destroy();
    this.charts.clear();
    this.groupCharts.clear();
  }
}
