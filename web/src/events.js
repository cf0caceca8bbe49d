// The live event stream of one job (`GET /api/jobs/{id}/events`, Server-Sent Events).
//
// Every event has an `event:` line naming its type (api/openapi.yaml streamEvents).
// EventSource reconnects by itself after a dropped connection and sends Last-Event-ID, so the
// server resumes where the stream stopped. The stream is closed here once the job is terminal:
// after a terminal `state` event and after the server closes the stream
// (as it does at job end), the job is looked up over REST and the stream stops if the job has
// ended. (A terminal state alone is not enough: a stream opened after a resume replays the
// state the job had before it.) If the server refuses the stream (EventSource gives up: 401,
// 404, wrong content type), the lookup asks for a token on a 401 and the stream is reopened
// with the last id seen as `last_event_id`, until the job is terminal.

import { apiPath, get, withToken } from './api.js';
import { isTerminal, normalizeJob } from './lib/jobs.js';

export const EVENT_TYPES = ['metric', 'progress', 'state', 'snapshot', 'artifact', 'log'];

/**
 * The fields of each event type's data that the dashboard reads (pages/job.js and its panels,
 * through lib/jobs.js metricPoint / normalizeSnapshot), checked against the Event description
 * of api/openapi.yaml by tests/browser/contract.test.mjs.
 */
export const EVENT_READS = {
  metric: ['step', 'name', 'value'],
  progress: ['fraction', 'message', 'eta_s'],
  state: ['state', 'error'],
  snapshot: ['sid', 'kind', 'name', 'step'],
  artifact: [],
  log: [],
};

export class JobStream {
  /**
   * @param {string} jobId
   * @param {(type: string, data: any, id: string) => void} onEvent
   * @param {(status: 'connecting'|'live'|'reconnecting'|'ended'|'error') => void} onStatus
   * @param {string|number|null} after start after this event id (null: from the first event)
   */
  constructor(jobId, onEvent, onStatus = () => {}, after = null) {
    this.jobId = jobId;
    this.onEvent = onEvent;
    this.onStatus = onStatus;
    this.lastId = after === null || after === undefined ? '' : String(after);
    this.es = null;
    this.closed = false;
    this.retryTimer = 0;
    this.retryDelay = 1000;
    this.checking = false;
    this.open();
  }

  open() {
    if (this.closed) return;
    this.onStatus('connecting');
    const url = withToken(apiPath('streamEvents', { id: this.jobId }, { last_event_id: this.lastId }));
    const es = new EventSource(url);
    this.es = es;
    es.onopen = () => {
      this.retryDelay = 1000;
      this.onStatus('live');
    };
    for (const type of EVENT_TYPES) es.addEventListener(type, (e) => this.dispatch(type, e));
    es.onerror = () => this.handleError(es);
  }

  dispatch(type, e) {
    if (this.closed) return;
    const data = parse(e.data);
    if (e.lastEventId) this.lastId = e.lastEventId;
    this.onEvent(type, data, e.lastEventId);
    if (type === 'state' && isTerminal(data?.state)) this.checkEnded(this.es);
  }

  /** Looks the job up; ends the stream when it is terminal. True when it ended. */
  async checkEnded(es) {
    if (this.checking) return false;
    this.checking = true;
    try {
      const job = normalizeJob(await get(apiPath('getJob', { id: this.jobId })));
      if (es !== this.es || this.closed) return true;
      if (isTerminal(job.state)) {
        this.onEvent('state', { state: job.state, job: job.raw }, '');
        this.end();
        return true;
      }
    } catch {
      // server down or job gone: the caller keeps retrying
    } finally {
      this.checking = false;
    }
    return false;
  }

  async handleError(es) {
    if (this.closed || es !== this.es) return;
    const gaveUp = es.readyState === EventSource.CLOSED;
    this.onStatus('reconnecting');
    if (await this.checkEnded(es)) return;
    if (gaveUp && !this.closed && es === this.es) {
      es.close();
      clearTimeout(this.retryTimer);
      this.retryTimer = setTimeout(() => this.open(), this.retryDelay);
      this.retryDelay = Math.min(this.retryDelay * 2, 15000);
    }
  }

  end() {
    this.close();
    this.onStatus('ended');
  }

  close() {
    this.closed = true;
    clearTimeout(this.retryTimer);
    if (this.es) this.es.close();
    this.es = null;
  }
}

function parse(text) {
  try {
    return JSON.parse(text);
  } catch {
    return text;
  }
}
