// Unit tests of the dashboard's DOM-free modules (web/src/lib), run by node's test runner.
// The mock server's cloud encoder is the independent writer of the binary format here; the
// engine's own encoder is tested against the same layout in the C++ tests.

import { test } from 'node:test';
import assert from 'node:assert/strict';
import { decodeCloud, cloudBounds, groupColors, GROUP_PALETTE, CloudFormatError, unionBounds } from '../../web/src/lib/cloud.js';
import { cloudLayout, newestByName, pairPart } from '../../web/src/lib/cloud_layout.js';
import { Series, SeriesSet, ema, metricGroups } from '../../web/src/lib/series.js';
import {
  estimateEta, isTerminal, metricPoint, normalizeArtifacts, normalizeJob, normalizeJobList, normalizeMetrics, normalizePresets, normalizeSnapshot,
  normalizeSnapshotList, parseMetricsCsv, fetchMetrics,
} from '../../web/src/lib/jobs.js';
import { summaryEntries, summaryText } from '../../web/src/ui/job_summary_panel.js';
import { progressLabel } from '../../web/src/ui/job_header_panel.js';
import { fieldKind, parseList, nearestField, splitPath, constraintHint, defaultsOf } from '../../web/src/lib/schema.js';
import { formatBytes, formatDuration, formatNumber, lastLines, toDate } from '../../web/src/lib/format.js';
import {
  AXIS_PAIRS, COLORMAP_STOPS, colorAt, colormapGradient, compareRows, degreeTicks, diagnosticArtifacts, diagnosticMetrics,
  finiteRange, niceTicks, pairDiagnostics, parseIdList, readDiagnostic, sharedScales, sweepRange, unionRange,
} from '../../web/src/lib/diagnostics.js';
import {
  IDENTITY, angleBetween, conjugate, fromAxisAngle, fromThree, multiply, normalize, rounded, toAxisAngle, toThree, worldDelta,
} from '../../web/src/lib/quaternion.js';
import {
  LatencyTracker, SPEEDS, VIEWS, axisAngleControl, describeControl, formatAngle, framePollDelay, goalAfter, latencyStats, parseNumber,
  quaternionControl, speedControl, stepControl, viewControl,
} from '../../web/src/lib/session.js';
import { encodeCloud } from './mock_server.mjs';
import { runDiagnostic } from './mock_diagnostics.mjs';
import fs from 'node:fs';
import path from 'node:path';
import { fileURLToPath } from 'node:url';

const FIXTURES = path.join(path.dirname(fileURLToPath(import.meta.url)), 'fixtures', 'diagnostics');
const fixture = (name) => JSON.parse(fs.readFileSync(path.join(FIXTURES, name), 'utf8'));

const toArrayBuffer = (buf) => buf.buffer.slice(buf.byteOffset, buf.byteOffset + buf.byteLength);

test('decodeCloud reads the RCLD layout: groups, xyz, rgb', () => {
  const buf = encodeCloud([[[1, 2, 3, 10, 20, 30], [4, 5, 6, 40, 50, 60]], [[-1, -2, -3.5, 255, 0, 7]]]);
  const c = decodeCloud(toArrayBuffer(buf));
  assert.equal(c.count, 3);
  assert.deepEqual(c.groups, [2, 1]);
  assert.deepEqual([...c.positions], [1, 2, 3, 4, 5, 6, -1, -2, -3.5]);
  assert.deepEqual([...c.colors], [10, 20, 30, 40, 50, 60, 255, 0, 7]);
});

test('decodeCloud rejects malformed buffers with a reason', () => {
  const good = toArrayBuffer(encodeCloud([[[0, 0, 0, 1, 2, 3]]]));
  const bytes = (ab) => new Uint8Array(ab);
  const bad = good.slice(0);
  bytes(bad)[0] = 'X'.charCodeAt(0);
  assert.throws(() => decodeCloud(bad), /magic/);
  const version = good.slice(0);
  new DataView(version).setUint32(4, 2, true);
  assert.throws(() => decodeCloud(version), /version/);
  const stride = good.slice(0);
  new DataView(stride).setUint32(12, 4, true);
  assert.throws(() => decodeCloud(stride), /stride/);
  assert.throws(() => decodeCloud(good.slice(0, good.byteLength - 1)), /needs/);
  const sum = good.slice(0);
  new DataView(sum).setUint32(20, 5, true);
  assert.throws(() => decodeCloud(sum), CloudFormatError);
  assert.throws(() => decodeCloud(new ArrayBuffer(8)), /short/);
});

test('an empty cloud decodes', () => {
  const c = decodeCloud(toArrayBuffer(encodeCloud([])));
  assert.equal(c.count, 0);
  assert.deepEqual(c.groups, []);
});

test('cloudBounds and groupColors', () => {
  const b = cloudBounds(new Float32Array([-1, 0, 0, 1, 2, 4]));
  assert.deepEqual(b.center, [0, 1, 2]);
  assert.ok(Math.abs(b.radius - Math.hypot(2, 2, 4) / 2) < 1e-9);
  const g = groupColors([1, 2], 3);
  assert.deepEqual([...g.slice(0, 3)], GROUP_PALETTE[0]);
  assert.deepEqual([...g.slice(3, 6)], GROUP_PALETTE[1]);
  assert.deepEqual([...g.slice(6, 9)], GROUP_PALETTE[1]);
});

test('unionBounds frames several clouds at once and skips empty ones', () => {
  const a = cloudBounds(new Float32Array([-1, 0, 0, 1, 2, 4]));
  const b = cloudBounds(new Float32Array([0, -3, 1, 5, 0, 1]));
  const u = unionBounds([a, cloudBounds(new Float32Array([])), b]);
  assert.deepEqual(u.min, [-1, -3, 0]);
  assert.deepEqual(u.max, [5, 2, 4]);
  assert.deepEqual(u.center, [2, -0.5, 2]);
  assert.ok(Math.abs(u.radius - Math.hypot(6, 5, 4) / 2) < 1e-9);
  assert.ok(cloudBounds(new Float32Array([])).empty);
  assert.ok(unionBounds([cloudBounds(new Float32Array([]))]).empty);
  assert.deepEqual(unionBounds([a]).center, a.center);
});

