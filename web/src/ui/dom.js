// A tiny element builder: h('a', {href: '#/', className: 'x', onclick}, 'text', child, ...).
// Properties are set as properties where the element has them (className, value, checked,
// onclick...), else as attributes (aria-*, data-*, for, role). null/false children are skipped.

export function h(tag, props = {}, ...children) {
  const el = document.createElement(tag);
  for (const [k, v] of Object.entries(props || {})) {
    if (v === undefined || v === null || v === false) continue;
    if (k === 'dataset') Object.assign(el.dataset, v);
    else if (k === 'style' && typeof v === 'object') Object.assign(el.style, v);
    else if (k.startsWith('on') && typeof v === 'function') el.addEventListener(k.slice(2), v);
    else if (k in el && !k.includes('-')) el[k] = v;
    else el.setAttribute(k, v === true ? '' : String(v));
  }
  append(el, children);
  return el;
}

function append(el, children) {
  for (const c of children) {
    if (c === null || c === undefined || c === false) continue;
    if (Array.isArray(c)) append(el, c);
    else el.append(c instanceof Node ? c : String(c));
  }
}

/** Replace an element's children. */
export function setChildren(el, ...children) {
  el.replaceChildren();
  append(el, children);
}

/** A state badge: <span class="badge state-running">running</span>. */
export function stateBadge(state) {
  const s = String(state || 'unknown');
  return h('span', { className: `badge state-${s.replace(/[^a-z0-9_-]/gi, '')}` }, s);
}

/** A progress bar with a text label (fraction null: indeterminate). */
export function progressBar(fraction, label = '') {
  const pct = fraction === null || fraction === undefined ? null : Math.round(fraction * 1000) / 10;
  const bar = h('div', {
    className: 'progress',
    role: 'progressbar',
    'aria-valuemin': '0',
    'aria-valuemax': '100',
    'aria-valuenow': pct === null ? undefined : String(pct),
    'aria-label': label || 'progress',
  }, h('div', { className: 'progress-fill', style: { width: `${pct ?? 0}%` } }));
  return bar;
}
