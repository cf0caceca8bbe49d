// End-to-end tests of the dashboard in headless Chromium (Debian's /usr/bin/chromium, driven
// by playwright-core). With REORIENT_BINARY set they run against the real server
// (`$REORIENT_BINARY serve --port 0 --data <tmp> --web web/dist`); otherwise against
// tests/browser/mock_server.mjs. The dashboard must be built first (`npm run build` in web/;
// `npm test` does it).
//
// Every wait has its own timeout, and each test has an overall one, so a broken server fails
// the run quickly instead of hanging it.

import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { spawn } from 'node:child_process';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { createRequire } from 'node:module';
import { fileURLToPath } from 'node:url';
import { startMockServer } from './mock_server.mjs';

const HERE = path.dirname(fileURLToPath(import.meta.url));
const REPO = path.resolve(HERE, '..', '..');
const WEB = path.join(REPO, 'web');
const DIST = path.join(WEB, 'dist');
// the browser packages live in web/node_modules
const require = createRequire(path.join(WEB, 'package.json'));
const { chromium } = require('playwright-core');
const { PNG } = require('pngjs');

const BINARY = process.env.REORIENT_BINARY || '';
const REAL = BINARY !== '';
const CHROMIUM = process.env.CHROMIUM || '/usr/bin/chromium';
const VIEWER_BACKGROUND = [0xf3, 0xf4, 0xf6]; // web/src/ui/cloud_viewer.js

let server; // {url, close()}
let browser;

async function startRealServer(extra = []) {
  const data = fs.mkdtempSync(path.join(os.tmpdir(), 'reorient-browser-'));
  const child = spawn(BINARY, ['serve', '--host', '127.0.0.1', '--port', '0', '--data', data, '--web', DIST, ...extra], {
    stdio: ['ignore', 'pipe', 'pipe'],
  });
  let output = '';
  const url = await new Promise((resolve, reject) => {
    const timer = setTimeout(() => reject(new Error(`the server printed no address in 15 s:\n${output}`)), 15000);
    const onData = (chunk) => {
      output += chunk;
      const m = output.match(/serving on (http:\/\/[^\s/]+)\//);
      if (m) {
        clearTimeout(timer);
        resolve(`${m[1]}/`);
      }
    };
    child.stdout.on('data', onData);
    child.stderr.on('data', (c) => {
      output += c;
    });
    child.once('exit', (code) => {
      clearTimeout(timer);
      reject(new Error(`the server exited with ${code} before listening:\n${output}`));
    });
  });
  return {
    url,
    close: async () => {
      // job processes outlive the server by design: stop the test's jobs first
      await cancelActiveJobs(url, extra.includes('--token') ? extra[extra.indexOf('--token') + 1] : '');
      if (child.exitCode === null) {
        const exited = new Promise((r) => child.once('exit', r));
        child.kill('SIGTERM');
        const t = setTimeout(() => child.kill('SIGKILL'), 5000);
        await exited;
        clearTimeout(t);
      }
      fs.rmSync(data, { recursive: true, force: true, maxRetries: 5, retryDelay: 200 });
    },
  };
}

/** Cancels the server's queued and running jobs and waits (10 s at most) until none is left. */
async function cancelActiveJobs(base, token) {
  const headers = token ? { Authorization: `Bearer ${token}` } : {};
  const active = async () => {
    const r = await fetch(new URL('/api/jobs?limit=1000', base), { headers, signal: AbortSignal.timeout(3000) });
    const doc = await r.json();
    return (doc.jobs ?? []).filter((j) => j.state === 'queued' || j.state === 'running');
  };
  try {
    const deadline = Date.now() + 10000;
    let jobs = await active();
    for (const j of jobs) {
      await fetch(new URL(`/api/jobs/${j.id}/cancel`, base), { method: 'POST', headers, body: '', signal: AbortSignal.timeout(3000) });
    }
    while (jobs.length && Date.now() < deadline) {
      await new Promise((r) => setTimeout(r, 200));
      jobs = await active();
    }
  } catch {
    // the server is gone already
  }
}

// playwright gives every launch a fresh, empty profile (its own --user-data-dir in a temp
// folder, removed on close), so no profile flag is passed here.
function launchBrowser() {
  return chromium.launch({
    executablePath: CHROMIUM,
    timeout: 20000,
    args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
      '--disable-background-networking', '--disable-component-update', '--disable-sync'],
  });
}