const snap = (sid, name, step, kind = 'cloud') => ({ sid: String(sid), kind, name, step });

test('pairPart and newestByName', () => {
  assert.deepEqual(pairPart('obs_rubiks_cube_current'), { base: 'obs_rubiks_cube', role: 'current' });
  assert.deepEqual(pairPart('obs_rubiks_cube_goal'), { base: 'obs_rubiks_cube', role: 'goal' });
  for (const n of ['_current', 'goal', 'obs_currently', 'obs_goal_x', '', undefined]) assert.equal(pairPart(n), null, String(n));
  const m = newestByName([snap(1, 'a', 2), snap(2, 'a', 4), snap(3, 'a', 3), snap(4, 'b', 1), snap(5, 'b', 1), snap(6, 'a', 9, 'frame')]);
  assert.deepEqual([...m.keys()], ['a', 'b']);
  assert.equal(m.get('a').sid, '2', 'the latest step');
  assert.equal(m.get('b').sid, '5', 'same step: the later snapshot');
});

test('cloudLayout pairs <base>_current with <base>_goal; every other cloud is a single', () => {
  const list = [
    snap(1, 'obs_rubiks_cube_current', 2), snap(2, 'obs_rubiks_cube_goal', 2),
    snap(3, 'scene', 3),
    snap(4, 'obs_rubiks_cube_current', 4), snap(5, 'obs_rubiks_cube_goal', 4),
    snap(6, 'obs_peach_current', 1), // its goal never came: a single
    snap(7, 'sample', 1),
    snap(8, 'camera', 5, 'frame'), // not a cloud
  ];
  const l = cloudLayout(list.slice().reverse()); // order does not matter (listings are newest first)
  assert.deepEqual(l.pairs, [{ base: 'obs_rubiks_cube', current: list[3], goal: list[4], step: 4 }]);
  assert.deepEqual(l.singles.map((s) => s.name), ['obs_peach_current', 'sample', 'scene']);
  assert.deepEqual(l.pair, l.pairs[0], 'the pair shown: its newest halves');
  assert.equal(l.single.name, 'scene', 'the newest single');
  assert.equal(cloudLayout(list, { single: 'sample' }).single.sid, '7', 'the single chosen');
  assert.equal(cloudLayout(list, { single: 'obs_rubiks_cube_current' }).single.name, 'scene', 'a pair half is no single to choose');

  // the halves of a pair need not share a step (a goal published once per episode)
  const once = cloudLayout([snap(1, 'x_goal', 0), snap(2, 'x_current', 1), snap(3, 'x_current', 2)]);
  assert.deepEqual(once.pair, { base: 'x', current: snap(3, 'x_current', 2), goal: snap(1, 'x_goal', 0), step: 2 });
  assert.deepEqual(once.singles, []);
  assert.equal(once.single, null);

  // several pairs: by base; shown: the chosen one, else the newest, kept while none is newer
  const two = [snap(1, 'b_current', 3), snap(2, 'b_goal', 3), snap(3, 'a_current', 3), snap(4, 'a_goal', 3)];
  assert.deepEqual(cloudLayout(two).pairs.map((p) => p.base), ['a', 'b']);
  assert.equal(cloudLayout(two).pair.base, 'a', 'same step: the one published last');
  assert.equal(cloudLayout(two, { keepPair: 'b' }).pair.base, 'b', 'the pair shown stays while no other is newer');
  assert.equal(cloudLayout([...two, snap(5, 'a_current', 4)], { keepPair: 'b' }).pair.base, 'a', 'a newer pair takes over');
  assert.equal(cloudLayout([...two, snap(5, 'a_current', 4)], { pair: 'b' }).pair.base, 'b', 'the chosen pair stays');
  assert.equal(cloudLayout(two, { pair: 'gone' }).pair.base, 'a', 'a choice no longer offered: the newest');
  assert.deepEqual(cloudLayout([]), { pairs: [], singles: [], pair: null, single: null });
});

test('Series keeps steps sorted and unique', () => {
  const s = new Series();
  for (const [st, v] of [[1, 1], [3, 3], [2, 2], [3, 30], [0, 0], [5, 5]]) s.add(st, v);
  assert.deepEqual(s.steps, [0, 1, 2, 3, 5]);
  assert.deepEqual(s.values, [0, 1, 2, 30, 5]);
  const set = new SeriesSet();
  set.add('b', 1, 1);
  set.add('a', 1, 1);
  assert.deepEqual(set.names(), ['a', 'b']);
});

test('metricGroups puts latent_distance and geodesic_distance in one chart when a job has both', () => {
  const g = metricGroups(['reward', 'geodesic_distance', 'latent_distance', 'loss']);
  assert.deepEqual(g, [{
    key: 'latent_distance+geodesic_distance',
    title: 'latent_distance vs geodesic_distance',
    members: [
      { name: 'latent_distance', scale: 'latent', axis: 'latent_distance' },
      { name: 'geodesic_distance', scale: 'geodesic', axis: 'geodesic_distance (rad)' },
    ],
  }]);
  assert.deepEqual(metricGroups(['latent_distance', 'reward']), [], 'the latent distance alone: no group');
  assert.deepEqual(metricGroups(['geodesic_distance']), []);
  assert.deepEqual(metricGroups([]), []);
  // names that differ only in the two words pair up, each with its own partner
  const per = metricGroups(['eval/latent_distance_pear', 'eval/geodesic_distance_peach', 'eval/latent_distance_peach', 'eval/geodesic_distance_pear', 'latent_distance_x']);
  assert.deepEqual(per.map((x) => x.members.map((m) => m.name)), [
    ['eval/latent_distance_peach', 'eval/geodesic_distance_peach'],
    ['eval/latent_distance_pear', 'eval/geodesic_distance_pear'],
  ]);
  assert.equal(metricGroups(['latent_distance', 'latent_distance', 'geodesic_distance']).length, 1, 'repeated names: one group');
});

