// The job page's "Diagnostics" section: one block per diagnostic JSON artifact of the job
// (sweep_*, axis_cosine_*, tsne_*, symmetry_*, calibration_*.json), in display order, each
// with its interactive view; hidden while the job has none. New artifacts of a running job
// are added as they appear. Its head links to the report page with this job in column A.

import { apiPath, get } from '../api.js';
import { diagnosticArtifacts, diagnosticInfo } from '../lib/diagnostics.js';
import { normalizeJobList } from '../lib/jobs.js';
import { h, setChildren } from './dom.js';
import { imageFetcher, loadDiagnostic, viewModule } from './diag_views.js';

export class DiagnosticsPanel {
  /** @param {string} jobId */
  constructor(jobId) {
    this.jobId = jobId;
    this.alive = true;
    /** path -> {el, sig, view} */
    this.blocks = new Map();
    this.order = [];
    this.kind = '';
    this.reportSel = h('select', { id: 'report-with' }, h('option', { value: '' }, 'another job…'));
    this.reportSel.addEventListener('focus', () => this.loadChoices());
    this.reportSel.addEventListener('pointerdown', () => this.loadChoices());
    this.reportSel.addEventListener('change', () => {
      const b = this.reportSel.value;
      if (b) location.hash = `#/report?a=${encodeURIComponent(jobId)}&b=${encodeURIComponent(b)}`;
    });
    this.list = h('div', { className: 'diag-list' });
    this.toc = h('nav', { className: 'diag-toc', 'aria-label': 'diagnostics of this job' });
    this.el = h('section', { className: 'panel diagnostics', id: 'diagnostics', 'aria-labelledby': 'diag-h', hidden: true },
      h('div', { className: 'section-head' }, h('h2', { id: 'diag-h' }, 'Diagnostics'),
        h('div', { className: 'controls' },
          h('label', { htmlFor: 'report-with' }, 'Compare in a report with'), this.reportSel,
          h('a', { href: `#/report?a=${encodeURIComponent(jobId)}`, id: 'open-report' }, 'Report'))),
      this.toc, this.list);
    this.fetchImage = imageFetcher(jobId);
    this.choicesAt = 0;
  }

  /** The job's kind (its own kind's jobs come first in the report choices). */
  setKind(kind) {
    this.kind = kind || '';
  }

  /** @param {{path: string, size: number|null}[]} artifacts the job's artifact list */
  update(artifacts) {
    const items = diagnosticArtifacts(artifacts);
    this.el.hidden = items.length === 0 && this.blocks.size === 0;
    this.order = items.map((a) => a.path);
    if (!this.el.hidden && !this.choicesAt) this.loadChoices();
    for (const a of items) {
      const sig = `${a.path}:${a.size}`;
      const old = this.blocks.get(a.path);
      if (old && old.sig === sig) continue;
      if (old) this.removeBlock(a.path);
      this.addBlock(a, sig);
    }
    setChildren(this.toc, items.length > 1 ? items.map((a) => h('a', { href: '#', onclick: (e) => {
      e.preventDefault();
      this.blocks.get(a.path)?.el.scrollIntoView({ block: 'start', behavior: 'smooth' });
    } }, `${diagnosticInfo(a.diagnostic).title} · ${a.object}`)) : []);
  }

  addBlock(a, sig) {
    const info = diagnosticInfo(a.diagnostic);
    const sub = h('span', { className: 'diag-sub' });
    const body = h('div', { className: 'diag-body' }, h('p', { className: 'empty' }, 'Loading…'));
    const el = h('article', { className: 'diag', dataset: { diagnostic: a.diagnostic, object: a.object, path: a.path } },
      h('header', { className: 'diag-head' }, h('h3', {}, `${info.title} · ${a.object}`), sub), body);
    const block = { el, sig, view: null };
    this.blocks.set(a.path, block);
    // keep the display order: before the first block that comes after this one
    const at = this.order.indexOf(a.path);
    const next = this.order.slice(at + 1).map((p) => this.blocks.get(p)?.el).find((x) => x && x.isConnected);
    if (next) this.list.insertBefore(el, next);
    else this.list.append(el);
    Promise.all([loadDiagnostic(this.jobId, a), viewModule(a.diagnostic)])
      .then(([item, mod]) => {
        if (!this.alive || this.blocks.get(a.path) !== block) return;
        sub.textContent = item.data.label;
        body.replaceChildren();
        block.view = mod.mount(body, item.data, { fetchImage: this.fetchImage, idPrefix: `${this.jobId}-` });
        el.dataset.ready = 'true';
      })
      .catch((e) => {
        if (!this.alive || this.blocks.get(a.path) !== block) return;
        setChildren(body, h('p', { className: 'caption error' }, `Cannot show ${a.path}: ${e.message}`));
        el.dataset.ready = 'error';
      });
  }

  removeBlock(path) {
    const b = this.blocks.get(path);
    if (!b) return;
    b.view?.destroy();
    b.el.remove();
    this.blocks.delete(path);
  }

  async loadChoices() {
    if (Date.now() - this.choicesAt < 5000) return;
    this.choicesAt = Date.now();
    try {
      const { jobs } = normalizeJobList(await get(apiPath('listJobs', {}, { limit: 200 })));
      if (!this.alive) return;
      const others = jobs.filter((j) => j.id !== this.jobId);
      const rank = (j) => (j.kind === this.kind ? 0 : j.kind.startsWith('diagnostics.') ? 1 : 2);
      others.sort((x, y) => rank(x) - rank(y));
      const value = this.reportSel.value;
      setChildren(this.reportSel, h('option', { value: '' }, 'another job…'),
        others.map((j) => h('option', { value: j.id }, `${j.id} · ${j.name || '(unnamed)'} · ${j.kind} · ${j.state}`)));
      this.reportSel.value = value;
    } catch {
      // keep the old choices
    }
  }

  destroy() {
    this.alive = false;
    for (const p of [...this.blocks.keys()]) this.removeBlock(p);
  }
}
