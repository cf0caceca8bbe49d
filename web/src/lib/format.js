// Small formatting helpers (no DOM).

/** A timestamp (ISO string, unix seconds or unix milliseconds) as a Date, or null. */
export function toDate(t) {
  if (t === null || t === undefined || t === '') return null;
  if (typeof t === 'number') return new Date(t < 1e11 ? t * 1000 : t);
  if (typeof t === 'string' && /^\d+(\.\d+)?$/.test(t)) return toDate(Number(t));
  const d = new Date(t);
  return Number.isNaN(d.getTime()) ? null : d;
}

const pad = (n) => String(n).padStart(2, '0');

/** "2026-11-01 14:03:07" in local time; "" for no date. */
export function formatDateTime(t) {
  const d = toDate(t);
  if (!d) return '';
  return `${d.getFullYear()}-${pad(d.getMonth() + 1)}-${pad(d.getDate())} ${pad(d.getHours())}:${pad(d.getMinutes())}:${pad(d.getSeconds())}`;
}

/** "4 s", "3 min 20 s", "2 h 05 min". */
export function formatDuration(seconds) {
  if (!Number.isFinite(seconds) || seconds < 0) return '';
  const s = Math.round(seconds);
  if (s < 60) return `${s} s`;
  if (s < 3600) return `${Math.floor(s / 60)} min ${pad(s % 60)} s`;
  const h = Math.floor(s / 3600);
  if (h < 48) return `${h} h ${pad(Math.floor((s % 3600) / 60))} min`;
  return `${Math.floor(h / 24)} d ${h % 24} h`;
}

/** "812 B", "1.4 KiB", "3.2 MiB". */
export function formatBytes(n) {
  if (!Number.isFinite(n) || n < 0) return '';
  if (n < 1024) return `${n} B`;
  const units = ['KiB', 'MiB', 'GiB', 'TiB'];
  let v = n / 1024;
  let i = 0;
  while (v >= 1024 && i < units.length - 1) {
    v /= 1024;
    i++;
  }
  return `${v < 10 ? v.toFixed(1) : Math.round(v)} ${units[i]}`;
}

/** Compact number for chart legends and tables. */
export function formatNumber(v) {
  if (v === null || v === undefined || !Number.isFinite(v)) return v === null || v === undefined ? '' : String(v);
  const a = Math.abs(v);
  if (a !== 0 && (a < 1e-3 || a >= 1e6)) return v.toExponential(3).replace(/\.?0+e/, 'e'); // 5e-4, 2.98e+7
  return String(Number(v.toPrecision(5)));
}

/** The last `n` lines of a text (a trailing newline does not count as a line). */
export function lastLines(text, n) {
  const lines = text.split('\n');
  return lines.length > n + 1 ? lines.slice(-n - 1).join('\n') : text;
}
