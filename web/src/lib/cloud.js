// Decoder of the server's binary point-cloud format (engine/geometry/cloud_codec.h):
//
//   "RCLD" | u32 version = 1 | u32 count | u32 stride = 3 | u32 groups | groups x u32 sizes
//   | count x 3 float32 xyz | count x 3 uint8 rgb            (all little-endian)
//
// The header is 20 + 4 * groups bytes, so the xyz block is 4-byte aligned and can be viewed in
// place on little-endian machines (every browser platform in practice).

export const CLOUD_MAGIC = 'RCLD';
export const CLOUD_VERSION = 1;

const LITTLE_ENDIAN = new Uint8Array(new Uint16Array([1]).buffer)[0] === 1;

export class CloudFormatError extends Error {}

/**
 * @param {ArrayBuffer} buffer
 * @returns {{count: number, groups: number[], positions: Float32Array, colors: Uint8Array}}
 */
export function decodeCloud(buffer) {
  if (!(buffer instanceof ArrayBuffer)) throw new CloudFormatError('expected an ArrayBuffer');
  if (buffer.byteLength < 20) throw new CloudFormatError(`cloud too short: ${buffer.byteLength} bytes`);
  const view = new DataView(buffer);
  const magic = String.fromCharCode(view.getUint8(0), view.getUint8(1), view.getUint8(2), view.getUint8(3));
  if (magic !== CLOUD_MAGIC) throw new CloudFormatError(`bad magic ${JSON.stringify(magic)}`);
  const version = view.getUint32(4, true);
  if (version !== CLOUD_VERSION) throw new CloudFormatError(`unsupported cloud version ${version}`);
  const count = view.getUint32(8, true);
  const stride = view.getUint32(12, true);
  if (stride !== 3) throw new CloudFormatError(`unsupported stride ${stride}`);
  const ngroups = view.getUint32(16, true);
  const header = 20 + 4 * ngroups;
  const expected = header + 15 * count;
  if (buffer.byteLength !== expected) {
    throw new CloudFormatError(`cloud of ${count} points in ${ngroups} groups needs ${expected} bytes, got ${buffer.byteLength}`);
  }
  const groups = [];
  let total = 0;
  for (let g = 0; g < ngroups; g++) {
    const n = view.getUint32(20 + 4 * g, true);
    groups.push(n);
    total += n;
  }
  if (total !== count) throw new CloudFormatError(`group sizes sum to ${total}, header says ${count}`);

  let positions;
  if (LITTLE_ENDIAN) {
    positions = new Float32Array(buffer, header, 3 * count);
  } else {
    positions = new Float32Array(3 * count);
    for (let i = 0; i < 3 * count; i++) positions[i] = view.getFloat32(header + 4 * i, true);
  }
  const colors = new Uint8Array(buffer, header + 12 * count, 3 * count);
  return { count, groups, positions, colors };
}

/** Axis-aligned bounds and the bounding sphere of the positions (finite values only). */
export function cloudBounds(positions) {
  const min = [Infinity, Infinity, Infinity];
  const max = [-Infinity, -Infinity, -Infinity];
  for (let i = 0; i + 2 < positions.length; i += 3) {
    for (let k = 0; k < 3; k++) {
      const v = positions[i + k];
      if (!Number.isFinite(v)) continue;
      if (v < min[k]) min[k] = v;
      if (v > max[k]) max[k] = v;
    }
  }
  if (!(min[0] <= max[0])) return { min: [0, 0, 0], max: [0, 0, 0], center: [0, 0, 0], radius: 0, empty: true };
  return boxBounds(min, max);
}

function boxBounds(min, max) {
  const center = [0, 1, 2].map((k) => (min[k] + max[k]) / 2);
  const radius = Math.hypot(max[0] - min[0], max[1] - min[1], max[2] - min[2]) / 2;
  return { min, max, center, radius };
}

/** The box holding every one of the bounds (cloudBounds), empty ones left out: one framing for
 * clouds shown side by side at one scale. */
export function unionBounds(list) {
  const min = [Infinity, Infinity, Infinity];
  const max = [-Infinity, -Infinity, -Infinity];
  for (const b of list) {
    if (!b || b.empty) continue;
    for (let k = 0; k < 3; k++) {
      min[k] = Math.min(min[k], b.min[k]);
      max[k] = Math.max(max[k], b.max[k]);
    }
  }
  if (!(min[0] <= max[0])) return { min: [0, 0, 0], max: [0, 0, 0], center: [0, 0, 0], radius: 0, empty: true };
  return boxBounds(min, max);
}

// Distinct colours for per-cloud display (Okabe-Ito, colour-blind safe), as 0-255 rgb.
export const GROUP_PALETTE = [
  [0, 114, 178], [230, 159, 0], [0, 158, 115], [204, 121, 167],
  [86, 180, 233], [213, 94, 0], [240, 228, 66], [80, 80, 80],
];

/** rgb (uint8, 3 per point) painting each group in its palette colour. */
export function groupColors(groups, count) {
  const out = new Uint8Array(3 * count);
  let p = 0;
  groups.forEach((n, g) => {
    const c = GROUP_PALETTE[g % GROUP_PALETTE.length];
    for (let i = 0; i < n && p < count; i++, p++) out.set(c, 3 * p);
  });
  return out;
}