test('ema is debiased and passes non-finite values through', () => {
  assert.deepEqual(ema([1, 2, 3], 0), [1, 2, 3]);
  const e = ema([4, 4, 4], 0.9);
  for (const v of e) assert.ok(Math.abs(v - 4) < 1e-12, 'a constant stays constant');
  const n = ema([1, NaN, 1], 0.5);
  assert.ok(Number.isNaN(n[1]));
  assert.ok(Math.abs(n[2] - 1) < 1e-12);
});

test('normalizeJob reads the Job document of api/openapi.yaml', () => {
  const a = normalizeJob({ id: 7, kind: 'k', name: 'n', state: 'running', progress: { fraction: 0.25, message: 'm', eta_s: 12 }, created_at: 1700000000, started_at: 1700000001, finished_at: null, error: null, cancel_requested: true, spec: { kind: 'k', config: { a: 1 } } });
  assert.equal(a.id, '7');
  assert.equal(a.kind, 'k');
  assert.equal(a.name, 'n');
  assert.equal(a.state, 'running');
  assert.equal(a.fraction, 0.25);
  assert.equal(a.message, 'm');
  assert.equal(a.eta, 12);
  assert.equal(a.created.getTime(), 1700000000000);
  assert.equal(a.started.getTime(), 1700000001000);
  assert.equal(a.finished, null);
  assert.equal(a.error, '');
  assert.equal(a.cancelRequested, true);
  assert.deepEqual(a.config, { a: 1 });
  const b = normalizeJob({ id: 8, state: 'succeeded', progress: { fraction: 0.5 }, error: 'boom' });
  assert.equal(b.fraction, 1, 'a succeeded job is done');
  assert.equal(b.error, 'boom');
  assert.equal(normalizeJob({ progress: { fraction: 3 } }).fraction, 1);
  assert.equal(normalizeJob({}).fraction, null);
  assert.equal(normalizeJob({}).state, 'unknown');
  assert.equal(normalizeJobList({ jobs: [{ id: 1 }, { id: 2 }], total: 9 }).total, 9);
  assert.equal(normalizeJobList({ jobs: [{ id: 1 }] }).jobs.length, 1);
  assert.ok(isTerminal('interrupted'));
  assert.ok(!isTerminal('running'));
});

test('estimateEta extrapolates when the server gives none', () => {
  const now = Date.parse('2026-01-01T00:01:00Z');
  const job = normalizeJob({ state: 'running', progress: { fraction: 0.5, eta_s: null }, started_at: Date.parse('2026-01-01T00:00:00Z') / 1000 });
  assert.equal(estimateEta(job, now), 60);
  assert.equal(estimateEta(normalizeJob({ state: 'succeeded', progress: { eta_s: 5 } }), now), null);
  assert.equal(estimateEta(normalizeJob({ state: 'running', progress: { eta_s: 5 } }), now), 5);
});

test('normalizeMetrics reads a metric page, metricPoint a row or event, parseMetricsCsv the CSV', () => {
  const want = [{ name: 'loss', step: 1, value: 0.5 }];
  assert.deepEqual(normalizeMetrics({ job_id: 1, metrics: [{ id: 4, step: 1, name: 'loss', value: 0.5, wall_time: 3 }], next_after_id: null }), want);
  assert.deepEqual(normalizeMetrics({ metrics: [{ step: 'x', name: 'loss', value: 1 }] }), []);
  assert.deepEqual(normalizeMetrics(null), []);
  assert.deepEqual(metricPoint({ step: 1, name: 'loss', value: 0.5, wall_time: 3 }), want[0]);
  assert.equal(metricPoint({ step: 1, value: 0.5 }), null);
  assert.deepEqual(parseMetricsCsv('step,name,value,wall_time\n1,loss,0.5,3\n'), want);
});

test('normalizeArtifacts, normalizeSnapshotList and normalizePresets', () => {
  assert.deepEqual(normalizeArtifacts({ job_id: 1, artifacts: [{ path: 'a.ply', size: 3, announced: true }, { path: 'b.png' }, { size: 1 }] }),
    [{ path: 'a.ply', size: 3 }, { path: 'b.png', size: null }]);
  assert.deepEqual(normalizeSnapshotList({ job_id: 1, snapshots: [{ sid: 12, kind: 'frame', name: 'top', step: 4, mime: 'image/png' }, { kind: 'cloud' }] }),
    [{ sid: '12', kind: 'frame', name: 'top', step: 4 }]);
  assert.equal(normalizeSnapshot({ sid: 3, kind: 'cloud' }).step, 0);
  const p = normalizePresets({ presets: [{ name: 'x_small', file: 'configs/x_small.json', spec: { kind: 'k', name: 'N', config: { a: 1 } } }, { name: 'bad', file: 'configs/bad.json', error: 'does not parse' }] });
  assert.equal(p.length, 1);
  assert.equal(p[0].label, 'x_small');
  assert.equal(p[0].title, 'N');
  assert.deepEqual(p[0].spec, { kind: 'k', name: 'N', config: { a: 1 } });
});