before(async () => {
  assert.ok(fs.existsSync(path.join(DIST, 'index.html')), 'web/dist is missing: run `npm run build` in web/ first');
  server = REAL ? await startRealServer() : await startMockServer({ webDir: DIST, speed: 2, metricsPage: 5 });
  browser = await launchBrowser();
});

after(async () => {
  if (browser) await browser.close();
  if (server) await server.close();
});

/** A fresh page that records uncaught page errors (a test fails on any). */
async function newPage(t, base = server.url) {
  const context = await browser.newContext({ viewport: { width: 1280, height: 1100 }, baseURL: base });
  const page = await context.newPage();
  page.setDefaultTimeout(10000);
  const errors = [];
  page.on('pageerror', (e) => errors.push(e.message));
  t.after(() => context.close());
  return { page, errors };
}

async function submitAssetsSample(page, { name, numPoints }) {
  await page.goto('#/submit');
  await page.waitForSelector('#submit-kind option[value="assets.sample"]', { state: 'attached' });
  await page.selectOption('#submit-kind', 'assets.sample');
  const field = page.locator('[data-field="config.num_points"] input');
  await field.waitFor();
  await field.fill(String(numPoints));
  await page.fill('#submit-name', name);
  await page.click('#submit-button');
}

/** The fraction of the element's pixels within `tol` of the colour `rgb` (per channel). */
async function colourFraction(locator, rgb, tol) {
  const png = PNG.sync.read(await locator.screenshot({ timeout: 10000 }));
  let near = 0;
  for (let i = 0; i < png.data.length; i += 4) {
    const d = Math.max(Math.abs(png.data[i] - rgb[0]), Math.abs(png.data[i + 1] - rgb[1]), Math.abs(png.data[i + 2] - rgb[2]));
    if (d <= tol) near++;
  }
  return near / (png.width * png.height);
}

/** The fraction of the canvas' pixels that differ clearly from the viewer's background. */
async function nonBackgroundFraction(locator) {
  return 1 - (await colourFraction(locator, VIEWER_BACKGROUND, 24));
}

