// Loads api/openapi.yaml and validates live responses against it (Ajv, JSON Schema 2020-12,
// which OpenAPI 3.1 schemas are).
import { readFileSync } from 'node:fs';
import { join, dirname } from 'node:path';
import { fileURLToPath } from 'node:url';
import YAML from 'yaml';
import Ajv2020 from 'ajv/dist/2020.js';

const root = join(dirname(fileURLToPath(import.meta.url)), '..', '..');
export const spec = YAML.parse(readFileSync(join(root, 'api', 'openapi.yaml'), 'utf8'));

const ajv = new Ajv2020({ strict: false, allErrors: true });
ajv.addSchema({ ...spec, $id: 'openapi' });

/** Every operation: {method, path, operationId, access, responses}. */
export function operations() {
  const out = [];
  for (const [path, item] of Object.entries(spec.paths)) {
    for (const method of ['get', 'post', 'put', 'delete']) {
      if (item[method]) out.push({ method: method.toUpperCase(), path, ...item[method], access: item[method]['x-access'] });
    }
  }
  return out;
}

function resolve(obj) {
  while (obj && obj.$ref) {
    const parts = obj.$ref.replace('#/', '').split('/');
    obj = parts.reduce((o, k) => o[k], spec);
  }
  return obj;
}

function matchPath(template, path) {
  const t = template.split('/'), p = path.split('?')[0].split('/');
  return t.length === p.length && t.every((s, i) => s.startsWith('{') || s === p[i]);
}

/** Throws unless `reply` is a documented status of the operation with a body matching its schema. */
export function assertConforms(method, path, reply) {
  const op = operations().find((o) => o.method === method && matchPath(o.path, path));
  if (!op) throw new Error(`${method} ${path} is not in the spec`);
  const response = resolve(op.responses[String(reply.status)]);
  if (!response) throw new Error(`${method} ${path}: status ${reply.status} is not documented (${reply.text.slice(0, 200)})`);
  const content = response.content || {};
  const type = (reply.headers.get('content-type') || '').split(';')[0];
  if (type === 'application/json') {
    const media = content['application/json'];
    if (!media) throw new Error(`${method} ${path} ${reply.status}: JSON body not documented`);
    // Inline schemas may hold local references: point them at the registered spec.
    const schema = JSON.parse(JSON.stringify(media.schema).replaceAll('"$ref":"#/', '"$ref":"openapi#/'));
    const validate = ajv.compile(schema);
    if (!validate(reply.json)) {
      throw new Error(`${method} ${path} ${reply.status}: body does not match the spec: ${ajv.errorsText(validate.errors)}\n${reply.text.slice(0, 500)}`);
    }
  } else if (!content[type]) {
    throw new Error(`${method} ${path} ${reply.status}: content type ${type} not documented`);
  }
  return op;
}