test('fetchMetrics follows next_after_id and returns the last row id', async () => {
  const pages = {
    '/api/jobs/4/metrics': { job_id: 4, metrics: [{ id: 2, step: 1, name: 'loss', value: 1 }, { id: 3, step: 1, name: 'acc', value: 0.1 }], next_after_id: 3 },
    '/api/jobs/4/metrics?after_id=3': { job_id: 4, metrics: [{ id: 7, step: 2, name: 'loss', value: 0.5 }], next_after_id: null },
  };
  const asked = [];
  const read = async (p) => {
    asked.push(p);
    return pages[p];
  };
  const { points, lastId } = await fetchMetrics('4', read);
  assert.deepEqual(asked, Object.keys(pages));
  assert.deepEqual(points.map((p) => `${p.name}@${p.step}=${p.value}`), ['loss@1=1', 'acc@1=0.1', 'loss@2=0.5']);
  assert.equal(lastId, 7);
  assert.deepEqual(await fetchMetrics('5', async () => ({ job_id: 5, metrics: [], next_after_id: null })), { points: [], lastId: null });
});

test('job page helpers: log tail, summary values, progress label', () => {
  assert.equal(lastLines('a\nb\nc\n', 2), 'b\nc\n');
  assert.equal(lastLines('a\nb\n', 2), 'a\nb\n');
  assert.equal(lastLines('', 2), '');
  assert.deepEqual(summaryEntries({ a: 1 }), [['a', 1]]);
  assert.deepEqual(summaryEntries([1, 2]), []);
  assert.deepEqual(summaryEntries(null), []);
  assert.equal(summaryText(0.5), formatNumber(0.5));
  assert.equal(summaryText('peach'), 'peach');
  assert.equal(summaryText(null), 'null');
  assert.equal(summaryText([1, 2]), `[${formatNumber(1)}, ${formatNumber(2)}]`);
  assert.equal(summaryText({ a: 'b' }), '{"a":"b"}');
  assert.equal(summaryText({ rows: Array.from({ length: 30 }, (_, i) => ({ i })) }), null, 'big values are folded');
  assert.equal(progressLabel({ fraction: 0.424 }, null), '42%');
  assert.equal(progressLabel({ fraction: null }, 65), `ETA ${formatDuration(65)}`);
  assert.equal(progressLabel({ fraction: 0.5 }, 65), `50% · ETA ${formatDuration(65)}`);
  assert.equal(progressLabel({ fraction: null }, null), '');
});

test('schema helpers: kinds, lists, paths, hints, defaults', () => {
  assert.equal(fieldKind({ type: 'string', enum: ['a'] }), 'enum');
  assert.equal(fieldKind({ type: 'array', items: { type: 'number' } }), 'list');
  assert.equal(fieldKind({ type: 'array', items: { type: 'object' } }), 'json');
  assert.equal(fieldKind({ type: 'object', properties: {} }), 'object');
  assert.deepEqual(parseList({ items: { type: 'number' } }, '1, 2.5 ,-3'), { value: [1, 2.5, -3] });
  assert.match(parseList({ items: { type: 'integer' } }, '1, 2.5').error, /item 2/);
  assert.deepEqual(parseList({ items: { type: 'string' } }, ' a, b '), { value: ['a', 'b'] });
  assert.deepEqual(splitPath('config.orientation[2]'), ['config', 'orientation', '2']);
  assert.equal(nearestField('config.orientation[2]', ['config.orientation', 'config']), 'config.orientation');
  assert.equal(nearestField('config.optimizer.lr', ['config.optimizer', 'config.optimizer.lr']), 'config.optimizer.lr');
  assert.equal(nearestField('kind', ['config.x']), null);
  assert.equal(constraintHint({ type: 'number', exclusiveMinimum: 0, maximum: 1 }), '> 0, ≤ 1');
  assert.deepEqual(defaultsOf({ properties: { a: { type: 'integer', default: 1 }, o: { type: 'object', properties: { b: { type: 'boolean', default: false } } }, n: { type: 'string', nullable: true } } }), { a: 1, o: { b: false }, n: null });
});

test('format helpers', () => {
  assert.equal(formatBytes(512), '512 B');
  assert.equal(formatBytes(1536), '1.5 KiB');
  assert.equal(formatDuration(75), '1 min 15 s');
  assert.equal(formatNumber(0.0005), '5e-4');
  assert.equal(formatNumber(29802496), '2.98e+7');
  assert.equal(formatNumber(0.12345678), '0.12346');
  assert.equal(toDate('1700000000').getTime(), 1700000000000);
  assert.equal(toDate('not a date'), null);
});

// ---- diagnostics (web/src/lib/diagnostics.js) ------------------------------------------------
// The fixtures are the real engine's artifacts (tests/browser/fixtures/diagnostics/README.md);
// the mock's documents are the second, independent writer of the same format.

test('diagnosticArtifacts finds the diagnostic JSON files, in display order', () => {
  const list = ['calibration_peach.json', 'calibration_all.png', 'sweep_rubiks_cube.json', 'sweep_peach.png', 'snapshots/sweep_peach.json',
    { path: 'symmetry_medium_clamp.json', size: 10 }, 'symmetry_medium_clamp_pair0.png', 'axis_cosine_tuna_can.json', 'tsne_pear.json', 'summary.json', 'sweep_peach.json'];
  const found = diagnosticArtifacts(list);
  assert.deepEqual(found.map((a) => `${a.diagnostic}:${a.object}`), [
    'rotation_sweep:peach', 'rotation_sweep:rubiks_cube', 'axis_delta_cosine:tuna_can', 'rotation_tsne:pear', 'symmetry_stress:medium_clamp', 'calibration:peach']);
  assert.equal(found.find((a) => a.object === 'medium_clamp').size, 10);
  assert.deepEqual(diagnosticArtifacts(null), []);
});

