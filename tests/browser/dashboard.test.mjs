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
const VIEWER_BACKGROUND = [0xf3, 0xf4, 0xf6]; // web/src/ui/viewer_base.js

let server; // {url, close()}
let browser;

async function startRealServer(extra = []) {
  const data = fs.mkdtempSync(path.join(os.tmpdir(), 'reorient-browser-'));
  // from the repository's root, as `make run`: the presets' relative paths (models/...) resolve
  const child = spawn(BINARY, ['serve', '--host', '127.0.0.1', '--port', '0', '--data', data, '--web', DIST, ...extra], {
    cwd: REPO,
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
    /** the server's output so far (for failure messages) */
    output: () => output,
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
  // the real server lists the repository's presets (GET /api/presets); the mock reads configs/ too
  server = REAL ? await startRealServer(['--configs', path.join(REPO, 'configs')]) : await startMockServer({ webDir: DIST, speed: 2, metricsPage: 5 });
  browser = await launchBrowser();
});

after(async () => {
  if (browser) await browser.close();
  if (server) await server.close();
});

/** A fresh page that records uncaught page errors (a test fails on any), the console's errors
 * and every response ({status, url}). */
async function newPage(t, base = server.url) {
  const context = await browser.newContext({ viewport: { width: 1280, height: 1100 }, baseURL: base });
  const page = await context.newPage();
  page.setDefaultTimeout(10000);
  const errors = [];
  const consoleErrors = [];
  const responses = [];
  page.on('pageerror', (e) => errors.push(e.message));
  page.on('console', (m) => {
    if (m.type() === 'error') consoleErrors.push(m.text());
  });
  page.on('response', (r) => responses.push({ status: r.status(), url: r.url() }));
  t.after(() => context.close());
  return { page, errors, consoleErrors, responses };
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

  // the real server answers with every problem at once: each lands on its own field
  if (REAL) {
    await page.locator('[data-field="config.seed"] input').fill('-5');
    await page.click('#submit-button');
    await page.waitForSelector('[data-field="config.seed"].invalid', { timeout: 10000 });
    assert.equal(await page.locator('.field.invalid').count(), 2, 'both bad fields are marked');
    assert.ok(await page.locator('[data-field="config.num_points"]').evaluate((el) => el.classList.contains('invalid')));
    assert.match(await page.locator('.banner.error').textContent(), /config\.seed, config\.num_points/);
  }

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

// ---- presets, diagnostics views, the report ----------------------------------------------------

test('a preset from the selector fills the form; the job it submits appears in the list', { timeout: 30000 }, async (t) => {
  const preset = JSON.parse(fs.readFileSync(path.join(REPO, 'configs', 'assets_sample_small.json'), 'utf8'));
  const { page, errors } = await newPage(t);
  await page.goto('#/submit');
  const option = page.locator('#submit-preset option', { hasText: 'assets_sample_small' });
  await option.waitFor({ state: 'attached', timeout: 10000 });
  assert.ok(await page.locator('[data-field="preset"]').isVisible(), 'the preset selector is shown');
  await page.selectOption('#submit-preset', await option.getAttribute('value'));
  assert.equal(await page.inputValue('#submit-kind'), preset.kind);
  assert.equal(await page.inputValue('#submit-name'), preset.name);
  assert.equal(await page.locator('[data-field="config.num_points"] input').inputValue(), String(preset.config.num_points));
  const name = `preset run ${Date.now()}`;
  await page.fill('#submit-name', name);
  await page.click('#submit-button');
  await page.waitForURL(/#\/jobs\/[^/]+$/, { timeout: 10000 });
  const id = decodeURIComponent(new URL(page.url()).hash.replace('#/jobs/', ''));
  await page.goto('#/');
  const row = page.locator(`tr[data-job-id="${id}"]`);
  await row.waitFor({ timeout: 6000 });
  assert.equal(await row.locator('td').nth(1).textContent(), preset.kind);
  assert.equal(await row.locator('.job-name').textContent(), name);
  // the server got the preset's config (the form kept every field)
  const job = await (await apiFetch(`/api/jobs/${id}`)).json();
  assert.equal(job.spec.config.object, preset.config.object);
  assert.deepEqual(job.spec.config.orientation.map((v) => Number(v.toFixed(6))), preset.config.orientation.map((v) => Number(v.toFixed(6))));
  assert.deepEqual(errors, []);
});

// Tiny diagnostics on the analytic embedder (z = scale * vec(R): no network, about a second
// each on the real server): two sweeps at different scales (the report's two columns) and a
// calibration; the other three kinds for the test of every view.
const SWEEP = { max_degrees: 180, step_degrees: 30, resamplings: 1 };
const DIAG_SPECS = {
  sweepA: { kind: 'diagnostics.sweep', name: 'browser sweep analytic', config: { analytic: true, objects: ['peach'], sweep: SWEEP } },
  sweepB: { kind: 'diagnostics.sweep', name: 'browser sweep half scale', config: { analytic: true, analytic_scale: 0.5, label: 'analytic x0.5', objects: ['peach'], sweep: SWEEP } },
  calibration: { kind: 'diagnostics.calibration', name: 'browser calibration', config: { analytic: true, objects: ['peach'], calibration: { pairs: 32, bins: 6 } } },
};
const MORE_SPECS = {
  axisCosine: { kind: 'diagnostics.axis_cosine', name: 'browser axis cosine', config: { analytic: true, objects: ['peach'], axis_cosine: { max_degrees: 180, step_degrees: 30, resamplings: 1 } } },
  tsne: {
    kind: 'diagnostics.tsne', name: 'browser tsne',
    config: REAL
      ? { analytic: true, objects: ['peach'], samples: { max_degrees: 180, step_degrees: 30, resamplings: 2 }, tsne: { perplexity: 5, iterations: 200, exaggeration_iterations: 50, momentum_switch: 50 } }
      : { analytic: true, objects: ['peach'], samples: { max_degrees: 180, step_degrees: 30, resamplings: 2 } },
  },
  symmetry: {
    kind: 'diagnostics.symmetry', name: 'browser symmetry',
    config: REAL
      ? { analytic: true, objects: ['scissors'], symmetry: { max_degrees: 180, step_degrees: 45, resamplings: 1, threshold: 0.4, top_k: 3 }, render_pairs: 1, render_points: 256 }
      : { analytic: true, objects: ['scissors'], symmetry: { max_degrees: 180, step_degrees: 45, resamplings: 1, threshold: 0.4, top_k: 3 }, render_pairs: 1 },
  },
};

/** fetch with a bounded time, retried (3 tries) on network errors; the error names the cause
 * and, on the real server, ends with its last output lines. */
async function apiFetch(pathname, opts = {}) {
  for (let attempt = 1; ; attempt++) {
    try {
      return await fetch(new URL(pathname, server.url), { ...opts, signal: AbortSignal.timeout(5000) });
    } catch (e) {
      if (attempt < 3) {
        await new Promise((r) => setTimeout(r, 300));
        continue;
      }
      const tail = server.output ? `\nserver output:\n${server.output().split('\n').slice(-15).join('\n')}` : '';
      throw new Error(`${opts.method ?? 'GET'} ${pathname}: ${e.message} (${e.cause?.code ?? e.cause?.message ?? e.name})${tail}`);
    }
  }
}

/** Submits the specs over the API (all at once) and waits until every job succeeded; → ids. */
async function runJobs(specs, timeoutMs) {
  // the server runs one job at a time on 2 cores: what earlier tests left running (the preset
  // test's job; a long run of a failed test) would hold the queue
  if (REAL) await cancelActiveJobs(server.url, '');
  const ids = {};
  for (const [key, spec] of Object.entries(specs)) {
    // the key makes a retried POST the same submission
    const headers = { 'Content-Type': 'application/json', 'Idempotency-Key': `browser-${key}-${Date.now()}-${Math.random()}` };
    const r = await apiFetch('/api/jobs', { method: 'POST', headers, body: JSON.stringify(spec) });
    assert.ok(r.ok, `${spec.kind} submitted: ${r.status} ${await r.clone().text()}`);
    ids[key] = String((await r.json()).id);
  }
  const deadline = Date.now() + timeoutMs;
  for (const [key, id] of Object.entries(ids)) {
    for (;;) {
      const job = await (await apiFetch(`/api/jobs/${id}`)).json();
      if (job.state === 'succeeded') break;
      assert.ok(!['failed', 'cancelled', 'interrupted'].includes(job.state), `${key} (job ${id}) ${job.state}: ${job.error}`);
      assert.ok(Date.now() < deadline, `${key} (job ${id}) still ${job.state} after ${timeoutMs} ms`);
      await new Promise((r) => setTimeout(r, 250));
    }
  }
  return ids;
}

let diagJobs = null; // shared by the diagnostics and report tests (created by the first to run)
const diagnosticJobs = () => (diagJobs ??= runJobs(DIAG_SPECS, 40000).catch((e) => {
  diagJobs = null; // the next test tries again
  throw e;
}));

/** The fraction of the element's pixels in clearly saturated colours (the colour map, not the
 * grey background, grid lines and labels). */
async function saturatedFraction(locator) {
  const png = PNG.sync.read(await locator.screenshot({ timeout: 10000 }));
  let n = 0;
  for (let i = 0; i < png.data.length; i += 4) {
    const r = png.data[i];
    const g = png.data[i + 1];
    const b = png.data[i + 2];
    if (Math.max(r, g, b) - Math.min(r, g, b) > 60) n++;
  }
  return n / (png.width * png.height);
}

const diagBlock = (diagnostic) => `#diagnostics .diag[data-diagnostic="${diagnostic}"]`;

test('a finished diagnostics job: the sweep as an interactive 3D surface, the calibration charts', { timeout: 60000 }, async (t) => {
  const ids = await diagnosticJobs();
  const { page, errors } = await newPage(t);
  await page.goto(`#/jobs/${ids.sweepA}`);
  const sweep = diagBlock('rotation_sweep');
  await page.waitForSelector(`${sweep}[data-ready="true"]`, { timeout: 15000 });
  await page.waitForTimeout(300); // one animation frame
  const canvas = page.locator(`${sweep} .surface-view canvas`);
  const xy = await saturatedFraction(canvas);
  assert.ok(xy > 0.03, `the surface is drawn in the colour map (${(xy * 100).toFixed(1)}% of the canvas)`);
  assert.ok(await nonBackgroundFraction(canvas) > xy, 'and differs from the background');
  const labels = await page.locator(`${sweep} .surface-label`).allTextContents();
  for (const want of ['0°', '90°', '180°', 'X rotation (deg)', 'Y rotation (deg)', 'distance']) assert.ok(labels.includes(want), `axis label ${want} in ${labels.join(' | ')}`);
  const bar = page.locator(`${sweep} .color-bar`);
  assert.equal(Number(await bar.getAttribute('data-lo')), 0);
  assert.ok(Math.abs(Number(await bar.getAttribute('data-hi')) - 2 * Math.SQRT2) < 1e-3, 'the colour bar spans 0..2√2 (the analytic embedder)');
  // the other axis pairs
  await page.click(`${sweep} button.segment[data-surface="Y-Z"]`);
  await page.waitForSelector(`${sweep} .diag-sweep[data-surface="Y-Z"]`);
  assert.equal(await page.locator(`${sweep} button.segment[aria-pressed="true"]`).textContent(), 'Y–Z');
  assert.ok((await page.locator(`${sweep} .surface-label`).allTextContents()).includes('Z rotation (deg)'));
  await page.waitForTimeout(300);
  const yz = await saturatedFraction(canvas);
  assert.ok(yz > 0.03, `Y–Z drawn (${(yz * 100).toFixed(1)}%)`);
  // orbit: a drag changes the picture; hovering the surface reads a grid value
  const box = await canvas.boundingBox();
  const before = await canvas.screenshot();
  await page.mouse.move(box.x + box.width / 2, box.y + box.height / 2);
  await page.mouse.down();
  await page.mouse.move(box.x + box.width / 2 + 120, box.y + box.height / 2 + 30, { steps: 4 });
  await page.mouse.up();
  await page.waitForTimeout(300);
  assert.ok(!before.equals(await canvas.screenshot()), 'dragging rotates the view');
  await page.click(`${sweep} button:has-text("Reset view")`);
  let readout = '';
  for (const [fx, fy] of [[0.5, 0.35], [0.5, 0.25], [0.45, 0.45], [0.55, 0.3], [0.5, 0.5]]) {
    await page.mouse.move(box.x + box.width * fx, box.y + box.height * fy);
    await page.waitForTimeout(100);
    readout = await page.locator(`${sweep} .readout`).textContent();
    if (/°.*: \d/.test(readout)) break;
  }
  assert.match(readout, /^Y -?[\d.]+°, Z -?[\d.]+°: [\d.]+/, 'hovering the surface shows its value');

  // the calibration job: scatter, fit, bins, and the numbers
  await page.goto(`#/jobs/${ids.calibration}`);
  const cal = diagBlock('calibration');
  await page.waitForSelector(`${cal}[data-ready="true"]`, { timeout: 15000 });
  const chart = page.locator(`${cal} .plot-chart[data-chart="calibration"]`);
  assert.equal(await chart.getAttribute('data-points'), '32');
  await chart.locator('.uplot canvas').first().waitFor({ timeout: 5000 });
  const legend = await chart.locator('.u-legend .u-series').allTextContents();
  for (const want of ['pairs', 'fit', 'ideal', 'bin mean']) assert.ok(legend.some((l) => l.includes(want)), `legend ${want}: ${legend.join(' | ')}`);
  const stats = Object.fromEntries(await page.locator(`${cal} table.diag-stats tr`).evaluateAll((rows) => rows.map((r) => [r.cells[0].textContent, r.cells[1].textContent])));
  assert.ok(Number(stats['Pearson r']) > 0.9, `Pearson ${stats['Pearson r']}`);
  assert.ok(Number(stats['Spearman ρ']) > 0.9, `Spearman ${stats['Spearman ρ']}`);
  assert.equal(stats.pairs, '32');
  t.diagnostic(`${REAL ? 'real' : 'mock'} server: surface X–Y ${(xy * 100).toFixed(1)}% / Y–Z ${(yz * 100).toFixed(1)}% colour-mapped; readout "${readout}"; calibration Pearson ${stats['Pearson r']}, R² ${stats['R²']}`);
  assert.deepEqual(errors, []);
});

test('the page of a job without frames asks for no frame: no 404, no console error', { timeout: 60000 }, async (t) => {
  const ids = await diagnosticJobs();
  const id = ids.calibration;
  const snaps = await (await apiFetch(`/api/jobs/${id}/snapshots`)).json();
  const hasFrames = snaps.snapshots.some((s) => s.kind === 'frame');
  const { page, errors, consoleErrors, responses } = await newPage(t);
  await page.goto(`#/jobs/${id}`);
  await page.waitForSelector('.job-state .badge.state-succeeded', { timeout: 10000 });
  await page.waitForSelector(`${diagBlock('calibration')}[data-ready="true"]`, { timeout: 15000 });
  await page.waitForFunction(() => (document.getElementById('job-log')?.textContent ?? '').trim().length > 0, null, { timeout: 10000 });
  await page.waitForTimeout(500); // anything still in flight
  const frameRequests = responses.filter((r) => new URL(r.url).pathname.includes('/frames/'));
  if (!hasFrames) assert.deepEqual(frameRequests, [], 'no frame is asked for');
  assert.deepEqual(responses.filter((r) => r.status >= 400), [], 'no request fails');
  assert.deepEqual(consoleErrors, [], 'nothing is logged as an error');
  assert.ok(await page.locator('#frame-image').isHidden(), 'no frame is shown');
  t.diagnostic(`${REAL ? 'real' : 'mock'} server: ${responses.length} responses, ${hasFrames ? 'the job has frames' : 'no frame snapshot, no frame request'}`);
  assert.deepEqual(errors, []);
});

test('the report puts two jobs side by side: selected on the list, opened from a job page', { timeout: 60000 }, async (t) => {
  const ids = await diagnosticJobs();
  const { page, errors } = await newPage(t);
  // tick the two sweeps on the job list, then "Report"
  await page.goto('#/');
  for (const id of [ids.sweepA, ids.sweepB]) {
    const tick = page.locator(`input.select-job[data-job-id="${id}"]`);
    await tick.waitFor({ timeout: 6000 });
    await tick.check();
  }
  assert.ok(await page.locator('#report-selected').isEnabled(), 'two ticked: the report button is enabled');
  await page.click('#report-selected');
  await page.waitForURL(new RegExp(`#/report\\?a=${ids.sweepA}&b=${ids.sweepB}$`), { timeout: 5000 });
  const row = page.locator('.report-row[data-diagnostic="rotation_sweep"][data-object="peach"]');
  for (const side of ['a', 'b']) await row.locator(`.report-cell[data-side="${side}"][data-ready="true"]`).waitFor({ timeout: 15000 });
  await page.waitForTimeout(300);
  const fracs = [];
  for (const side of ['a', 'b']) {
    const f = await saturatedFraction(row.locator(`.report-cell[data-side="${side}"] .surface-view canvas`));
    assert.ok(f > 0.02, `column ${side} draws its surface (${(f * 100).toFixed(1)}%)`);
    fracs.push(f);
  }
  // one colour scale for both: A's range (B is half of it)
  const his = await row.locator('.color-bar').evaluateAll((els) => els.map((e) => Number(e.dataset.hi)));
  assert.equal(his.length, 2);
  assert.ok(Math.abs(his[0] - 2 * Math.SQRT2) < 1e-3 && his[0] === his[1], `shared colour scale: ${his}`);
  // the compare table: both columns and the difference
  const cell = (key, side) => page.locator(`table.compare tr[data-row="rotation_sweep:peach"][data-key="${key}"] td[data-side="${side}"]`).textContent();
  assert.equal(Number(await cell('X-Y.max', 'a')).toFixed(3), (2 * Math.SQRT2).toFixed(3));
  assert.equal(Number(await cell('X-Y.max', 'b')).toFixed(3), Math.SQRT2.toFixed(3));
  // linked views: choosing Z–X in A switches B too
  await row.locator('.report-cell[data-side="a"] button.segment[data-surface="Z-X"]').click();
  await row.locator('.report-cell[data-side="b"] .diag-sweep[data-surface="Z-X"]').waitFor({ timeout: 3000 });
  // own scales on demand
  await row.locator('input.shared-scale').uncheck();
  await page.waitForFunction(() => {
    const bars = [...document.querySelectorAll('.report-row[data-diagnostic="rotation_sweep"] .color-bar')];
    return bars.length === 2 && Number(bars[1].dataset.hi) < Number(bars[0].dataset.hi);
  }, null, { timeout: 5000 });

  // from the calibration job's page: a report with the second sweep; each column has its own
  await page.goto(`#/jobs/${ids.calibration}`);
  await page.waitForSelector(`${diagBlock('calibration')}[data-ready="true"]`, { timeout: 15000 });
  const choice = page.locator('#report-with option', { hasText: DIAG_SPECS.sweepB.name });
  await choice.waitFor({ state: 'attached', timeout: 10000 });
  await page.selectOption('#report-with', await choice.getAttribute('value'));
  await page.waitForURL(new RegExp(`#/report\\?a=${ids.calibration}&b=${ids.sweepB}$`), { timeout: 5000 });
  const calRow = page.locator('.report-row[data-diagnostic="calibration"]');
  await calRow.locator('.report-cell[data-side="a"][data-ready="true"] .plot-chart[data-points="32"]').waitFor({ timeout: 15000 });
  assert.match(await calRow.locator('.report-cell[data-side="b"] .empty').textContent(), /B has no Calibration of peach/);
  await page.locator('.report-row[data-diagnostic="rotation_sweep"] .report-cell[data-side="b"][data-ready="true"] canvas').waitFor({ timeout: 15000 });
  const heads = await page.locator('.report-head').allTextContents();
  assert.ok(heads[0].includes(DIAG_SPECS.calibration.name) && heads[1].includes(DIAG_SPECS.sweepB.name), `column heads: ${heads.join(' | ')}`);
  const pearson = await page.locator('table.compare tr[data-row="calibration:peach"][data-key="pearson"] td[data-side="a"]').textContent();
  assert.ok(Number(pearson) > 0.9, `the compare table has the calibration's Pearson r (${pearson})`);
  t.diagnostic(`${REAL ? 'real' : 'mock'} server: report columns ${fracs.map((f) => `${(f * 100).toFixed(1)}%`).join(' / ')} colour-mapped, shared hi ${his[0].toFixed(4)}`);
  assert.deepEqual(errors, []);
});

test('every diagnostic view: axis-delta cosine charts, t-SNE scatter, symmetry table and renders', { timeout: 45000 }, async (t) => {
  const ids = await runJobs(MORE_SPECS, 30000);
  const { page, errors } = await newPage(t);
  await page.goto(`#/jobs/${ids.axisCosine}`);
  const ac = diagBlock('axis_delta_cosine');
  await page.waitForSelector(`${ac}[data-ready="true"]`, { timeout: 15000 });
  const charts = await page.locator(`${ac} .plot-chart`).evaluateAll((els) => els.map((e) => `${e.dataset.chart}:${e.dataset.points}`));
  assert.deepEqual(charts, ['axis_cosine_cross:6', 'axis_cosine_same:5', 'axis_cosine_norm:6']);
  assert.equal(await page.locator(`${ac} .plot-chart .uplot`).count(), 3);

  await page.goto(`#/jobs/${ids.tsne}`);
  const ts = diagBlock('rotation_tsne');
  await page.waitForSelector(`${ts}[data-ready="true"]`, { timeout: 15000 });
  const view = page.locator(`${ts} .diag-tsne`);
  const n = Number(await view.getAttribute('data-points'));
  assert.equal(n, 3 * 7 * 2, 'three axes x 7 angles x 2 resamplings');
  const drawn = await saturatedFraction(page.locator(`${ts} canvas.tsne-canvas`));
  assert.ok(drawn > 0.002, `t-SNE markers drawn (${(drawn * 100).toFixed(2)}%)`);
  await page.locator(`${ts} input[data-axis="Y"]`).uncheck();
  await page.waitForFunction((want) => document.querySelector('.diag-tsne')?.dataset.visible === String(want), n - 14, { timeout: 3000 });
  await page.selectOption(`${ts} select.tsne-color`, 'axis');
  assert.ok(await page.locator(`${ts} .color-bar`).isHidden(), 'no angle colour bar when coloured by axis');

  await page.goto(`#/jobs/${ids.symmetry}`);
  const sy = diagBlock('symmetry_stress');
  await page.waitForSelector(`${sy}[data-ready="true"]`, { timeout: 15000 });
  const rows = await page.locator(`${sy} table.symmetry-pairs tbody tr`).count();
  assert.ok(rows >= 1 && rows <= 3, `top pairs listed (${rows})`);
  await page.waitForFunction((sel) => document.querySelector(`${sel} .symmetry-render img`)?.naturalWidth > 0, sy, { timeout: 10000 });
  t.diagnostic(`${REAL ? 'real' : 'mock'} server: ${charts.join(' ')}; t-SNE ${n} points; symmetry ${rows} pairs with a render`);
  assert.deepEqual(errors, []);
});

// ---- a vision policy's evaluation (the mock's policy.eval) --------------------------------------
// What the engine's policy.eval and sim.rollout of a vision policy are to publish: per step the
// clouds `obs_<object>_current` and `obs_<object>_goal`, the metrics `latent_distance` and
// `geodesic_distance`; frames only when rendering. The real server's policy.eval does not yet,
// so with REORIENT_BINARY these run against a mock started beside the real server.
let visionMock = null;
after(async () => {
  if (visionMock) await visionMock.close();
});

/** The server of the vision tests (the mock) and a fetch of its API. */
async function visionServer() {
  const srv = REAL ? (visionMock ??= await startMockServer({ webDir: DIST, speed: 2 })) : server;
  const api = (pathname, opts = {}) => (REAL ? fetch(new URL(pathname, srv.url), { ...opts, signal: AbortSignal.timeout(5000) }) : apiFetch(pathname, opts));
  return { url: srv.url, api };
}

/** Submits `spec` over the API without waiting for it; → its id. */
async function submitApi(api, spec) {
  const headers = { 'Content-Type': 'application/json', 'Idempotency-Key': `browser-${Date.now()}-${Math.random()}` };
  const r = await api('/api/jobs', { method: 'POST', headers, body: JSON.stringify(spec) });
  assert.ok(r.ok, `${spec.kind} submitted: ${r.status} ${await r.clone().text()}`);
  return String((await r.json()).id);
}

const failed = (responses) => responses.filter((r) => r.status >= 400).map((r) => `${r.status} ${new URL(r.url).pathname}${new URL(r.url).search}`);

test('a live job with clouds and no frames asks for no frame: no 404, no console error', { timeout: 45000 }, async (t) => {
  const vision = await visionServer();
  const id = await submitApi(vision.api, { kind: 'policy.eval', name: 'browser eval without frames', config: { steps: 48, num_points: 400 } });
  const { page, errors, consoleErrors, responses } = await newPage(t, vision.url);
  await page.goto(`#/jobs/${id}`);
  await page.waitForSelector('#cloud-view[data-points]', { timeout: 15000 });
  await page.waitForSelector('.job-state .badge.state-succeeded', { timeout: 30000 });
  await page.waitForFunction(() => (document.getElementById('job-log')?.textContent ?? '').includes('done'), null, { timeout: 10000 });
  await page.waitForTimeout(500); // the end's reads (artifacts, log, frame refresh) settle
  const snaps = await (await vision.api(`/api/jobs/${id}/snapshots?limit=1000`)).json();
  assert.ok(snaps.snapshots.some((s) => s.kind === 'cloud'), 'the job published clouds');
  assert.ok(!snaps.snapshots.some((s) => s.kind === 'frame'), 'and no frame');
  const frameRequests = responses.filter((r) => new URL(r.url).pathname.includes('/frames/'));
  assert.deepEqual(frameRequests, [], 'no frame is asked for');
  assert.deepEqual(failed(responses), [], 'no request fails');
  assert.deepEqual(consoleErrors, [], 'nothing is logged as an error');
  assert.ok(await page.locator('#frame-image').isHidden(), 'no frame is shown');
  assert.ok(await page.locator('section[aria-labelledby="frame-h"]').isHidden(), 'the frame panel stays hidden');
  t.diagnostic(`mock server${REAL ? ' beside the real one' : ''}: ${responses.length} responses, ${snaps.snapshots.length} cloud snapshots, no frame request`);
  assert.deepEqual(errors, []);
});

test('a frame is asked for once a snapshot announces it, by that snapshot\'s name', { timeout: 45000 }, async (t) => {
  const vision = await visionServer();
  // the first frame at step 20 (2.5 s at the tests' speed): the page is open before it
  const id = await submitApi(vision.api, { kind: 'policy.eval', name: 'browser eval with frames', config: { steps: 40, num_points: 300, frames_from_step: 20 } });
  const { page, errors, consoleErrors, responses } = await newPage(t, vision.url);
  await page.goto(`#/jobs/${id}`);
  await page.waitForSelector('#cloud-view[data-points]', { timeout: 15000 });
  await page.waitForFunction(() => document.getElementById('frame-image')?.naturalWidth > 0, null, { timeout: 20000 });
  assert.ok(await page.locator('section[aria-labelledby="frame-h"]').isVisible(), 'the frame panel is shown');
  await page.waitForSelector('.job-state .badge.state-succeeded', { timeout: 20000 });
  await page.waitForTimeout(500);
  // after the end the newest frame is shown (the frame of step 40)
  const snaps = await (await vision.api(`/api/jobs/${id}/snapshots?kind=frame&limit=1`)).json();
  const newest = snaps.snapshots[0];
  assert.equal(newest.step, 40);
  await page.waitForFunction((sid) => document.getElementById('frame-image')?.dataset.sid === sid, String(newest.sid), { timeout: 5000 });
  assert.match(await page.locator('section[aria-labelledby="frame-h"] .caption').textContent(), /eval_camera · step 40/);
  const frameRequests = responses.filter((r) => new URL(r.url).pathname.endsWith('/frames/latest'));
  assert.ok(frameRequests.length >= 1, 'the frame was fetched');
  for (const r of frameRequests) assert.equal(new URL(r.url).searchParams.get('name'), 'eval_camera', `asked by name: ${r.url}`);
  // the mock answers 404 to frames/latest until the first frame: none means none was asked early
  assert.deepEqual(failed(responses), [], 'no request fails');
  assert.deepEqual(consoleErrors, [], 'nothing is logged as an error');
  t.diagnostic(`mock server${REAL ? ' beside the real one' : ''}: ${frameRequests.length} frame requests, newest frame sid ${newest.sid}`);
  assert.deepEqual(errors, []);
});

test('a current/goal cloud pair side by side: two viewers, one camera, updated live; other clouds as before', { timeout: 60000 }, async (t) => {
  const vision = await visionServer();
  const id = await submitApi(vision.api, { kind: 'policy.eval', name: 'browser eval pair', config: { object: 'rubiks_cube', steps: 2000, num_points: 1500 } });
  const { page, errors, consoleErrors, responses } = await newPage(t, vision.url);
  await page.goto(`#/jobs/${id}`);
  const pair = page.locator('#cloud-pair[data-base="obs_rubiks_cube"]');
  await pair.waitFor({ timeout: 15000 });
  const cur = page.locator('#cloud-view-current');
  const goal = page.locator('#cloud-view-goal');
  await page.waitForSelector('#cloud-view-current[data-points] canvas', { timeout: 10000 });
  await page.waitForSelector('#cloud-view-goal[data-points] canvas', { timeout: 10000 });
  assert.equal(await cur.getAttribute('data-name'), 'obs_rubiks_cube_current');
  assert.equal(await goal.getAttribute('data-name'), 'obs_rubiks_cube_goal');
  assert.deepEqual(await pair.locator('figcaption.cloud-role').allTextContents(), ['current', 'goal'], 'labelled current and goal');
  assert.equal(await pair.locator('.cloud-pair-title').textContent(), 'obs_rubiks_cube');

  // side by side, the same size
  const [bc, bg] = [await cur.boundingBox(), await goal.boundingBox()];
  assert.ok(Math.abs(bc.y - bg.y) < 1 && bc.x + bc.width <= bg.x, `side by side: ${JSON.stringify([bc, bg])}`);
  assert.ok(Math.abs(bc.width - bg.width) < 2 && Math.abs(bc.height - bg.height) < 2, 'of one size');
  await page.waitForTimeout(300); // a frame after the last cloud
  const fc = await nonBackgroundFraction(cur.locator('canvas'));
  const fg = await nonBackgroundFraction(goal.locator('canvas'));
  assert.ok(fc > 0.01 && fg > 0.01, `both viewers draw their cloud (${(fc * 100).toFixed(1)}% / ${(fg * 100).toFixed(1)}% of pixels)`);
  const camera = async () => [await cur.getAttribute('data-camera'), await goal.getAttribute('data-camera')];
  const [c0, g0] = await camera();
  assert.ok(c0 && c0 === g0, `one camera for both: ${c0} / ${g0}`);

  // live: both halves move on to later steps
  const steps = async () => [Number(await cur.getAttribute('data-step')), Number(await goal.getAttribute('data-step'))];
  const [s0c, s0g] = await steps();
  await page.waitForFunction(([a, b]) => Number(document.getElementById('cloud-view-current').dataset.step) > a
    && Number(document.getElementById('cloud-view-goal').dataset.step) > b, [s0c, s0g], { timeout: 10000 });
  const [s1c, s1g] = await steps();

  // dragging one view turns both
  const goalBefore = await goal.locator('canvas').screenshot();
  await page.mouse.move(bc.x + bc.width / 2, bc.y + bc.height / 2);
  await page.mouse.down();
  await page.mouse.move(bc.x + bc.width / 2 + 110, bc.y + bc.height / 2 + 25, { steps: 4 });
  await page.mouse.up();
  await page.waitForFunction((before) => {
    const c = document.getElementById('cloud-view-current').dataset.camera;
    return c !== before && c === document.getElementById('cloud-view-goal').dataset.camera;
  }, c0, { timeout: 5000 });
  await page.waitForTimeout(200);
  assert.ok(!goalBefore.equals(await goal.locator('canvas').screenshot()), 'the goal view turned with the current one');
  await page.click('.cloud-panel button:has-text("Reset view")');
  await page.waitForFunction(() => {
    const c = document.getElementById('cloud-view-current').dataset.camera;
    return c === document.getElementById('cloud-view-goal').dataset.camera;
  }, null, { timeout: 5000 });

  // the job's other cloud keeps its own viewer and selector, without the pair's halves
  await page.waitForSelector('#cloud-view[data-name="scene"][data-points] canvas', { timeout: 10000 });
  const names = await page.locator('#cloud-name option').evaluateAll((os) => os.map((o) => o.value));
  assert.deepEqual(names, ['', 'scene']);
  await page.waitForTimeout(300);
  const fs1 = await nonBackgroundFraction(page.locator('#cloud-view canvas'));
  assert.ok(fs1 > 0.005, `the single viewer draws the scene (${(fs1 * 100).toFixed(1)}%)`);

  await page.click('#job-cancel');
  await page.waitForSelector('.job-state .badge.state-cancelled', { timeout: 10000 });
  assert.deepEqual(failed(responses), [], 'no request fails');
  assert.deepEqual(consoleErrors, [], 'nothing is logged as an error');
  t.diagnostic(`mock server${REAL ? ' beside the real one' : ''}: pair at steps ${s0c}/${s0g} then ${s1c}/${s1g}; ${(fc * 100).toFixed(1)}% / ${(fg * 100).toFixed(1)}% non-background; camera ${c0}`);
  assert.deepEqual(errors, []);
});

test('latent_distance and geodesic_distance in one chart, besides their own charts', { timeout: 45000 }, async (t) => {
  const vision = await visionServer();
  const id = await submitApi(vision.api, { kind: 'policy.eval', name: 'browser eval distances', config: { steps: 40, num_points: 200 } });
  const { page, errors, consoleErrors, responses } = await newPage(t, vision.url);
  await page.goto(`#/jobs/${id}`);
  const group = page.locator('.chart[data-group="latent_distance+geodesic_distance"]');
  await group.waitFor({ timeout: 15000 });
  await page.waitForSelector('.job-state .badge.state-succeeded', { timeout: 30000 });
  // every step of both metrics, in one uPlot with a legend entry per line and an axis each
  await page.waitForFunction(() => document.querySelector('.chart[data-group]')?.dataset.runPoints === '40,40', null, { timeout: 5000 });
  assert.equal(await page.locator('.chart[data-group]').count(), 1, 'one combined chart');
  assert.equal(await group.locator('figcaption').textContent(), 'latent_distance vs geodesic_distance');
  assert.equal(await group.locator('.uplot').count(), 1, 'one chart');
  const legend = (await group.locator('.u-legend .u-series').allTextContents()).map((l) => l.trim());
  for (const want of ['latent_distance', 'geodesic_distance']) assert.ok(legend.some((l) => l.startsWith(want)), `legend ${want}: ${legend.join(' | ')}`);
  assert.equal(await group.getAttribute('data-axes'), 'latent_distance|geodesic_distance (rad)', 'a y axis each');
  assert.equal(await group.locator('.u-axis').count(), 3, 'x and two y axes');
  // both lines are drawn: pixels of either colour (web/src/ui/chart.js RUN_COLORS[0], [1])
  const png = PNG.sync.read(await group.locator('.uplot canvas').first().screenshot());
  const near = (rgb) => {
    let n = 0;
    for (let i = 0; i < png.data.length; i += 4) if (Math.abs(png.data[i] - rgb[0]) + Math.abs(png.data[i + 1] - rgb[1]) + Math.abs(png.data[i + 2] - rgb[2]) < 40) n++;
    return n;
  };
  const [blue, orange] = [near([0x1f, 0x6f, 0xeb]), near([0xd9, 0x48, 0x0f])];
  assert.ok(blue > 50 && orange > 50, `both lines drawn (${blue} blue, ${orange} orange pixels)`);
  // the usual one chart per metric stays
  const own = await page.locator('.chart[data-metric]').evaluateAll((els) => els.map((e) => `${e.dataset.metric}:${e.dataset.points}`));
  assert.deepEqual(own, ['geodesic_distance:40', 'latent_distance:40', 'reward:40']);
  assert.deepEqual(failed(responses), []);
  assert.deepEqual(consoleErrors, []);
  t.diagnostic(`mock server${REAL ? ' beside the real one' : ''}: combined chart ${legend.join(' | ')}; ${blue} / ${orange} line pixels; charts ${own.join(' ')}`);
  assert.deepEqual(errors, []);
});

// ---- a live session (sim.interactive, docs/interactive_contract.md) ------------------------------
// The session panel of the job page: the live view (frames/latest?name=live in a loop with
// If-None-Match), the goal gizmo (three.js TransformControls), typed goals, the session's
// controls and readouts, the control token. The panel exposes what these tests read and the
// gizmo's ring positions in window.__reorientSession (web/src/ui/session_panel.js). On the real
// server the session runs the preset configs/sim_interactive_teacher_small.json: the shipped
// small teacher, trained on goals 0.2-0.4 rad about the world z axis (the palm normal) from the
// current orientation, success within 0.1 rad. Waits are bounded; no wall-clock time is asserted.

const SESSION_PRESET = 'sim_interactive_teacher_small';
const SESSION_PRESET_FILE = path.join(REPO, 'configs', `${SESSION_PRESET}.json`);
const SUCCESS_RAD = 0.1;

/** The spec of a session for these tests, or null when the server cannot run one. */
async function sessionSpec() {
  const kinds = await (await apiFetch('/api/kinds')).json();
  if (!kinds.some((k) => k.kind === 'sim.interactive')) return null;
  if (!REAL) return { kind: 'sim.interactive', name: 'browser session', config: { frame_rate: 15, cloud_rate: 2 } };
  if (!fs.existsSync(SESSION_PRESET_FILE)) return null;
  const preset = JSON.parse(fs.readFileSync(SESSION_PRESET_FILE, 'utf8'));
  return { ...preset, name: 'browser session' };
}

/** Submits a session over the API (the browser does not see the answer): → {id, token}. */
async function submitSession(spec) {
  if (REAL) await cancelActiveJobs(server.url, ''); // one job at a time on 2 cores
  const headers = { 'Content-Type': 'application/json', 'Idempotency-Key': `browser-session-${Date.now()}-${Math.random()}` };
  const r = await apiFetch('/api/jobs', { method: 'POST', headers, body: JSON.stringify(spec) });
  assert.ok(r.ok, `the session was submitted: ${r.status} ${await r.clone().text()}`);
  const created = await r.json();
  assert.match(String(created.control_token), /^[0-9a-f]{32}$/, 'the submission answers with a control token');
  return { id: String(created.id), token: created.control_token };
}

/** Page listeners for a session test: the frame requests waiting for their answer (the most at
 * once; a request is answered at its response: the next one is made after its body was read,
 * and Chromium reports a fetch's 304 as an aborted request, sometimes after the next one began)
 * and the control POSTs, and the console errors that are not a refused control's failed request. */
function watchSession(page) {
  const w = { frameRequests: 0, frame304: 0, maxInFlight: 0, controlPosts: 0, consoleErrors: [] };
  const waiting = new Set();
  const isFrame = (r) => new URL(r.url()).pathname.endsWith('/frames/latest');
  page.on('request', (r) => {
    if (isFrame(r)) {
      w.frameRequests++;
      waiting.add(r);
      w.maxInFlight = Math.max(w.maxInFlight, waiting.size);
    } else if (r.method() === 'POST' && new URL(r.url()).pathname.endsWith('/controls')) {
      w.controlPosts++;
    }
  });
  page.on('requestfailed', (r) => waiting.delete(r));
  page.on('response', (r) => {
    if (!isFrame(r)) return;
    waiting.delete(r.request());
    if (r.status() === 304) w.frame304++;
  });
  page.on('console', (m) => {
    // a refused control (422/401/403/409) is a failed request Chromium reports on the console
    if (m.type() === 'error' && !(/Failed to load resource/.test(m.text()) && /\/controls$/.test(m.location()?.url ?? ''))) w.consoleErrors.push(m.text());
  });
  return w;
}

const hookValue = (page, fn, arg) => page.evaluate(fn, arg);

/** Waits until the live view has drawn `n` more frames than now (a frame count), bounded. */
async function waitForFrames(page, n, timeout = 30000) {
  const now = await hookValue(page, () => window.__reorientSession?.framesShown ?? 0);
  await page.waitForFunction((want) => (window.__reorientSession?.framesShown ?? 0) >= want, now + n, { timeout });
}

/** Waits until the control with record index `i` of __reorientSession.controls has its latency. */
async function waitForLatency(page, i, timeout = 15000) {
  await page.waitForFunction((k) => {
    const c = window.__reorientSession.controls[k];
    return c && (c.latency !== null || (typeof c.status === 'number' && c.status !== 202));
  }, i, { timeout });
  const c = await hookValue(page, (k) => window.__reorientSession.controls[k], i);
  assert.equal(c.status, 202, `control ${JSON.stringify(c.body)} accepted: ${c.status} ${c.detail}`);
  assert.ok(Number.isInteger(c.appliedTick), 'and applied (control_applied)');
  assert.ok(c.latency > 0, 'its latency measured');
  return c;
}

/** Drags the gizmo's ring `axis` with the mouse until the goal has turned `target` rad (or
 * the mouse went 300 px): → the angle turned. The press must grab the ring. */
async function dragRing(page, axis, target) {
  await page.locator('#session-gizmo canvas').scrollIntoViewIfNeeded();
  await page.waitForFunction((a) => window.__reorientSession?.gizmo.ready() && window.__reorientSession.gizmo.ringPoint(a) !== null, axis, { timeout: 10000 });
  const p = await hookValue(page, (a) => window.__reorientSession.gizmo.ringPoint(a), axis);
  await page.mouse.move(p.x - 1, p.y);
  await page.mouse.move(p.x, p.y); // a hover: TransformControls picks the ring under the pointer
  await page.mouse.down();
  assert.ok(await hookValue(page, () => window.__reorientSession.gizmo.dragging()), `the press at ${p.x.toFixed(1)}, ${p.y.toFixed(1)} grabbed the ${axis} ring`);
  let angle = 0;
  for (let dx = 1; dx <= 300 && angle < target; dx++) {
    await page.mouse.move(p.x + dx, p.y);
    angle = (await hookValue(page, () => window.__reorientSession.gizmo.dragAngle())) ?? 0;
  }
  await page.mouse.up();
  return angle;
}

/** The readout `name` of the panel as a number (its data-value), NaN before one is shown. */
const readout = (page, name) => page.locator(`#session-readouts dd[data-readout="${name}"]`).getAttribute('data-value').then(Number);

/** Cancels the session from the header; the panel says it ended and disables the controls; a
 * control sent then (as the panel sends them) is refused with 409, shown under the session's
 * buttons; the live view stops asking for frames. */
async function endSession(page, w) {
  await page.click('#job-cancel');
  await page.waitForSelector('.job-state .badge.state-cancelled', { timeout: 30000 });
  await page.waitForSelector('#session[data-access="ended"]', { timeout: 10000 });
  assert.ok(await page.locator('#session-send-axis').isDisabled(), 'the controls are disabled');
  assert.match(await page.locator('#session-access-text').textContent(), /session ended \(cancelled\)/);
  const rec = await hookValue(page, () => window.__reorientSession.send({ action: 'pause' }));
  assert.equal(rec.status, 409, `a control to the ended session: ${rec.status} ${rec.detail}`);
  const msg = page.locator('#session-msg-session');
  assert.equal(await msg.getAttribute('data-status'), '409');
  assert.match(await msg.textContent(), /409/);
  if (!REAL) assert.match(await msg.textContent(), /already ended \(cancelled\)/);
  // the loop read the last frame once the job had ended, and asks no more
  await page.waitForTimeout(1000);
  const before = w.frameRequests;
  await page.waitForTimeout(1500);
  assert.equal(w.frameRequests, before, 'no frame request once the session ended');
}

test('a live session: live frames, view only without the token, a pasted token, bad inputs, a goal, the 409 once it ended', { timeout: REAL ? 150000 : 60000 }, async (t) => {
  const spec = await sessionSpec();
  if (!spec) return t.skip(REAL ? `the server has no sim.interactive or there is no ${SESSION_PRESET_FILE}` : 'the mock has no sim.interactive');
  const { id, token } = await submitSession(spec);
  const { page, errors } = await newPage(t);
  const w = watchSession(page);
  await page.goto(`#/jobs/${id}`);

  // view only: this tab never saw the submission's answer
  await page.waitForSelector('#session[data-access="view-only"]', { timeout: 10000 });
  assert.ok(await page.locator('#session-send-axis').isDisabled() && await page.locator('#session-pause').isDisabled(), 'view only: the controls are disabled');
  assert.match(await page.locator('#session-access-text').textContent(), /^View only: .*control token/);
  assert.ok(await page.locator('#session-token-form').isVisible(), 'a field to paste the token');
  assert.equal(await hookValue(page, () => window.__reorientSession.canControl), false);

  // live frames, one request at a time, unchanged frames answered 304
  await page.waitForFunction(() => window.__reorientSession?.framesShown >= 5, null, { timeout: REAL ? 90000 : 15000 });
  const step0 = await hookValue(page, () => window.__reorientSession.lastStep);
  await waitForFrames(page, 5);
  const step1 = await hookValue(page, () => window.__reorientSession.lastStep);
  assert.ok(step1 > step0, `the frames move on (step ${step0} then ${step1})`);
  // read together: the live server draws a new frame every ~70 ms
  const [shownStep, lastStep] = await hookValue(page, () => [document.querySelector('#session-frame').dataset.step, String(window.__reorientSession.lastStep)]);
  assert.equal(shownStep, lastStep, 'the frame shown is the last one recorded');
  const frame = await page.locator('#session-frame').evaluate((c) => [c.width, c.height]);
  assert.ok(frame[0] > 0 && frame[1] > 0, `the frame is drawn (${frame.join('x')})`);
  assert.ok(w.maxInFlight <= 1, `never more than one frame request at a time (${w.maxInFlight})`);
  await page.waitForSelector('#session-readouts dd[data-readout="rot_dist"][data-value]', { timeout: 10000 });
  assert.match(await page.locator('#session-readouts dd[data-readout="rot_dist"]').textContent(), /^\d+\.\d{3} rad \(\d+\.\d°\)$/);
  if (!REAL) {
    // the clouds live_current / live_goal as the cloud panel's pair
    await page.waitForSelector('#cloud-pair[data-base="live"] #cloud-view-current[data-points]', { timeout: 10000 });
    await page.waitForSelector('#cloud-pair[data-base="live"] #cloud-view-goal[data-points]', { timeout: 10000 });
  }

  // a wrong token: refused (403), back to view only; then the right one
  await page.fill('#session-token', '0'.repeat(32));
  await page.click('#session-token-use');
  assert.ok(await page.locator('#session-reset').isEnabled(), 'a pasted token enables the controls');
  await page.click('#session-reset');
  await page.waitForSelector('#session-msg-session[data-status="403"]', { timeout: 10000 });
  await page.waitForSelector('#session[data-access="view-only"]', { timeout: 5000 });
  assert.match(await page.locator('#session-access-text').textContent(), /refused this tab's control token \(403/);
  await page.fill('#session-token', token);
  await page.click('#session-token-use');
  await page.waitForSelector('#session[data-access="control"]', { timeout: 5000 });
  assert.equal(await page.evaluate((k) => sessionStorage.getItem(k), `reorient.control.${id}`), token, 'the token is kept for the tab');

  // bad inputs: a message next to the control, nothing sent
  const posts = w.controlPosts;
  const expectMessage = async (slot, pattern) => {
    const msg = page.locator(`#session-msg-${slot}`);
    await page.waitForFunction((s) => document.getElementById(`session-msg-${s}`).dataset.status === 'invalid', slot, { timeout: 3000 });
    assert.match(await msg.textContent(), pattern);
  };
  for (const [c, v] of [['x', '0'], ['y', '0'], ['z', '0']]) await page.fill(`#session-axis-${c}`, v);
  await page.click('#session-send-axis');
  await expectMessage('axis', /axis is zero/);
  await page.fill('#session-axis-z', '1');
  await page.fill('#session-angle', 'abc');
  await page.click('#session-send-axis');
  await expectMessage('axis', /angle: "abc" is not a number/);
  await page.fill('#session-angle', '1e999');
  await page.click('#session-send-axis');
  await expectMessage('axis', /angle: 1e999 is not a finite number/);
  for (const c of ['w', 'x', 'y', 'z']) await page.fill(`#session-quat-${c}`, '0');
  await page.click('#session-send-quat');
  await expectMessage('quaternion', /quaternion is zero/);
  await page.fill('#session-quat-y', 'NaN');
  await page.click('#session-send-quat');
  await expectMessage('quaternion', /quaternion y: NaN is not a finite number/);
  assert.equal(w.controlPosts, posts, 'no invalid control was sent');

  // the server's 422: a quaternion of norm 3 (the client leaves the norm to the server)
  await page.fill('#session-quat-w', '3');
  await page.fill('#session-quat-y', '0');
  await page.click('#session-send-quat');
  await page.waitForSelector('#session-msg-quaternion[data-status="422"]', { timeout: 10000 });
  assert.equal(await page.locator('#session-msg-quaternion').getAttribute('data-field'), 'quaternion', 'the 422 names the quaternion');
  const detail = await page.locator('#session-msg-quaternion').textContent();
  assert.match(detail, /refused \(422/);
  if (!REAL) assert.match(detail, /norm 3\.000 is outside \[0\.5, 2\]/);

  // a valid goal: 0.3 rad about world z from the current orientation, applied, its latency shown
  await page.fill('#session-angle', '0.3');
  await page.check('#session-relative');
  const n = await hookValue(page, () => window.__reorientSession.controls.length);
  await page.click('#session-send-axis');
  const c = await waitForLatency(page, n);
  assert.deepEqual(c.body, { action: 'set_goal', axis: [0, 0, 1], angle: 0.3, relative: true });
  assert.match(await page.locator('#session-latency').textContent(), /^control → screen latency: \d+ ms$/);
  assert.match(await page.locator('#session-msg-axis').textContent(), /applied at tick \d+, on screen after \d+ ms/);
  // the gizmo follows the session's goal (its goal_q* metrics): after a relative goal it shows
  // where the goal really is
  await page.waitForFunction(() => {
    const s = window.__reorientSession;
    const g = s.sessionGoal;
    const q = s.gizmo.quaternion();
    return g && Math.abs(g[0] * q[0] + g[1] * q[1] + g[2] * q[2] + g[3] * q[3]) > 0.9999;
  }, null, { timeout: 10000 });
  t.diagnostic(`${REAL ? 'real' : 'mock'} server: ${w.frameRequests} frame requests (${w.frame304} answered 304), at most ${w.maxInFlight} in flight; a goal applied at tick ${c.appliedTick}, on screen ${Math.round(c.latency)} ms after it was sent`);

  await endSession(page, w);
  assert.deepEqual(w.consoleErrors, [], 'nothing else is logged as an error');
  assert.deepEqual(errors, []);
});

test('a live session from the submit page: the gizmo\'s z ring sets the goal, the policy reaches it; latencies; pause, step; the 409 once it ended', { timeout: REAL ? 300000 : 90000 }, async (t) => {
  const spec = await sessionSpec();
  if (!spec) return t.skip(REAL ? `the server has no sim.interactive or there is no ${SESSION_PRESET_FILE}` : 'the mock has no sim.interactive');
  if (REAL) await cancelActiveJobs(server.url, '');
  const { page, errors } = await newPage(t);
  const w = watchSession(page);
  // submitted from the dashboard: the preset on the real server, the kind's defaults on the mock
  if (REAL) {
    await page.goto('#/submit');
    const option = page.locator('#submit-preset option', { hasText: SESSION_PRESET });
    await option.waitFor({ state: 'attached', timeout: 10000 });
    await page.selectOption('#submit-preset', await option.getAttribute('value'));
    assert.equal(await page.inputValue('#submit-kind'), 'sim.interactive');
  } else {
    await page.goto('#/submit?kind=sim.interactive');
    await page.waitForSelector('#submit-kind option[value="sim.interactive"]', { state: 'attached' });
    await page.locator('.schema-form .field').first().waitFor();
  }
  await page.fill('#submit-name', 'browser session from the form');
  await page.click('#submit-button');
  await page.waitForURL(/#\/jobs\/[^/]+$/, { timeout: 10000 });
  const id = decodeURIComponent(new URL(page.url()).hash.replace('#/jobs/', ''));
  assert.match(String(await page.evaluate((k) => sessionStorage.getItem(k), `reorient.control.${id}`)), /^[0-9a-f]{32}$/, 'the submit page kept the control token');
  await page.waitForSelector('#session[data-access="control"]', { timeout: 10000 });
  await page.waitForFunction(() => window.__reorientSession?.framesShown >= 3, null, { timeout: REAL ? 120000 : 15000 });
  await page.waitForSelector('#session-readouts dd[data-readout="rot_dist"][data-value]', { timeout: 20000 });

  // drag the gizmo's z ring (the palm normal) by about 0.3 rad. On the real server the drag
  // is sent relative to the object's current orientation (the box under the gizmo): the
  // teacher is trained on turns about z from the current orientation, and the goal the gizmo
  // starts from may not have been reached yet; on the mock the absolute goal is sent.
  if (REAL) await page.check('#session-gizmo-relative');
  const successes0 = await readout(page, 'successes');
  const n0 = await hookValue(page, () => window.__reorientSession.controls.length);
  // the gizmo shows the session's goal (goal_q* metrics) before the drag
  await page.waitForFunction(() => window.__reorientSession.sessionGoal !== null, null, { timeout: 10000 });
  const turned = await dragRing(page, 'Z', 0.29);
  assert.ok(turned >= 0.29 && turned < 0.45, `the drag turned the goal by about 0.3 rad (${turned.toFixed(3)})`);
  // where the gizmo was when the drag began and ended (it follows the session's goal between)
  const { start: qBefore, end: q } = await hookValue(page, () => window.__reorientSession.lastDrag);
  // the turn the drag made, q * qBefore^-1 (w, x, y, z): about the world z axis only
  const [aw, ax, ay, az] = q;
  const [bw, bx, by, bz] = [qBefore[0], -qBefore[1], -qBefore[2], -qBefore[3]];
  const d = [aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
    aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw];
  assert.ok(Math.abs(d[1]) < 1e-6 && Math.abs(d[2]) < 1e-6, `the z ring turns about z only: [${d.map((v) => v.toFixed(4))}]`);
  assert.ok(Math.abs(2 * Math.acos(Math.min(1, Math.abs(d[0]))) - turned) < 1e-6);
  const drag = await waitForLatency(page, n0);
  assert.equal(drag.body.action, 'set_goal', 'the drag sent a set_goal');
  assert.equal(drag.body.quaternion.length, 4);
  const sentQ = REAL ? d : q; // relative: the turn; absolute: where the gizmo is
  assert.ok(Math.abs(Math.abs(drag.body.quaternion[3]) - Math.abs(sentQ[3])) < 1e-5, `the goal sent is the gizmo's: ${JSON.stringify(drag.body)}`);
  assert.equal(drag.body.relative === true, REAL);
  assert.equal(await hookValue(page, () => window.__reorientSession.lastGoal?.id), drag.id);
  // the policy turns the object there: d_R below the success tolerance after the goal was
  // applied, or one more success
  await page.waitForFunction(([tick, tol, s0]) => {
    const s = window.__reorientSession;
    return s.rotDist.some((p) => p.step > tick && p.value < tol) || s.readouts.successes > s0;
  }, [drag.appliedTick, SUCCESS_RAD, successes0], { timeout: 60000 });
  const dR = await hookValue(page, (tick) => Math.min(...window.__reorientSession.rotDist.filter((p) => p.step > tick).map((p) => p.value)), drag.appliedTick);

  // a few more goals, typed: 0.3 rad about world z either way, from the current orientation
  await page.fill('#session-axis-x', '0');
  await page.fill('#session-axis-y', '0');
  await page.fill('#session-axis-z', '1');
  await page.check('#session-relative');
  let reached = 0;
  for (const angle of ['0.3', '-0.3', '0.3', '-0.3']) {
    const s0 = await readout(page, 'successes');
    const n = await hookValue(page, () => window.__reorientSession.controls.length);
    await page.fill('#session-angle', angle);
    await page.click('#session-send-axis');
    const c = await waitForLatency(page, n);
    // give the policy its time to get there (not asserted: the drag's goal was)
    const got = await page.waitForFunction(([tick, tol, s]) => {
      const h = window.__reorientSession;
      return h.rotDist.some((p) => p.step > tick && p.value < tol) || h.readouts.successes > s;
    }, [c.appliedTick, SUCCESS_RAD, s0], { timeout: 20000 }).then(() => true, () => false);
    if (got) reached++;
  }
  const stats = await hookValue(page, () => window.__reorientSession.latencyStats());
  assert.equal(stats.n, 5, 'a latency for each goal');
  const line = `control → screen latency (${REAL ? 'real' : 'mock'} server): median ${Math.round(stats.median)} ms, p90 ${Math.round(stats.p90)} ms, n ${stats.n}`;
  console.log(line);
  t.diagnostic(`${line}; the drag's goal (${turned.toFixed(3)} rad) reached, d_R ${dR.toFixed(3)} rad; ${reached}/4 typed goals reached`);

  // pause, step while paused, resume, speed, view
  await page.click('#session-pause');
  await page.waitForFunction(() => window.__reorientSession.readouts.paused === 1 && document.getElementById('session-pause').textContent === 'Resume', null, { timeout: 15000 });
  assert.ok(await page.locator('#session-step').isEnabled(), 'a paused session can be stepped');
  assert.equal(await page.locator('#session-readouts dd[data-readout="paused"]').textContent(), 'yes');
  const nStep = await hookValue(page, () => window.__reorientSession.controls.length);
  await page.fill('#session-steps', '5');
  await page.click('#session-step');
  const stepped = await waitForLatency(page, nStep);
  assert.deepEqual(stepped.body, { action: 'step', steps: 5 });
  await page.click('#session-pause'); // Resume
  await page.waitForFunction(() => window.__reorientSession.readouts.paused === 0, null, { timeout: 15000 });
  await page.selectOption('#session-speed', '2');
  await page.waitForSelector('#session-msg-settings[data-status="202"]', { timeout: 10000 });
  await page.waitForFunction(() => window.__reorientSession.readouts.speed === 2, null, { timeout: 15000 });
  await page.selectOption('#session-view', 'top');
  await page.waitForFunction(() => {
    const c = window.__reorientSession.controls.at(-1);
    return c.body.action === 'view' && c.status === 202;
  }, null, { timeout: 10000 });

  await endSession(page, w);
  assert.ok(w.maxInFlight <= 1, `never more than one frame request at a time (${w.maxInFlight})`);
  assert.deepEqual(w.consoleErrors, [], 'nothing else is logged as an error');
  assert.deepEqual(errors, []);
});
