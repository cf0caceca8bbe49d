// Unit tests of the dashboard's DOM-free modules (web/src/lib), run by node's test runner.
// The mock server's cloud encoder is the independent writer of the binary format here; the
// engine's own encoder is tested against the same layout in the C++ tests.

import { test } from 'node:test';
import assert from 'node:assert/strict';
import { decodeCloud, cloudBounds, groupColors, GROUP_PALETTE, CloudFormatError } from '../../web/src/lib/cloud.js';
import { Series, SeriesSet, ema } from '../../web/src/lib/series.js';
import { normalizeJob, normalizeJobList, normalizeMetrics, parseMetricsCsv, normalizeArtifacts, normalizePresets, estimateEta, isTerminal } from '../../web/src/lib/jobs.js';
import { fieldKind, parseList, nearestField, splitPath, constraintHint, defaultsOf } from '../../web/src/lib/schema.js';
import { formatBytes, formatDuration, formatNumber, toDate } from '../../web/src/lib/format.js';
import { encodeCloud } from './mock_server.mjs';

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

test('ema is debiased and passes non-finite values through', () => {
  assert.deepEqual(ema([1, 2, 3], 0), [1, 2, 3]);
  const e = ema([4, 4, 4], 0.9);
  for (const v of e) assert.ok(Math.abs(v - 4) < 1e-12, 'a constant stays constant');
  const n = ema([1, NaN, 1], 0.5);
  assert.ok(Number.isNaN(n[1]));
  assert.ok(Math.abs(n[2] - 1) < 1e-12);
});

test('normalizeJob accepts the shapes the server may send', () => {
  const a = normalizeJob({ id: 7, kind: 'k', state: 'RUNNING', progress: { fraction: 0.25, message: 'm', eta_s: 12 }, created_at: 1700000000 });
  assert.equal(a.id, '7');
  assert.equal(a.state, 'running');
  assert.equal(a.fraction, 0.25);
  assert.equal(a.message, 'm');
  assert.equal(a.eta, 12);
  assert.equal(a.created.getTime(), 1700000000000);
  const b = normalizeJob({ id: 'x', status: 'succeeded', spec: { kind: 'assets.sample', name: 'n' } });
  assert.equal(b.kind, 'assets.sample');
  assert.equal(b.name, 'n');
  assert.equal(b.fraction, 1);
  assert.equal(normalizeJob({ progress: 3 }).fraction, 1);
  assert.equal(normalizeJob({}).fraction, null);
  assert.equal(normalizeJobList([{ id: 1 }]).jobs.length, 1);
  assert.equal(normalizeJobList({ jobs: [{ id: 1 }, { id: 2 }], total: 9 }).total, 9);
  assert.ok(isTerminal('interrupted'));
  assert.ok(!isTerminal('running'));
});

test('estimateEta extrapolates when the server gives none', () => {
  const now = Date.parse('2026-01-01T00:01:00Z');
  const job = normalizeJob({ state: 'running', progress: 0.5, started_at: '2026-01-01T00:00:00Z' });
  assert.equal(estimateEta(job, now), 60);
  assert.equal(estimateEta(normalizeJob({ state: 'succeeded', eta_s: 5 }), now), null);
  assert.equal(estimateEta(normalizeJob({ state: 'running', eta_s: 5 }), now), 5);
});

test('normalizeMetrics reads points, series maps and CSV', () => {
  const want = [{ name: 'loss', step: 1, value: 0.5 }];
  assert.deepEqual(normalizeMetrics({ metrics: [{ step: 1, name: 'loss', value: 0.5, wall_time: 3 }] }), want);
  assert.deepEqual(normalizeMetrics([{ step: 1, name: 'loss', value: 0.5 }]), want);
  assert.deepEqual(normalizeMetrics({ series: { loss: [[1, 0.5]] } }), want);
  assert.deepEqual(normalizeMetrics({ metrics: { loss: [{ step: 1, value: 0.5 }] } }), want);
  assert.deepEqual(normalizeMetrics({ metrics: [{ step: 'x', name: 'loss', value: 1 }] }), []);
  assert.deepEqual(parseMetricsCsv('step,name,value,wall_time\n1,loss,0.5,3\n'), want);
});

test('normalizeArtifacts and normalizePresets', () => {
  assert.deepEqual(normalizeArtifacts({ artifacts: [{ path: 'a.ply', size: 3 }, 'b.png'] }), [{ path: 'a.ply', size: 3 }, { path: 'b.png', size: null }]);
  const p = normalizePresets([{ name: 'x_small', spec: { kind: 'k', name: 'N', config: { a: 1 } } }, { file: 'configs/y.json', kind: 'k2', config: {} }, { nope: 1 }]);
  assert.equal(p.length, 2);
  assert.equal(p[0].label, 'x_small');
  assert.equal(p[1].label, 'y');
  assert.equal(p[1].spec.kind, 'k2');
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