test('submit assets.sample from the form, find it in the list, watch it on its page', { timeout: 45000 }, async (t) => {
  const { page, errors } = await newPage(t);
  const name = `browser test ${Date.now()}`;
  await submitAssetsSample(page, { name, numPoints: 2000 });

  // the dashboard opens the new job's page
  await page.waitForURL(/#\/jobs\/[^/]+$/, { timeout: 10000 });
  const id = decodeURIComponent(new URL(page.url()).hash.replace('#/jobs/', ''));
  assert.ok(id, 'a job id in the URL');

  // the job is in the list, with its kind and name
  await page.goto('#/');
  const row = page.locator(`tr[data-job-id="${id}"]`);
  await row.waitFor({ timeout: 6000 });
  assert.equal(await row.locator('td').nth(1).textContent(), 'assets.sample');
  assert.equal(await row.locator('.job-name').textContent(), name);
  await row.locator('.job-name').click();
  await page.waitForURL(new RegExp(`#/jobs/${encodeURIComponent(id)}$`));

  // it finishes
  await page.waitForSelector('.job-state .badge.state-succeeded', { timeout: 30000 });
  assert.equal(await page.locator('h1.job-title').textContent(), name);
  assert.equal(await page.locator('.job-progress [role=progressbar]').getAttribute('aria-valuenow'), '100');

  const checked = [];
  const charts = page.locator('.chart[data-metric]');
  const cloudSeen = () => page.locator('#cloud-view canvas').count();
  if (!REAL) {
    // the mock emits metrics, clouds and frames: all must show
    await page.waitForFunction(() => [...document.querySelectorAll('.chart')].some((c) => Number(c.dataset.points) > 0), null, { timeout: 10000 });
    await page.waitForSelector('#cloud-view[data-points]', { timeout: 10000 });
  }
  if ((await charts.count()) > 0) {
    const points = await charts.evaluateAll((els) => els.map((e) => Number(e.dataset.points)));
    assert.ok(points.some((n) => n > 0), `a chart has points (${points})`);
    if (!REAL) {
      // the job is over: the history (read in pages of 5 rows) plus the stream hold every step
      await page.waitForFunction(() => [...document.querySelectorAll('.chart')].every((c) => c.dataset.points === '12'), null, { timeout: 5000 });
    }
    assert.ok(await page.locator('.chart .uplot canvas').count() > 0, 'uPlot drew a canvas');
    checked.push(`charts with ${points.join('/')} points`);
  }
  if ((await cloudSeen()) > 0) {
    await page.waitForSelector('#cloud-view[data-points]', { timeout: 10000 });
    await page.waitForTimeout(300); // one animation frame after the last cloud
    const frac = await nonBackgroundFraction(page.locator('#cloud-view canvas'));
    assert.ok(frac > 0.01, `the cloud view shows points (${(frac * 100).toFixed(2)}% of pixels differ from the background)`);
    checked.push(`cloud view ${(frac * 100).toFixed(1)}% non-background`);
    // per-cloud colours: the first cloud is drawn in the palette's first colour, unaltered by
    // colour management (web/src/lib/cloud.js GROUP_PALETTE[0])
    await page.selectOption('#color-mode', 'groups');
    await page.waitForTimeout(300);
    const blue = await colourFraction(page.locator('#cloud-view canvas'), [0, 114, 178], 8);
    assert.ok(blue > 0.005, `per-cloud colours show the palette colour (${(blue * 100).toFixed(2)}% of pixels)`);
    checked.push(`per-cloud colours ${(blue * 100).toFixed(1)}% palette blue`);
  }
  if (!REAL || (await page.locator('#frame-image').isVisible())) {
    await page.waitForFunction(() => {
      const img = document.getElementById('frame-image');
      return img && !img.hidden && img.naturalWidth > 0;
    }, null, { timeout: 10000 });
    checked.push('frame image');
  }
  // artifacts and log
  if (!REAL) await page.waitForSelector('table.artifacts tbody tr', { timeout: 10000 });
  const artifacts = await page.locator('table.artifacts tbody a').allTextContents();
  if (artifacts.length) {
    const href = await page.locator('table.artifacts tbody a').first().getAttribute('href');
    const res = await page.request.get(new URL(href, server.url).href);
    assert.equal(res.status(), 200, `artifact ${href} downloads`);
    checked.push(`artifacts ${artifacts.join(', ')}`);
  }
  await page.waitForFunction(() => (document.getElementById('job-log')?.textContent ?? '').trim().length > 0, null, { timeout: 10000 });
  checked.push('log');
  t.diagnostic(`${REAL ? 'real server' : 'mock server'}: checked ${checked.join('; ')}`);
  assert.deepEqual(errors, [], 'no uncaught errors in the page');
});

// A training job submitted through the raw JSON editor: live charts and the point-cloud view.
// On the real server a tiny encoder.train (one object, 2 epochs of 2 steps, a cloud snapshot
// on steps 1 and 3) runs to the end in a few seconds on CPU; on the mock the fake one is
// watched for a while and cancelled.
const TRAIN_SPEC = REAL
  ? { kind: 'encoder.train', name: 'browser tiny train', config: { preset: 'small', objects: ['peach'], epochs: 2, pairs_per_object: 16, batch_size: 8, log_every_steps: 1, snapshot_every_steps: 2, eval: { every_epochs: 1, compare_untrained: false, pairs_per_object: 8, quick_pairs_per_object: 8 } } }
  : { kind: 'encoder.train', name: 'browser tiny train', config: { epochs: 2 } };

test('a training job from the JSON editor: live charts and point clouds', { timeout: 60000 }, async (t) => {
  const kinds = await (await fetch(new URL('/api/kinds', server.url))).json();
  if (!kinds.some((k) => k.kind === 'encoder.train')) return t.skip('the server has no encoder.train');
  const { page, errors } = await newPage(t);
  const shown = await submitJson(page, TRAIN_SPEC);
  assert.equal(shown.kind, 'encoder.train', 'the editor starts from the form');
  assert.equal(typeof shown.config?.epochs, 'number', 'with the form\'s config');
  await page.waitForFunction(() => Number(document.querySelector('.chart[data-metric="loss"]')?.dataset.points) >= 2, null, { timeout: 40000 });
  await page.waitForSelector('#cloud-view[data-points]', { timeout: 20000 });
  if (REAL) await page.waitForSelector('.job-state .badge.state-succeeded', { timeout: 40000 });
  await page.waitForTimeout(300);
  const frac = await nonBackgroundFraction(page.locator('#cloud-view canvas'));
  assert.ok(frac > 0.005, `the cloud view shows points (${(frac * 100).toFixed(2)}%)`);
  const names = await page.locator('.chart[data-metric]').evaluateAll((els) => els.map((e) => `${e.dataset.metric}:${e.dataset.points}`));
  const caption = await page.locator('#cloud-view + .caption').textContent();
  t.diagnostic(`${REAL ? 'real' : 'mock'} server: charts ${names.join(' ')}; cloud "${caption}"; ${(frac * 100).toFixed(1)}% non-background`);
  if (!REAL) {
    await page.click('#job-cancel');
    await page.waitForSelector('.job-state .badge.state-cancelled', { timeout: 10000 });
  }
  assert.deepEqual(errors, []);
});

test('a 422 answer is shown on the field it names', { timeout: 30000 }, async (t) => {
  const { page, errors } = await newPage(t);
  await submitAssetsSample(page, { name: 'invalid', numPoints: -1 });
  const field = page.locator('[data-field="config.num_points"]');
  await page.waitForSelector('[data-field="config.num_points"].invalid', { timeout: 10000 });
  assert.equal(await field.locator('input').getAttribute('aria-invalid'), 'true');
  const message = await field.locator('.field-error').textContent();
  assert.match(message, /num_points|>= ?1|-1/, `the message names the problem: ${message}`);
  assert.ok(await page.locator('.banner.error').isVisible(), 'a banner says the submission failed');
  assert.equal(await page.locator('.field.invalid').count(), 1, 'only that field is marked');
  assert.match(page.url(), /#\/submit/, 'the page stays on the form');

  // a nested field path (config.optimizer.lr) lands on the nested field
  const kinds = await (await page.request.get(new URL('/api/kinds', server.url).href)).json();
  const nested = kinds.find((k) => k.schema?.properties?.optimizer?.properties?.lr);
  if (nested) {
    await page.goto(`#/submit?kind=${encodeURIComponent(nested.kind)}`);
    const lr = page.locator('[data-field="config.optimizer.lr"] input');
    await lr.waitFor();
    await lr.fill('0');
    await page.click('#submit-button');
    await page.waitForSelector('[data-field="config.optimizer.lr"].invalid', { timeout: 10000 });
    assert.equal(await page.locator('.field.invalid').count(), 1);
  }
  assert.deepEqual(errors, []);
});

// A run long enough to cancel: 100 epochs of the tiny encoder.train on the real server (about
// 40 s if left alone), the mock's fake encoder.train otherwise.
const LONG_SPEC = REAL
  ? { ...TRAIN_SPEC, name: 'browser long run', config: { ...TRAIN_SPEC.config, epochs: 100, eval: { ...TRAIN_SPEC.config.eval, every_epochs: 0 } } }
  : { kind: 'encoder.train', name: 'browser long run', config: {} };
// The finished run the overlay test adds: the tiny training run on the real server (4 loss
// points), the assets.sample run on the mock (12 points, read in pages of 5 rows).
const OVERLAY = REAL ? { text: 'browser tiny train · encoder.train · succeeded', points: '4' } : { text: 'assets.sample · succeeded', points: '12' };

/** Submits `spec` through the raw JSON editor; returns the spec the editor started with. */
async function submitJson(page, spec) {
  await page.goto(`#/submit?kind=${encodeURIComponent(spec.kind)}`);
  await page.waitForSelector(`#submit-kind option[value="${spec.kind}"]`, { state: 'attached' });
  await page.locator('.schema-form .field').first().waitFor();
  await page.click('#toggle-json');
  const editor = page.locator('#submit-json');
  const initial = JSON.parse(await editor.inputValue());
  await editor.fill(JSON.stringify(spec, null, 2));
  await page.click('#submit-button');
  await page.waitForURL(/#\/jobs\/[^/]+$/, { timeout: 10000 });
  return initial;
}

test('cancel, resume, overlay another run, delete', { timeout: 60000 }, async (t) => {
  const kinds = await (await fetch(new URL('/api/kinds', server.url))).json();
  if (!kinds.some((k) => k.kind === 'encoder.train')) return t.skip('the server has no encoder.train');
  const { page, errors } = await newPage(t);
  await submitJson(page, LONG_SPEC);
  await page.waitForSelector('.job-state .badge.state-running', { timeout: 15000 });
  await page.waitForFunction(() => Number(document.querySelector('.chart[data-metric="loss"]')?.dataset.points) > 2, null, { timeout: 20000 });
  await page.click('#job-cancel');
  await page.waitForSelector('.job-state .badge.state-cancelled', { timeout: 15000 });
  // a fresh page of the cancelled job (history over REST, no stream), then resume: the stream
  // that opens replays the old `cancelled` state yet stays open, and the curves grow again
  await page.reload();
  await page.waitForSelector('.job-state .badge.state-cancelled', { timeout: 10000 });
  const atCancel = Number(await page.locator('.chart[data-metric="loss"]').getAttribute('data-points'));
  assert.ok(atCancel > 2, `history after a reload: ${atCancel} points`);
  assert.ok(await page.locator('#job-resume').isVisible());
  await page.click('#job-resume');
  await page.waitForSelector('.job-state .badge.state-running', { timeout: 15000 });
  await page.waitForFunction((n) => Number(document.querySelector('.chart[data-metric="loss"]')?.dataset.points) > n + 2, atCancel, { timeout: 20000 });
  assert.ok(await page.locator('.stream-status.live').count() === 1, 'the stream is live');

  // overlay a finished run: the chart gains its series, with all its points
  const before = await page.locator('.chart[data-metric="loss"] .u-legend .u-series').count();
  await page.locator('#overlay-add').focus();
  const finished = page.locator('#overlay-add option', { hasText: OVERLAY.text }).first();
  await finished.waitFor({ state: 'attached', timeout: 10000 });
  await page.selectOption('#overlay-add', await finished.getAttribute('value'));
  await page.waitForFunction((n) => document.querySelectorAll('.chart[data-metric="loss"] .u-legend .u-series').length > n, before, { timeout: 10000 });
  assert.equal(await page.locator('.chips .chip').count(), 1);
  const overlaid = await page.locator('.chart[data-metric="loss"]').getAttribute('data-run-points');
  assert.equal(overlaid.split(',')[1], OVERLAY.points, `points per run: ${overlaid}`);
  await page.click('#job-cancel');
  await page.waitForSelector('.job-state .badge.state-cancelled', { timeout: 15000 });

  // delete it (after the confirmation): back to the list, without it
  const id = decodeURIComponent(new URL(page.url()).hash.replace('#/jobs/', ''));
  page.once('dialog', (d) => d.accept());
  await page.click('#job-delete');
  await page.waitForURL(/#\/$/, { timeout: 10000 });
  await page.waitForFunction(() => document.querySelector('.status-line')?.textContent.startsWith('Updated'), null, { timeout: 10000 });
  assert.equal(await page.locator(`tr[data-job-id="${id}"]`).count(), 0);
  assert.deepEqual(errors, []);
});

test('a token is asked for once on 401 and sent afterwards', { timeout: 30000 }, async (t) => {
  const secured = REAL ? await startRealServer(['--token', 's3cret']) : await startMockServer({ webDir: DIST, token: 's3cret' });
  t.after(() => secured.close());
  const { page, errors } = await newPage(t, secured.url);
  await page.goto('#/');
  const dialog = page.locator('dialog.token-dialog');
  await dialog.waitFor({ timeout: 10000 });
  assert.equal(await page.locator('dialog.token-dialog').count(), 1, 'a single dialog for all the failed requests');
  await page.fill('#token-input', 's3cret');
  await page.click('dialog.token-dialog button[type=submit]');
  await page.waitForFunction(() => document.querySelector('.status-line')?.textContent.startsWith('Updated'), null, { timeout: 10000 });
  assert.equal(await page.evaluate(() => localStorage.getItem('reorient.token')), 's3cret');
  // the stream (EventSource, token as a query parameter) works too
  await submitAssetsSample(page, { name: 'with token', numPoints: 200 });
  await page.waitForSelector('.job-state .badge.state-succeeded', { timeout: 20000 });
  if (!REAL) await page.waitForFunction(() => Number(document.querySelector('.chart')?.dataset.points) > 0, null, { timeout: 10000 });
  // the frame comes through fetch with the Authorization header
  await page.waitForFunction(() => document.getElementById('frame-image')?.naturalWidth > 0, null, { timeout: 10000 });
  assert.equal(await dialog.count(), 0, 'no second prompt');
  assert.deepEqual(errors, []);
});
