// The job page's artifact list: each file under the job's artifacts/ with its size, as a
// download link (fetched with the token header when there is a token).
//
// A panel of pages/job.js: constructor(ctx, onList) builds `el`; load() reads the list and
// passes it to onList (the diagnostics panel); schedule() loads soon (coalescing the
// `artifact` events of a burst). ctx: the page's {jobId, alive(), later(fn, ms), showError}.

import { ApiError, apiPath, downloadWithToken, get, hasToken } from '../api.js';
import { formatBytes } from '../lib/format.js';
import { normalizeArtifacts } from '../lib/jobs.js';
import { h, setChildren } from './dom.js';

export class ArtifactsPanel {
  constructor(ctx, onList = () => {}) {
    this.ctx = ctx;
    this.onList = onList;
    this.timer = 0;
    this.body = h('tbody');
    this.table = h('table', { className: 'data artifacts', hidden: true },
      h('thead', {}, h('tr', {}, h('th', { scope: 'col' }, 'path'), h('th', { scope: 'col', className: 'num' }, 'size'))), this.body);
    this.empty = h('p', { className: 'empty' }, 'No artifacts yet.');
    this.el = h('section', { className: 'panel', 'aria-labelledby': 'art-h' },
      h('div', { className: 'section-head' }, h('h2', { id: 'art-h' }, 'Artifacts')), this.table, this.empty);
  }

  schedule() {
    if (this.timer) return;
    this.timer = this.ctx.later(() => {
      this.timer = 0;
      this.load();
    }, 300);
  }

  async load() {
    const { jobId } = this.ctx;
    try {
      const list = normalizeArtifacts(await get(apiPath('listArtifacts', { id: jobId })));
      if (!this.ctx.alive()) return;
      list.sort((a, b) => a.path.localeCompare(b.path));
      setChildren(this.body, list.map((a) => {
        const href = apiPath('getArtifact', { id: jobId, path: a.path });
        const filename = a.path.split('/').pop();
        const link = h('a', { href, download: filename, onclick: (e) => {
          if (!hasToken()) return; // a plain link works without a token
          e.preventDefault();
          downloadWithToken(href, filename).catch((err) => this.ctx.showError(`Download failed: ${err.message}`));
        } }, a.path);
        return h('tr', {}, h('td', { className: 'mono' }, link), h('td', { className: 'num' }, a.size === null ? '' : formatBytes(a.size)));
      }));
      this.table.hidden = list.length === 0;
      this.empty.hidden = list.length > 0;
      this.onList(list);
    } catch (e) {
      if (this.ctx.alive() && !(e instanceof ApiError && e.status === 404)) this.empty.textContent = `Cannot load artifacts: ${e.message}`;
    }
  }
}
