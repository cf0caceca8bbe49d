// Helpers for the config form generated from a kind's JSON-schema-like description
// (type, properties, default, minimum, maximum, exclusiveMinimum, exclusiveMaximum, enum,
// items, minItems, maxItems, nullable, description). No DOM here.

/** How a field is edited: boolean | integer | number | enum | string | list | object | json. */
export function fieldKind(schema) {
  if (!schema || typeof schema !== 'object') return 'json';
  if (Array.isArray(schema.enum) && schema.enum.length > 0) return 'enum';
  switch (schema.type) {
    case 'boolean':
      return 'boolean';
    case 'integer':
      return 'integer';
    case 'number':
      return 'number';
    case 'string':
      return 'string';
    case 'object':
      return schema.properties && typeof schema.properties === 'object' ? 'object' : 'json';
    case 'array': {
      const k = fieldKind(schema.items);
      return k === 'integer' || k === 'number' || k === 'string' || k === 'enum' || k === 'boolean' ? 'list' : 'json';
    }
    default:
      return 'json';
  }
}

/** The value a field starts from: the document's value, else the schema's default. */
export function initialValue(schema, value) {
  if (value !== undefined) return value;
  if (schema && 'default' in schema) return schema.default;
  if (fieldKind(schema) === 'object') return defaultsOf(schema);
  return schema?.nullable ? null : undefined;
}

/** Defaults of an object schema, recursively. */
export function defaultsOf(schema) {
  const out = {};
  for (const [k, s] of Object.entries(schema?.properties ?? {})) {
    const v = initialValue(s, undefined);
    if (v !== undefined) out[k] = v;
  }
  return out;
}

/** "≥ 1", "> 0 and ≤ 1", "4 items", ... for a field's hint line. */
export function constraintHint(schema) {
  if (!schema) return '';
  const parts = [];
  const bound = (s) => {
    const b = [];
    if (typeof s.exclusiveMinimum === 'number') b.push(`> ${s.exclusiveMinimum}`);
    if (typeof s.minimum === 'number') b.push(`≥ ${s.minimum}`);
    if (typeof s.exclusiveMaximum === 'number') b.push(`< ${s.exclusiveMaximum}`);
    if (typeof s.maximum === 'number') b.push(`≤ ${s.maximum}`);
    return b;
  };
  if (schema.type === 'array') {
    const { minItems: lo, maxItems: hi } = schema;
    if (lo !== undefined && lo === hi) parts.push(`${lo} items`);
    else if (lo !== undefined && hi !== undefined) parts.push(`${lo}–${hi} items`);
    else if (lo !== undefined) parts.push(`at least ${lo} item${lo === 1 ? '' : 's'}`);
    else if (hi !== undefined) parts.push(`at most ${hi} items`);
    const eb = bound(schema.items ?? {});
    if (eb.length) parts.push(`each ${eb.join(' and ')}`);
    parts.push('comma-separated');
  } else {
    parts.push(...bound(schema));
  }
  return parts.join(', ');
}

/** Text of a list field: "0.7071, 0, 0, 0.7071". */
export function formatList(value) {
  return Array.isArray(value) ? value.map((v) => (typeof v === 'string' ? v : JSON.stringify(v))).join(', ') : '';
}

function parseScalar(kind, text) {
  const t = text.trim();
  if (kind === 'integer' || kind === 'number') {
    if (t === '') return { error: 'a number is required' };
    const v = Number(t);
    if (!Number.isFinite(v)) return { error: `not a number: ${JSON.stringify(t)}` };
    if (kind === 'integer' && !Number.isInteger(v)) return { error: `not an integer: ${t}` };
    return { value: v };
  }
  if (kind === 'boolean') {
    if (t === 'true') return { value: true };
    if (t === 'false') return { value: false };
    return { error: `expected true or false, got ${JSON.stringify(t)}` };
  }
  return { value: t };
}

/** Parse the text of a list field against its item schema: {value} or {error}. */
export function parseList(schema, text) {
  const trimmed = text.trim();
  if (trimmed === '') return { value: [] };
  const kind = fieldKind(schema?.items);
  const out = [];
  const pieces = trimmed.split(',');
  for (let i = 0; i < pieces.length; i++) {
    const r = parseScalar(kind === 'enum' ? 'string' : kind, pieces[i]);
    if (r.error) return { error: `item ${i + 1}: ${r.error}` };
    out.push(r.value);
  }
  return { value: out };
}

/** Parse a number field's text: {value} or {error}. */
export function parseNumber(kind, text) {
  return parseScalar(kind, text);
}

/**
 * Split a field path as the server names it ("config.optimizer.lr", "config.orientation[2]",
 * "config.layers.0.width") into its keys.
 */
export function splitPath(path) {
  return String(path)
    .replace(/\[(\d+)\]/g, '.$1')
    .split('.')
    .filter((k) => k !== '');
}

/**
 * The longest prefix of `path` among `known` paths (the fields the form has), or null. An
 * error on "config.orientation.2" lands on the "config.orientation" list field.
 */
export function nearestField(path, known) {
  const keys = splitPath(path);
  const set = new Set(known);
  for (let n = keys.length; n > 0; n--) {
    const p = keys.slice(0, n).join('.');
    if (set.has(p)) return p;
  }
  return null;
}