test('readDiagnostic reads the engine\'s sweep, axis cosine, t-SNE, symmetry and calibration', () => {
  const sweep = readDiagnostic(fixture('sweep_peach.json'));
  assert.equal(sweep.diagnostic, 'rotation_sweep');
  assert.equal(sweep.object, 'peach');
  assert.equal(sweep.label, 'analytic');
  assert.deepEqual(sweep.angles, [0, 90, 180]);
  assert.deepEqual(sweep.surfaces.map((s) => s.key), AXIS_PAIRS);
  assert.equal(sweep.surfaces[0].mean.length, 3);
  assert.ok(Math.abs(sweep.surfaces[0].mean[0][1] - 2) < 1e-9, 'R_X(90°): |vec(R) - vec(I)| = 2');
  assert.equal(sweep.surfaces[0].mean[0][0], 0);

  const ac = readDiagnostic(fixture('axis_cosine_peach.json'));
  assert.deepEqual(ac.angles, [60, 120, 180]);
  assert.deepEqual(ac.cross.map((c) => c.key), AXIS_PAIRS);
  assert.deepEqual(ac.same.map((c) => c.axis), ['X', 'Y', 'Z']);
  assert.deepEqual(ac.same[0].angles, [120, 180]);
  assert.equal(ac.norm.length, 3);

  const ts = readDiagnostic(fixture('tsne_peach.json'));
  assert.equal(ts.points.length, 9);
  assert.deepEqual([...new Set(ts.points.map((p) => p.axis))], ['X', 'Y', 'Z']);
  assert.equal(ts.maxDeg, 180);
  assert.equal(ts.iterations, 100);
  assert.ok(ts.kl.length > 0);

  const sy = readDiagnostic(fixture('symmetry_scissors.json'));
  assert.equal(sy.pairs.length, 2);
  assert.equal(sy.above, 3);
  assert.equal(sy.threshold, 0.4);
  assert.equal(sy.pairs[0].image, 'symmetry_scissors_pair0.png', 'a pair finds its render');
  assert.equal(sy.renders.length, 1);

  const cal = readDiagnostic(fixture('calibration_peach.json'));
  assert.equal(cal.angle.length, 8);
  assert.equal(cal.distance.length, 8);
  assert.ok(cal.pearson > 0.9 && cal.fit.r2 > 0.9);
  assert.equal(cal.binned.centre.length, 3);
});

test('readDiagnostic tolerates nulls, missing parts and other documents', () => {
  assert.equal(readDiagnostic(null), null);
  assert.equal(readDiagnostic([]), null);
  assert.equal(readDiagnostic({ status: 'succeeded' }), null);
  assert.equal(readDiagnostic({ diagnostic: 'rotation_sweep', angles_deg: [0, 90] }), null, 'no surfaces');
  const s = readDiagnostic({ angles_deg: [0, 90], surfaces: [{ x_axis: 'x', y_axis: 'y', mean: [[0, null], [1, 2]] }] }, 'rotation_sweep');
  assert.equal(s.surfaces[0].key, 'X-Y');
  assert.ok(Number.isNaN(s.surfaces[0].mean[0][1]), 'null reads as NaN');
  assert.deepEqual(s.surfaces[0].std, []);
  const c = readDiagnostic({ diagnostic: 'calibration', angle_rad: [0.1, 0.2, 0.3], distance: [0.1, 0.2], pearson: null });
  assert.equal(c.angle.length, 2, 'pairs: the shorter of the two arrays');
  assert.ok(Number.isNaN(c.pearson));
  const sy = readDiagnostic({ diagnostic: 'symmetry_stress', pairs: [], best: { axis1: 'X', deg1: 10, axis2: 'Z', deg2: 20, cosine: 0.3 } });
  assert.equal(sy.pairs.length, 0);
  assert.equal(sy.best.cosine, 0.3);
});

test('the mock\'s documents read like the engine\'s (same numbers for the analytic embedder)', () => {
  const engine = readDiagnostic(fixture('sweep_peach.json'));
  const { artifacts } = runDiagnostic('diagnostics.sweep', { analytic: true, analytic_scale: 1, label: '', objects: ['peach'], sweep: { max_degrees: 180, step_degrees: 90, resamplings: 1, seed: 7 } });
  const mock = readDiagnostic(JSON.parse(artifacts[0][1].toString('utf8')));
  assert.deepEqual(mock.angles, engine.angles);
  for (let k = 0; k < 3; k++) {
    for (let j = 0; j < 3; j++) for (let i = 0; i < 3; i++) assert.ok(Math.abs(mock.surfaces[k].mean[j][i] - engine.surfaces[k].mean[j][i]) < 1e-6, `surface ${k} [${j}][${i}]`);
  }
  for (const kind of ['axis_cosine', 'tsne', 'symmetry', 'calibration']) {
    const cfg = { analytic: true, analytic_scale: 1, label: '', objects: ['pear'], render_pairs: 1 };
    cfg[{ axis_cosine: 'axis_cosine', tsne: 'samples', symmetry: 'symmetry', calibration: 'calibration' }[kind]] = { max_degrees: 180, step_degrees: 45, resamplings: 1, seed: 1, threshold: 0.4, top_k: 3, pairs: 16, bins: 4 };
    const out = runDiagnostic(`diagnostics.${kind}`, cfg, () => Buffer.from('png'));
    const json = out.artifacts.find(([p]) => p.endsWith('.json'));
    assert.ok(readDiagnostic(JSON.parse(json[1].toString('utf8'))), `mock ${kind} reads`);
  }
});

