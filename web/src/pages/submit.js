// Submit a job: pick a kind (GET /api/kinds) or a preset (GET /api/presets, when the server
// has it), edit the config in a form generated from the kind's schema or as raw JSON, and
// POST /api/jobs. A 422 answer names the offending field (`config.optimizer.lr`): the error is
// shown on that field. The answer to a live session's submission (`sim.interactive`) carries its
// control token, given only then: it is kept for this tab (api.js setControlToken), so the job
// page that opens next can send the session's controls.

import { ApiError, apiPath, get, idempotencyKey, post, setControlToken } from '../api.js';
import { normalizePresets } from '../lib/jobs.js';
import { defaultsOf } from '../lib/schema.js';
import { h, setChildren } from '../ui/dom.js';
import { SchemaForm } from '../ui/schema_form.js';

export function mountSubmit(root, params) {
  let alive = true;
  let kinds = [];
  let presets = [];
  let form = null;
  let mode = 'form';
  let key = idempotencyKey();

  const kindSel = h('select', { id: 'submit-kind', required: true });
  const presetSel = h('select', { id: 'submit-preset' }, h('option', { value: '' }, '(none)'));
  const presetField = h('div', { className: 'field', hidden: true, dataset: { field: 'preset' } },
    h('label', { htmlFor: 'submit-preset' }, 'Preset'), presetSel,
    h('p', { className: 'hint' }, 'A spec from the server\'s configs/ folder; it fills in the kind, name and config.'));
  const description = h('p', { className: 'kind-description' });
  const nameInput = h('input', { type: 'text', id: 'submit-name', placeholder: 'optional label', autocomplete: 'off' });
  const nameMsg = h('p', { className: 'field-error', role: 'alert' });
  const kindMsg = h('p', { className: 'field-error', role: 'alert' });
  const formHost = h('div', { className: 'config-form' });
  const jsonEditor = h('textarea', { id: 'submit-json', className: 'mono json-editor', rows: 18, spellcheck: 'false', hidden: true, 'aria-label': 'job spec as JSON' });
  const modeBtn = h('button', { type: 'button', className: 'secondary', id: 'toggle-json', 'aria-pressed': 'false', onclick: () => toggleMode() }, 'Edit as JSON');
  const resetBtn = h('button', { type: 'button', className: 'secondary', onclick: () => resetConfig() }, 'Reset to defaults');
  const submitBtn = h('button', { type: 'submit', id: 'submit-button' }, 'Submit job');
  const banner = h('div', { className: 'banner error', role: 'alert', hidden: true });

  const kindField = h('div', { className: 'field', dataset: { field: 'kind' } }, h('label', { htmlFor: 'submit-kind' }, 'Kind'), kindSel, kindMsg);
  const nameField = h('div', { className: 'field', dataset: { field: 'name' } }, h('label', { htmlFor: 'submit-name' }, 'Name'), nameInput, nameMsg);
  const el = h('form', { className: 'submit', noValidate: true, onsubmit: (e) => { e.preventDefault(); submit(); } },
    h('div', { className: 'submit-top' }, kindField, presetField, nameField),
    description,
    h('div', { className: 'section-head' }, h('h2', {}, 'Config'), h('div', { className: 'actions' }, resetBtn, modeBtn)),
    formHost, jsonEditor, banner,
    h('div', { className: 'actions' }, submitBtn));
  root.append(h('div', { className: 'page-head' }, h('h1', {}, 'New job')), el);

  kindSel.addEventListener('change', () => {
    presetSel.value = '';
    showKind(kindSel.value, undefined);
  });
  presetSel.addEventListener('change', () => {
    const p = presets[Number(presetSel.value)];
    if (!p) return;
    kindSel.value = p.spec.kind;
    nameInput.value = p.spec.name ?? '';
    showKind(p.spec.kind, p.spec.config);
  });

  const kindOf = (name) => kinds.find((k) => k.kind === name);
  const defaultsFor = (k) => (k?.defaults && typeof k.defaults === 'object' ? k.defaults : defaultsOf(k?.schema));

  function showKind(name, config) {
    clearErrors();
    const k = kindOf(name);
    description.textContent = k?.description ?? '';
    const start = { ...defaultsFor(k), ...(config ?? {}) };
    form = new SchemaForm(k?.schema ?? { properties: {} }, start, 'config');
    setChildren(formHost, form.el);
    if (mode === 'json') jsonEditor.value = JSON.stringify(specFromForm(false), null, 2);
    key = idempotencyKey();
  }

  function resetConfig() {
    showKind(kindSel.value, undefined);
  }

  function specFromForm(strict) {
    const { value, errors } = form ? form.value() : { value: {}, errors: [] };
    if (strict && errors.length) return { errors };
    const spec = { kind: kindSel.value };
    if (nameInput.value.trim()) spec.name = nameInput.value.trim();
    spec.config = value;
    return strict ? { spec } : spec;
  }

  function toggleMode() {
    clearErrors();
    if (mode === 'form') {
      const { spec, errors } = specFromForm(true);
      if (errors) return showFormErrors(errors);
      jsonEditor.value = JSON.stringify(spec, null, 2);
      mode = 'json';
    } else {
      let spec;
      try {
        spec = JSON.parse(jsonEditor.value);
      } catch (e) {
        return showBanner(`The JSON does not parse: ${e.message}`);
      }
      if (!spec || typeof spec !== 'object' || typeof spec.kind !== 'string' || !kindOf(spec.kind)) {
        return showBanner('The JSON needs a "kind" the server knows to be shown as a form.');
      }
      kindSel.value = spec.kind;
      nameInput.value = typeof spec.name === 'string' ? spec.name : '';
      mode = 'form';
      showKind(spec.kind, spec.config);
    }
    jsonEditor.hidden = mode !== 'json';
    formHost.hidden = mode === 'json';
    resetBtn.hidden = mode === 'json';
    modeBtn.textContent = mode === 'json' ? 'Edit as form' : 'Edit as JSON';
    modeBtn.setAttribute('aria-pressed', String(mode === 'json'));
  }

  function clearErrors() {
    banner.hidden = true;
    banner.textContent = '';
    for (const [f, m] of [[kindField, kindMsg], [nameField, nameMsg]]) {
      f.classList.remove('invalid');
      m.textContent = '';
    }
    form?.clearErrors();
  }

  function showBanner(text) {
    banner.textContent = text;
    banner.hidden = false;
  }

  function showFormErrors(errors) {
    for (const e of errors) form.showError(e.path, e.message);
    showBanner(`Fix ${errors.length === 1 ? 'the field' : `${errors.length} fields`} marked in red.`);
  }

  function showFieldError(field, message) {
    if (field === 'kind' || field === 'name') {
      const [f, m] = field === 'kind' ? [kindField, kindMsg] : [nameField, nameMsg];
      f.classList.add('invalid');
      m.textContent = message;
      return true;
    }
    return mode === 'form' && form ? form.showError(field, message) : false;
  }

  async function submit() {
    clearErrors();
    let spec;
    if (mode === 'json') {
      try {
        spec = JSON.parse(jsonEditor.value);
      } catch (e) {
        return showBanner(`The JSON does not parse: ${e.message}`);
      }
    } else {
      const r = specFromForm(true);
      if (r.errors) return showFormErrors(r.errors);
      spec = r.spec;
    }
    submitBtn.disabled = true;
    try {
      const created = await post(apiPath('submitJob'), spec, { headers: { 'Idempotency-Key': key } });
      const id = created?.id;
      if (id === undefined || id === null) throw new ApiError(500, { title: 'The server did not return the new job\'s id' });
      if (typeof created.control_token === 'string' && created.control_token) setControlToken(id, created.control_token);
      key = idempotencyKey();
      location.hash = `#/jobs/${encodeURIComponent(String(id))}`;
    } catch (e) {
      if (!alive) return;
      if (e instanceof ApiError && (e.errors.length || e.field)) {
        // every problem on its field; those without a field on the form go in the banner
        const list = e.errors.length ? e.errors : [{ field: e.field, detail: e.detail || e.title }];
        const unshown = list.filter((p) => !showFieldError(p.field, p.detail || e.title));
        const head = e.title || 'Invalid configuration';
        showBanner(unshown.length
          ? `${head}: ${unshown.map((p) => `${p.field}: ${p.detail}`).join('; ')}`
          : `${head}: ${list.map((p) => p.field).join(', ')}`);
      } else {
        showBanner(e instanceof ApiError && e.status ? `${e.status} ${e.title}${e.detail ? `: ${e.detail}` : ''}` : String(e.message || e));
      }
      // a changed spec is a new request: a new key once the user edits
      key = idempotencyKey();
    } finally {
      submitBtn.disabled = false;
    }
  }

  (async () => {
    try {
      const doc = await get(apiPath('listKinds'));
      kinds = (Array.isArray(doc) ? doc : []).filter((k) => k && typeof k.kind === 'string');
    } catch (e) {
      return showBanner(`Cannot load the job kinds: ${e.message}`);
    }
    if (!alive) return;
    setChildren(kindSel, kinds.map((k) => h('option', { value: k.kind }, k.kind)));
    try {
      presets = normalizePresets(await get(apiPath('listPresets'))).filter((p) => kindOf(p.spec.kind));
    } catch {
      presets = []; // no presets to offer: the selector stays hidden
    }
    if (!alive) return;
    if (presets.length) {
      presetSel.append(...presets.map((p, i) => h('option', { value: String(i), title: p.title }, p.label)));
      presetField.hidden = false;
    }
    const wantKind = params.get('kind');
    const wantPreset = params.get('preset');
    const pi = presets.findIndex((p) => p.label === wantPreset);
    if (pi >= 0) {
      presetSel.value = String(pi);
      presetSel.dispatchEvent(new Event('change'));
    } else if (kinds.length) {
      kindSel.value = kindOf(wantKind) ? wantKind : kinds[0].kind;
      showKind(kindSel.value, undefined);
    } else {
      showBanner('The server has no job kinds.');
    }
  })();

  return () => {
    alive = false;
  };
}
