// The layout of the job page's point-cloud panel, from the cloud snapshots a job has published
// (DOM-free; ui/cloud_panel.js draws it). A vision policy's evaluation publishes its observed
// and its goal cloud as `<base>_current` and `<base>_goal`: the newest of the two is shown as a
// pair, side by side. Every other cloud is a single, shown in the one viewer as before (the
// newest, or the one of the chosen name).

const PAIR_NAME = /^(.+)_(current|goal)$/;

/** {base, role: 'current'|'goal'} for a name of a pair's half, else null. */
export function pairPart(name) {
  const m = PAIR_NAME.exec(String(name ?? ''));
  return m ? { base: m[1], role: m[2] } : null;
}

const sidOf = (s) => {
  const n = Number(s.sid);
  return Number.isFinite(n) ? n : -Infinity;
};

/** True when snapshot b is newer than a: a later step, or the same step published later (sid). */
export const isNewer = (a, b) => b.step > a.step || (b.step === a.step && sidOf(b) > sidOf(a));

/** The newest cloud snapshot of each name (other kinds ignored). */
export function newestByName(snapshots) {
  const out = new Map();
  for (const s of snapshots) {
    if (!s || s.kind !== 'cloud') continue;
    const prev = out.get(s.name);
    if (!prev || isNewer(prev, s)) out.set(s.name, s);
  }
  return out;
}

const newest = (items, snapOf) => items.reduce((best, x) => (!best || isNewer(snapOf(best), snapOf(x)) ? x : best), null);

/**
 * The panel's layout.
 * @param {{sid: string, kind: string, name: string, step: number}[]} snapshots any order,
 *   several steps per name (lib/jobs.js normalizeSnapshot)
 * @param {{pair?: string, single?: string, keepPair?: string}} [choice] the pair (base) and
 *   single (name) chosen in the panel's selectors ('' = the newest); keepPair: the pair shown
 *   now, kept while no other pair is strictly newer (two pairs updated in the same step do not
 *   take turns)
 * @returns {{pairs: {base: string, current: object, goal: object, step: number}[],
 *   singles: object[], pair: object|null, single: object|null}} pairs by base and singles by
 *   name; `pair` and `single`: what the panel shows (null: nothing of that sort)
 */
export function cloudLayout(snapshots, { pair = '', single = '', keepPair = '' } = {}) {
  const byName = newestByName(snapshots);
  const halves = new Map();
  for (const [name, s] of byName) {
    const p = pairPart(name);
    if (!p) continue;
    if (!halves.has(p.base)) halves.set(p.base, {});
    halves.get(p.base)[p.role] = s;
  }
  const pairs = [];
  const singles = [];
  for (const [name, s] of byName) {
    const p = pairPart(name);
    const h = p ? halves.get(p.base) : null;
    if (h && h.current && h.goal) {
      if (p.role === 'current') {
        const latest = isNewer(h.current, h.goal) ? h.goal : h.current;
        pairs.push({ base: p.base, current: h.current, goal: h.goal, step: Math.max(h.current.step, h.goal.step), latest });
      }
    } else {
      singles.push(s); // a half without its partner (yet) shows as any other cloud
    }
  }
  pairs.sort((a, b) => (a.base < b.base ? -1 : a.base > b.base ? 1 : 0));
  singles.sort((a, b) => (a.name < b.name ? -1 : a.name > b.name ? 1 : 0));

  let shownPair = pair ? pairs.find((p) => p.base === pair) ?? null : null;
  if (!shownPair) {
    shownPair = newest(pairs, (p) => p.latest);
    const kept = keepPair ? pairs.find((p) => p.base === keepPair) : null;
    if (kept && shownPair && !(shownPair.step > kept.step)) shownPair = kept;
  }
  let shownSingle = single ? singles.find((s) => s.name === single) ?? null : null;
  if (!shownSingle) shownSingle = newest(singles, (s) => s);
  return {
    pairs: pairs.map(({ latest, ...p }) => p),
    singles,
    pair: shownPair ? { base: shownPair.base, current: shownPair.current, goal: shownPair.goal, step: shownPair.step } : null,
    single: shownSingle,
  };
}