test('colour map: blue low, red high, clamped, grey for NaN; gradient and ticks', () => {
  assert.deepEqual(colorAt(0), COLORMAP_STOPS[0][1]);
  assert.deepEqual(colorAt(1), COLORMAP_STOPS[COLORMAP_STOPS.length - 1][1]);
  assert.deepEqual(colorAt(-3), colorAt(0));
  assert.deepEqual(colorAt(7), colorAt(1));
  assert.deepEqual(colorAt(Number.NaN), [150, 150, 150]);
  const [r0, , b0] = colorAt(0);
  const [r1, , b1] = colorAt(1);
  assert.ok(b0 > r0 && r1 > b1, 'blue at the bottom, red at the top');
  const mid = colorAt(0.3);
  assert.deepEqual(mid, COLORMAP_STOPS[1][1]);
  assert.match(colormapGradient(), /^linear-gradient\(to top, rgb\(38,57,178\) 0%,.* 100%\)$/);
  assert.deepEqual(niceTicks(0, 2.83, 5), [0, 0.5, 1, 1.5, 2, 2.5]);
  assert.deepEqual(niceTicks(0, 1, 3), [0, 0.5, 1]);
  assert.deepEqual(niceTicks(0, 0.0036, 4), [0, 0.001, 0.002, 0.003]);
  assert.deepEqual(niceTicks(-1, 1, 5), [-1, -0.5, 0, 0.5, 1]);
  assert.deepEqual(niceTicks(1, 1), [1]);
  assert.deepEqual(degreeTicks(0, 180), [0, 30, 60, 90, 120, 150, 180]);
  assert.deepEqual(degreeTicks(0, 360), [0, 60, 120, 180, 240, 300, 360]);
  assert.deepEqual(degreeTicks(0, 90), [0, 15, 30, 45, 60, 75, 90]);
});

test('ranges shared by two views: sweeps, charts, t-SNE angles', () => {
  assert.deepEqual(finiteRange([1, [null, Number.NaN, -2]], 5), { lo: -2, hi: 5 });
  assert.equal(finiteRange([null]), null);
  assert.deepEqual(unionRange({ lo: 0, hi: 1 }, null, { lo: -1, hi: 0.5 }), { lo: -1, hi: 1 });
  assert.equal(unionRange(null), null);
  const a = readDiagnostic(fixture('sweep_peach.json'));
  const half = { ...a, surfaces: a.surfaces.map((s) => ({ ...s, mean: s.mean.map((r) => r.map((v) => v / 2)) })) };
  const r = sweepRange([a, half]);
  assert.equal(r.lo, 0);
  assert.ok(Math.abs(r.hi - 2 * Math.SQRT2) < 1e-9);
  assert.deepEqual(sweepRange([]), { lo: 0, hi: 1 });
  assert.deepEqual(sharedScales('rotation_sweep', half, null).range, sweepRange([half]));
  const flat = { ...a, surfaces: a.surfaces.map((s) => ({ ...s, mean: s.mean.map((row) => row.map(() => 0)) })) };
  assert.ok(sweepRange([flat]).hi > 0, 'a flat surface still gets a range');
  const cal = readDiagnostic(fixture('calibration_peach.json'));
  const cs = sharedScales('calibration', cal, { ...cal, distance: cal.distance.map((d) => d * 3), binned: { ...cal.binned, mean: [], std: [] } });
  assert.equal(cs.ranges.x.hi, Math.PI);
  assert.ok(cs.ranges.y.hi >= Math.max(...cal.distance) * 3 - 1e-9);
  const ac = readDiagnostic(fixture('axis_cosine_peach.json'));
  const as = sharedScales('axis_delta_cosine', ac, null).ranges;
  assert.ok(Math.abs(as.cross.lo - 0.125) < 1e-6 && Math.abs(as.cross.hi - 0.5) < 1e-6, JSON.stringify(as.cross));
  const ts = readDiagnostic(fixture('tsne_peach.json'));
  assert.equal(sharedScales('rotation_tsne', ts, { ...ts, maxDeg: 360 }).maxDeg, 360);
  assert.deepEqual(sharedScales('symmetry_stress', null, null), {});
});

test('pairing two columns and the compare table', () => {
  const sweep = { ...readDiagnostic(fixture('sweep_peach.json')) };
  const cal = readDiagnostic(fixture('calibration_peach.json'));
  const calB = { ...cal, pearson: 0.5 };
  const pear = { ...cal, object: 'pear' };
  const rows = pairDiagnostics([cal, sweep, pear], [calB]);
  assert.deepEqual(rows.map((r) => r.key), ['rotation_sweep:peach', 'calibration:peach', 'calibration:pear']);
  assert.equal(rows[0].b, null);
  assert.equal(rows[1].a, cal);
  assert.equal(rows[1].b, calB);
  const table = compareRows(rows);
  const pearson = table.find((r) => r.row === 'calibration:peach' && r.key === 'pearson');
  assert.equal(pearson.a, cal.pearson);
  assert.equal(pearson.b, 0.5);
  assert.ok(Math.abs(pearson.delta - (0.5 - cal.pearson)) < 1e-12);
  const onlyA = table.find((r) => r.row === 'rotation_sweep:peach' && r.key === 'X-Y.max');
  assert.equal(onlyA.b, null);
  assert.equal(onlyA.delta, null);
  assert.deepEqual(diagnosticMetrics(readDiagnostic(fixture('symmetry_scissors.json'))).map((m) => m.key), ['above', 'best.cosine', 'best.pair']);
  assert.equal(diagnosticMetrics(readDiagnostic(fixture('symmetry_scissors.json'))).find((m) => m.key === 'best.pair').value, 'X 180° vs Y 180°');
  assert.deepEqual(diagnosticMetrics(null), []);
  assert.deepEqual(parseIdList(' 3, 5,,7 '), ['3', '5', '7']);
  assert.deepEqual(parseIdList(null), []);
});

// ---- the live session (lib/quaternion.js, lib/session.js) ---------------------------------------

const close = (a, b, eps = 1e-9) => a.length === b.length && a.every((v, i) => Math.abs(v - b[i]) <= eps);

