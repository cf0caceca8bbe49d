// The job page's header: name, state badge, live-stream status, progress bar with percent and
// ETA, the message or error, an error banner, and the Cancel / Resume / Delete actions.
//
// A panel of pages/job.js: constructor(ctx, hooks) builds `el`; render(job) shows a job
// (lib/jobs.js normalizeJob); ctx is the page's {jobId, alive(), later(fn, ms), showError}.
// hooks: patch(answer) merges a cancel / resume answer into the page's job, reload() reads the
// job again (→ the job or null), resumed() reopens the stream after a resume.

import { apiPath, del, post } from '../api.js';
import { formatDateTime, formatDuration } from '../lib/format.js';
import { RESUMABLE_STATES, estimateEta, isTerminal } from '../lib/jobs.js';
import { h, progressBar, setChildren, stateBadge } from './dom.js';

const STREAM_TEXT = { connecting: 'connecting…', live: '● live', reconnecting: 'reconnecting…', ended: '', error: 'stream error' };

/** "42% · ETA 1m 5s" (either part may be missing). */
export function progressLabel(job, eta) {
  return [job.fraction === null ? '' : `${Math.round(job.fraction * 100)}%`, eta !== null ? `ETA ${formatDuration(eta)}` : '']
    .filter(Boolean).join(' · ');
}

export class JobHeaderPanel {
  constructor(ctx, hooks) {
    this.ctx = ctx;
    this.hooks = hooks;
    const { jobId } = ctx;
    this.title = h('h1', { className: 'job-title' }, `Job ${jobId}`);
    this.meta = h('p', { className: 'job-meta' });
    this.badgeHost = h('span', { className: 'job-state' });
    this.barHost = h('div', { className: 'job-progress' });
    this.progressText = h('span', { className: 'progress-text', id: 'job-progress-text' });
    this.message = h('p', { className: 'job-message', 'aria-live': 'polite' });
    this.streamStatus = h('span', { className: 'stream-status', title: 'live event stream' });
    this.cancelBtn = h('button', { type: 'button', id: 'job-cancel', className: 'danger', onclick: () => this.act('cancel') }, 'Cancel');
    this.resumeBtn = h('button', { type: 'button', id: 'job-resume', onclick: () => this.act('resume') }, 'Resume');
    this.deleteBtn = h('button', { type: 'button', id: 'job-delete', className: 'secondary', onclick: () => this.remove() }, 'Delete');
    this.banner = h('div', { className: 'banner error', role: 'alert', hidden: true });
    this.el = h('header', { className: 'job-header' },
      h('div', { className: 'job-head-row' }, this.title, this.badgeHost, this.streamStatus,
        h('div', { className: 'actions' }, this.cancelBtn, this.resumeBtn, this.deleteBtn)),
      this.meta,
      h('div', { className: 'job-head-row' }, this.barHost, this.progressText),
      this.message, this.banner);
  }

  render(job) {
    this.title.textContent = job.name || `Job ${job.id}`;
    const parts = [`id ${job.id}`, job.kind];
    if (job.created) parts.push(`created ${formatDateTime(job.created)}`);
    if (job.started) parts.push(`started ${formatDateTime(job.started)}`);
    if (job.finished) parts.push(`finished ${formatDateTime(job.finished)}`);
    this.meta.textContent = parts.join(' · ');
    setChildren(this.badgeHost, stateBadge(job.state));
    setChildren(this.barHost, progressBar(job.fraction, 'job progress'));
    this.progressText.textContent = progressLabel(job, estimateEta(job));
    this.message.textContent = job.error ? `Error: ${job.error}` : job.message;
    this.message.classList.toggle('error', Boolean(job.error));
    const terminal = isTerminal(job.state);
    this.cancelBtn.hidden = terminal;
    // a running job stops at its next check (SIGTERM, then SIGKILL after the grace period)
    const cancelling = job.cancelRequested && !terminal;
    this.cancelBtn.disabled = cancelling;
    this.cancelBtn.textContent = cancelling ? 'Cancelling…' : 'Cancel';
    this.resumeBtn.hidden = !RESUMABLE_STATES.has(job.state);
    this.deleteBtn.hidden = !terminal;
    document.title = `${job.name || job.id} · reorient`;
  }

  /** @param {'connecting'|'live'|'reconnecting'|'ended'|'error'} status */
  setStreamStatus(status) {
    this.streamStatus.textContent = STREAM_TEXT[status] ?? '';
    this.streamStatus.className = `stream-status ${status}`;
  }

  showError(text) {
    this.banner.textContent = text;
    this.banner.hidden = !text;
  }

  async act(what) {
    this.showError('');
    const btn = what === 'cancel' ? this.cancelBtn : this.resumeBtn;
    btn.disabled = true;
    let keepDisabled = false;
    try {
      const r = await post(apiPath(what === 'cancel' ? 'cancelJob' : 'resumeJob', { id: this.ctx.jobId }));
      if (typeof r?.state === 'string') this.hooks.patch(r);
      const job = await this.hooks.reload();
      keepDisabled = what === 'cancel' && Boolean(job?.cancelRequested) && !isTerminal(job?.state);
      if (what === 'resume') this.hooks.resumed();
    } catch (e) {
      this.showError(`${what} failed: ${e.message}`);
    } finally {
      btn.disabled = keepDisabled;
    }
  }

  async remove() {
    const { jobId } = this.ctx;
    if (!confirm(`Delete job ${jobId} and its files?`)) return;
    try {
      await del(apiPath('deleteJob', { id: jobId }));
      location.hash = '#/';
    } catch (e) {
      this.showError(`Delete failed: ${e.message}`);
    }
  }
}
