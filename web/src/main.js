// Entry point: hash routes #/ (jobs), #/submit, #/jobs/{id}, #/report?a={id}&b={id}. Each page's
// mount function returns its cleanup (streams, timers, WebGL), called when the route changes.

import './style.css';
import { apiPath, changeToken, get } from './api.js';
import { mountJobs } from './pages/jobs.js';
import { mountSubmit } from './pages/submit.js';
import { mountJob } from './pages/job.js';
import { mountReport } from './pages/report.js';

const app = document.getElementById('app');
let cleanup = null;

function parseRoute() {
  const raw = location.hash.replace(/^#/, '') || '/';
  const [path, query = ''] = raw.split('?');
  const params = new URLSearchParams(query);
  const m = path.match(/^\/jobs\/([^/]+)$/);
  if (m) return { page: 'job', id: decodeURIComponent(m[1]), params };
  if (path === '/submit') return { page: 'submit', params };
  if (path === '/report') return { page: 'report', params };
  return { page: 'jobs', params };
}

function route() {
  if (cleanup) cleanup();
  cleanup = null;
  app.replaceChildren();
  const r = parseRoute();
  for (const a of document.querySelectorAll('[data-nav]')) {
    if (a.dataset.nav === r.page) a.setAttribute('aria-current', 'page');
    else a.removeAttribute('aria-current');
  }
  document.title = r.page === 'submit' ? 'New job · reorient' : 'reorient';
  if (r.page === 'job') cleanup = mountJob(app, r.id);
  else if (r.page === 'report') cleanup = mountReport(app, r.params);
  else if (r.page === 'submit') cleanup = mountSubmit(app, r.params);
  else cleanup = mountJobs(app, r.params);
}

window.addEventListener('hashchange', route);
document.getElementById('token-button').addEventListener('click', async () => {
  const t = await changeToken();
  if (t !== null) route();
});

get(apiPath('getVersion'))
  .then((v) => {
    if (v && typeof v === 'object' && v.version) document.getElementById('server-info').textContent = `server ${v.version}`;
  })
  .catch(() => {});

route();