test('quaternions: [w, x, y, z] to and from three.js order, normalised with w >= 0', () => {
  assert.deepEqual(toThree([1, 2, 3, 4]), [2, 3, 4, 1]);
  assert.deepEqual(fromThree([2, 3, 4, 1]), [1, 2, 3, 4]);
  assert.deepEqual(fromThree({ x: 2, y: 3, z: 4, w: 1 }), [1, 2, 3, 4]);
  assert.deepEqual(fromThree(toThree([0.5, -0.5, 0.5, -0.5])), [0.5, -0.5, 0.5, -0.5]);
  assert.ok(close(normalize([2, 0, 0, 0]), [1, 0, 0, 0]));
  assert.ok(close(normalize([-1, 1, 1, 1]), [0.5, -0.5, -0.5, -0.5]), 'q and -q: the one with w >= 0');
  assert.ok(!Object.is(normalize([-1, 0, 0, 0])[1], -0), 'no -0');
  assert.equal(normalize([0, 0, 0, 0]), null);
  assert.equal(normalize([1, NaN, 0, 0]), null);
  assert.equal(normalize([1, Infinity, 0, 0]), null);
  assert.equal(normalize([1, 0, 0]), null);
  assert.deepEqual(rounded([0.1234567891, -0.0000001, 1, 0]), [0.123457, 0, 1, 0]);
});

test('axis-angle to quaternion, products, angles and deltas (z-up world frame)', () => {
  const h = Math.SQRT1_2;
  assert.ok(close(fromAxisAngle([0, 0, 1], Math.PI / 2), [h, 0, 0, h]));
  assert.ok(close(fromAxisAngle([0, 0, 5], Math.PI / 2), [h, 0, 0, h]), 'the axis is normalised');
  assert.ok(close(fromAxisAngle([1, 0, 0], 0), IDENTITY));
  assert.equal(fromAxisAngle([0, 0, 0], 1), null);
  assert.equal(fromAxisAngle([0, 0, 1], NaN), null);
  assert.ok(Math.abs(angleBetween(IDENTITY, fromAxisAngle([0, 0, 1], 0.3)) - 0.3) < 1e-12);
  assert.ok(Math.abs(angleBetween(fromAxisAngle([0, 1, 0], 2.5), fromAxisAngle([0, 1, 0], -2.5)) - (2 * Math.PI - 5)) < 1e-9, 'the short way');
  const a = fromAxisAngle([0, 0, 1], 0.2);
  const b = fromAxisAngle([0, 0, 1], 0.1);
  assert.ok(close(normalize(multiply(a, b)), fromAxisAngle([0, 0, 1], 0.3)));
  // a rotation about x then one about z: multiply(z, x) applies x first
  const x90 = fromAxisAngle([1, 0, 0], Math.PI / 2);
  const z90 = fromAxisAngle([0, 0, 1], Math.PI / 2);
  assert.ok(close(normalize(multiply(z90, x90)), normalize([0.5, 0.5, 0.5, 0.5])));
  assert.ok(close(normalize(multiply(a, conjugate(a))), IDENTITY));
  // worldDelta: the world-frame rotation from one orientation to another
  const from = fromAxisAngle([1, 1, 0], 0.7);
  const to = normalize(multiply(fromAxisAngle([0, 0, 1], 0.3), from));
  const d = worldDelta(from, to);
  assert.ok(close(d, fromAxisAngle([0, 0, 1], 0.3), 1e-12));
  const aa = toAxisAngle(d);
  assert.ok(close(aa.axis, [0, 0, 1], 1e-9) && Math.abs(aa.angle - 0.3) < 1e-12);
  assert.deepEqual(toAxisAngle(IDENTITY), { axis: [0, 0, 1], angle: 0 });
});

test('typed inputs: numbers, axis + angle, quaternion, steps, speed, view; messages name the problem', () => {
  assert.deepEqual(parseNumber(' 0.25 ', 'angle'), { value: 0.25 });
  assert.deepEqual(parseNumber('-1e-3', 'x'), { value: -0.001 });
  assert.match(parseNumber('', 'angle').error, /^angle: enter a number/);
  assert.match(parseNumber('abc', 'angle').error, /"abc" is not a number/);
  assert.match(parseNumber('1e999', 'angle').error, /1e999 is not a finite number/);
  assert.match(parseNumber('Infinity', 'w').error, /not a finite number/);
  assert.match(parseNumber('NaN', 'w').error, /not a finite number/);

  assert.deepEqual(axisAngleControl({ axis: ['0', '0', '2'], angle: '0.3', relative: true }),
    { body: { action: 'set_goal', axis: [0, 0, 2], angle: 0.3, relative: true } }, 'sent as typed: the server normalises');
  assert.deepEqual(axisAngleControl({ axis: ['1', '0', '0'], angle: '-0.3', relative: false }).body.relative, false);
  const zero = axisAngleControl({ axis: ['0', '0', '0'], angle: '1', relative: false });
  assert.equal(zero.field, 'axis');
  assert.match(zero.error, /axis is zero/);
  assert.deepEqual(axisAngleControl({ axis: ['0', 'x', '1'], angle: '1' }), { error: 'axis y: "x" is not a number', field: 'axis' });
  assert.equal(axisAngleControl({ axis: ['0', '0', '1'], angle: 'inf' }).field, 'angle');

  assert.deepEqual(quaternionControl({ quaternion: ['1', '0', '0', '0'] }), { body: { action: 'set_goal', quaternion: [1, 0, 0, 0], relative: false } });
  assert.deepEqual(quaternionControl({ quaternion: ['3', '0', '0', '0'] }).body.quaternion, [3, 0, 0, 0], 'the norm is the server\'s to judge');
  const zq = quaternionControl({ quaternion: ['0', '0', '0', '0'] });
  assert.equal(zq.field, 'quaternion');
  assert.match(zq.error, /quaternion is zero/);
  assert.match(quaternionControl({ quaternion: ['1', '', '0', '0'] }).error, /^quaternion x: enter a number/);
  assert.match(quaternionControl({ quaternion: ['1', '0', '1e400', '0'] }).error, /quaternion y: 1e400 is not a finite number/);

  assert.deepEqual(stepControl('10'), { body: { action: 'step', steps: 10 } });
  for (const bad of ['0', '601', '2.5', '-1', 'x']) assert.equal(stepControl(bad).field, 'steps', bad);
  assert.deepEqual(speedControl('0.05'), { body: { action: 'speed', factor: 0.05 } });
  assert.equal(speedControl('9').field, 'factor');
  assert.deepEqual(viewControl('top'), { body: { action: 'view', name: 'top' } });
  assert.equal(viewControl('back').field, 'name');
  assert.deepEqual(VIEWS, ['oblique', 'front', 'side', 'top']);
  assert.ok(SPEEDS[0] === 0.05 && SPEEDS[SPEEDS.length - 1] === 8 && SPEEDS.includes(1));
  assert.equal(describeControl({ action: 'set_goal', axis: [0, 0, 1], angle: 0.3, relative: true }), 'goal 0.3 rad about [0, 0, 1] relative');
  assert.equal(describeControl({ action: 'set_goal', random: true }), 'random goal');
  assert.equal(describeControl({ action: 'step', steps: 4 }), 'step 4');
  assert.equal(formatAngle(Math.PI / 2), '1.571 rad (90.0°)');
  assert.equal(formatAngle(undefined), '—');
});

