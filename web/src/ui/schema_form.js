// A form generated from a kind's config schema: numbers, booleans, enums as selects, arrays
// of scalars as comma lists, nested objects as fieldsets, nullable fields with a "none" box,
// anything else as a small JSON editor. Every field's wrapper carries data-field="config.x.y"
// (the server's error path), so an error can be shown on the field it names.

import {
  constraintHint,
  fieldKind,
  formatList,
  initialValue,
  nearestField,
  parseList,
  parseNumber,
} from '../lib/schema.js';
import { h } from './dom.js';

let uid = 0;

export class SchemaForm {
  /**
   * @param {object} schema object schema of the config
   * @param {object} value starting config (missing keys take the schema's defaults)
   * @param {string} root path prefix of the fields ("config")
   */
  constructor(schema, value, root = 'config') {
    this.root = root;
    /** @type {Map<string, {wrap: HTMLElement, input: HTMLElement, message: HTMLElement}>} */
    this.fields = new Map();
    this.readers = [];
    this.el = h('div', { className: 'schema-form' });
    this.read = this.buildObject(this.el, schema, value ?? {}, root);
  }

  /** {value, errors: [{path, message}]}: the config as the form holds it. */
  value() {
    const errors = [];
    const value = this.read(errors);
    return { value, errors };
  }

  buildObject(parent, schema, value, path) {
    const readers = [];
    for (const [key, sub] of Object.entries(schema?.properties ?? {})) {
      const p = `${path}.${key}`;
      const v = initialValue(sub, value?.[key]);
      if (fieldKind(sub) === 'object' && !(sub.nullable && v === null)) {
        const fs = h('fieldset', { className: 'field-group', dataset: { field: p } },
          h('legend', {}, key), sub.description ? h('p', { className: 'hint' }, sub.description) : null);
        const message = h('p', { className: 'field-error', role: 'alert' });
        fs.append(message);
        this.fields.set(p, { wrap: fs, input: fs, message });
        parent.append(fs);
        const read = this.buildObject(fs, sub, v ?? {}, p);
        readers.push([key, read]);
      } else {
        readers.push([key, this.buildField(parent, key, sub, v, p)]);
      }
    }
    return (errors) => {
      const out = {};
      for (const [key, read] of readers) {
        const v = read(errors);
        if (v !== undefined) out[key] = v;
      }
      return out;
    };
  }

  buildField(parent, key, schema, value, path) {
    const id = `f${++uid}-${path.replace(/[^a-z0-9]/gi, '_')}`;
    const kind = fieldKind(schema);
    const hintText = [schema.description, constraintHint(schema)].filter(Boolean).join(' · ');
    const hintId = `${id}-hint`;
    const msgId = `${id}-err`;
    const message = h('p', { className: 'field-error', id: msgId, role: 'alert' });
    const describedBy = [hintText ? hintId : '', msgId].filter(Boolean).join(' ');
    let input;
    let read;

    if (kind === 'boolean') {
      input = h('input', { type: 'checkbox', id, checked: Boolean(value), 'aria-describedby': describedBy });
      read = () => input.checked;
    } else if (kind === 'enum') {
      input = h('select', { id, 'aria-describedby': describedBy },
        schema.enum.map((opt) => h('option', { value: JSON.stringify(opt), selected: opt === value }, String(opt))));
      read = () => JSON.parse(input.value);
    } else if (kind === 'integer' || kind === 'number') {
      input = h('input', {
        type: 'number', id, inputMode: kind === 'integer' ? 'numeric' : 'decimal',
        step: kind === 'integer' ? '1' : 'any',
        value: value === null || value === undefined ? '' : String(value),
        'aria-describedby': describedBy,
      });
      read = (errors) => {
        if (input.validity?.badInput) return fail(errors, path, 'not a number');
        const r = parseNumber(kind, input.value);
        return r.error ? fail(errors, path, r.error) : r.value;
      };
    } else if (kind === 'string') {
      input = h('input', { type: 'text', id, value: value ?? '', spellcheck: 'false', 'aria-describedby': describedBy });
      read = () => input.value;
    } else if (kind === 'list') {
      input = h('input', { type: 'text', id, value: formatList(value), spellcheck: 'false', 'aria-describedby': describedBy });
      read = (errors) => {
        const r = parseList(schema, input.value);
        return r.error ? fail(errors, path, r.error) : r.value;
      };
    } else {
      input = h('textarea', { id, rows: 3, spellcheck: 'false', className: 'mono', 'aria-describedby': describedBy },
        value === undefined ? '' : JSON.stringify(value, null, 1));
      read = (errors) => {
        if (input.value.trim() === '') return undefined;
        try {
          return JSON.parse(input.value);
        } catch (e) {
          return fail(errors, path, `invalid JSON: ${e.message}`);
        }
      };
    }

    const wrap = h('div', { className: `field field-${kind}`, dataset: { field: path } });
    const label = h('label', { htmlFor: id }, key);
    let nullBox = null;
    if (schema.nullable) {
      nullBox = h('input', { type: 'checkbox', id: `${id}-null`, checked: value === null || value === undefined });
      const sync = () => {
        input.disabled = nullBox.checked;
      };
      nullBox.addEventListener('change', sync);
      sync();
    }
    if (kind === 'boolean') {
      wrap.append(h('div', { className: 'check' }, input, label));
    } else {
      wrap.append(label, input);
    }
    if (nullBox) wrap.append(h('label', { className: 'null-toggle', htmlFor: nullBox.id }, nullBox, ' none'));
    if (hintText) wrap.append(h('p', { className: 'hint', id: hintId }, hintText));
    wrap.append(message);
    this.fields.set(path, { wrap, input, message });
    parent.append(wrap);
    input.addEventListener('input', () => this.clearError(path));
    input.addEventListener('change', () => this.clearError(path));
    return (errors) => (nullBox?.checked ? null : read(errors));
  }

  /** Show `message` on the field `path` names (or its nearest enclosing field). */
  showError(path, message) {
    const target = nearestField(path, [...this.fields.keys()]);
    if (!target) return false;
    const f = this.fields.get(target);
    f.wrap.classList.add('invalid');
    if (f.input !== f.wrap) f.input.setAttribute('aria-invalid', 'true');
    f.message.textContent = message;
    if (typeof f.wrap.scrollIntoView === 'function') f.wrap.scrollIntoView({ block: 'nearest' });
    if (f.input !== f.wrap) f.input.focus({ preventScroll: true });
    return true;
  }

  clearError(path) {
    const f = this.fields.get(path);
    if (!f) return;
    f.wrap.classList.remove('invalid');
    f.input.removeAttribute('aria-invalid');
    f.message.textContent = '';
  }

  clearErrors() {
    for (const p of this.fields.keys()) this.clearError(p);
  }
}

function fail(errors, path, message) {
  errors.push({ path, message });
  return undefined;
}
