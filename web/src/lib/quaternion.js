// Unit quaternions as the API writes them, [w, x, y, z] (the sim's world frame is z-up),
// and the conversions to three.js, which orders them (x, y, z, w). DOM-free: the live session
// panel (ui/session_panel.js) and its goal gizmo (ui/goal_gizmo.js) build their goals with
// these, and tests/browser/unit.test.mjs checks them.

export const IDENTITY = Object.freeze([1, 0, 0, 0]);

const finite = (v) => typeof v === 'number' && Number.isFinite(v);

/** Euclidean norm of a vector (any length). */
export const norm = (v) => Math.hypot(...v);

/**
 * The unit quaternion of q ([w, x, y, z]), with w >= 0 (q and -q are one rotation; the
 * positive-w form keeps what the dashboard shows and sends stable). null for a zero or
 * non-finite q.
 */
export function normalize(q) {
  if (!Array.isArray(q) || q.length !== 4 || !q.every(finite)) return null;
  const n = norm(q);
  if (!(n > 1e-12) || !Number.isFinite(n)) return null;
  const s = q[0] < 0 ? -1 / n : 1 / n;
  return q.map((c) => c * s + 0); // + 0: no -0
}

/** The rotation by `angle` radians about `axis` ([x, y, z], any non-zero length). null for a
 * zero or non-finite axis or angle. */
export function fromAxisAngle(axis, angle) {
  if (!Array.isArray(axis) || axis.length !== 3 || !axis.every(finite) || !finite(angle)) return null;
  const n = norm(axis);
  if (!(n > 1e-12)) return null;
  const s = Math.sin(angle / 2) / n;
  return normalize([Math.cos(angle / 2), axis[0] * s, axis[1] * s, axis[2] * s]);
}

/** The product a * b (apply b, then a), both [w, x, y, z]. */
export function multiply(a, b) {
  const [aw, ax, ay, az] = a;
  const [bw, bx, by, bz] = b;
  return [
    aw * bw - ax * bx - ay * by - az * bz,
    aw * bx + ax * bw + ay * bz - az * by,
    aw * by - ax * bz + ay * bw + az * bx,
    aw * bz + ax * by - ay * bx + az * bw,
  ];
}

/** The inverse of a unit quaternion. */
export const conjugate = (q) => [q[0], -q[1], -q[2], -q[3]];

/** The geodesic angle between two orientations (radians, 0..pi): d_R of the sim's metrics. */
export function angleBetween(a, b) {
  const ua = normalize(a);
  const ub = normalize(b);
  if (!ua || !ub) return NaN;
  const dot = Math.abs(ua[0] * ub[0] + ua[1] * ub[1] + ua[2] * ub[2] + ua[3] * ub[3]);
  return 2 * Math.acos(Math.min(1, dot));
}

/** The rotation that takes orientation `from` to `to` in the world frame (to = delta * from). */
export const worldDelta = (from, to) => normalize(multiply(to, conjugate(from)));

/** {axis: [x, y, z] unit, angle: 0..pi} of a quaternion (axis z for the identity). */
export function toAxisAngle(q) {
  const u = normalize(q);
  if (!u) return null;
  const s = Math.hypot(u[1], u[2], u[3]);
  if (s < 1e-12) return { axis: [0, 0, 1], angle: 0 };
  return { axis: [u[1] / s, u[2] / s, u[3] / s], angle: 2 * Math.atan2(s, u[0]) };
}

/** three.js order (x, y, z, w) from the API's [w, x, y, z]. */
export const toThree = (q) => [q[1], q[2], q[3], q[0]];

/** The API's [w, x, y, z] from three.js' (x, y, z, w) (an array or a THREE.Quaternion). */
export function fromThree(q) {
  const [x, y, z, w] = Array.isArray(q) ? q : [q.x, q.y, q.z, q.w];
  return [w, x, y, z];
}

/** A quaternion rounded for display and for the request body (`digits` decimals). */
export const rounded = (q, digits = 6) => q.map((c) => Number(c.toFixed(digits)) + 0);