test('goalAfter: where the gizmo goes after a goal control', () => {
  const shown = fromAxisAngle([0, 0, 1], 0.5);
  const abs = fromAxisAngle([1, 0, 0], 0.4);
  assert.ok(close(goalAfter({ action: 'set_goal', quaternion: abs.map((c) => 2 * c) }, shown), abs), 'absolute: the goal itself (unit)');
  assert.ok(close(goalAfter({ action: 'set_goal', axis: [0, 0, 3], angle: 0.3, relative: true }, shown), fromAxisAngle([0, 0, 1], 0.8), 1e-12),
    'relative: applied to the goal shown');
  assert.ok(close(goalAfter({ action: 'set_goal', axis: [1, 0, 0], angle: 0.4, relative: false }, shown), abs));
  assert.equal(goalAfter({ action: 'set_goal', random: true }, shown), null, 'random: unknown here');
  assert.equal(goalAfter({ action: 'pause' }, shown), null);
});

test('framePollDelay: twice per frame while running, slower paused or queued, none once ended', () => {
  assert.equal(framePollDelay({ state: 'running', frameRate: 15 }), 33);
  assert.equal(framePollDelay({ state: 'running', frameRate: 60 }), 15, 'at most every 15 ms');
  assert.equal(framePollDelay({ state: 'running', frameRate: 1 }), 250, 'at least every 250 ms');
  assert.equal(framePollDelay({ state: 'running' }), 33, 'the contract\'s default frame rate');
  assert.equal(framePollDelay({ state: 'running', paused: true, frameRate: 15 }), 250);
  assert.equal(framePollDelay({ state: 'queued', frameRate: 15 }), 1000);
  assert.equal(framePollDelay({ state: 'running', frameRate: 15, eager: true }), 5, 'a control waits for its frame');
  assert.equal(framePollDelay({ state: 'queued', eager: true }), 1000, 'not before the session runs');
  for (const s of ['succeeded', 'failed', 'cancelled', 'interrupted']) assert.equal(framePollDelay({ state: s }), null, s);
});

test('LatencyTracker: send time to the first frame shown past the applied tick, whatever the order', () => {
  const t = new LatencyTracker();
  // frames before the control: none counts
  assert.deepEqual(t.frameShown(10, 100), []);
  assert.equal(t.controlSent(1, 120), null, 'sent: not applied yet');
  assert.equal(t.controlApplied(1, 12), null, 'applied at tick 12: no frame past it yet');
  assert.deepEqual(t.frameShown(12, 160), [], 'the frame of the applied tick itself does not show the reaction');
  const [r] = t.frameShown(13, 175);
  assert.deepEqual(r, { id: 1, tick: 12, step: 13, sentAt: 120, shownAt: 175, latency: 55 });
  assert.deepEqual(t.latencies, [55]);
  assert.equal(t.pending, 0);

  // the applied event before the POST's answer; the frame already shown before the event
  assert.equal(t.controlApplied(2, 20), null);
  assert.deepEqual(t.frameShown(21, 300), []);
  const r2 = t.controlSent(2, 250);
  assert.equal(r2.latency, 50, 'a frame shown before the answer counts (display 300 - send 250)');
  // a frame past the tick but shown before the send does not count
  t.frameShown(40, 400);
  t.controlSent(3, 410);
  assert.equal(t.controlApplied(3, 30), null, 'the frame of step 40 was shown before the control was sent');
  assert.equal(t.frameShown(41, 450)[0].latency, 40);
  // ids this page did not send are ignored, and kept only a while
  const small = new LatencyTracker({ keepApplied: 3, keepFrames: 4 });
  for (let id = 100; id < 110; id++) small.controlApplied(id, id);
  assert.ok(small.applied.size <= 4);
  for (let s = 0; s < 10; s++) small.frameShown(s, s);
  assert.equal(small.frames.length, 4);
  assert.deepEqual(t.latencies, [55, 50, 40]);
  assert.equal(t.controlApplied(NaN, 1), null);
});

test('latencyStats: median, p90 (nearest rank), n', () => {
  assert.deepEqual(latencyStats([]), { n: 0, median: null, p90: null, min: null, max: null });
  assert.deepEqual(latencyStats([30]), { n: 1, median: 30, p90: 30, min: 30, max: 30 });
  assert.deepEqual(latencyStats([40, 10, 30, 20]), { n: 4, median: 25, p90: 40, min: 10, max: 40 });
  const ten = [1, 2, 3, 4, 5, 6, 7, 8, 9, 10];
  assert.equal(latencyStats(ten).p90, 9);
  assert.equal(latencyStats([...ten, NaN]).n, 10);
});
