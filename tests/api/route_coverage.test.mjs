// Every operation in api/openapi.yaml has a behavioural test: a call of that method on that path
// in a test file that checks effects (not only the files that check statuses and shapes: the
// contract, the malformed-input corpus, the access matrix). Generated from the spec, so a new
// route without a test fails here. Needs no server.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { readFileSync, readdirSync } from 'node:fs';
import { join, dirname } from 'node:path';
import { fileURLToPath } from 'node:url';
import { operations } from './spec.mjs';

const root = join(dirname(fileURLToPath(import.meta.url)), '..', '..');
// Files that send every route but judge only the status and the schema.
const statusOnly = new Set(['contract.test.mjs', 'malformed.test.mjs', 'auth_matrix.test.mjs', 'route_coverage.test.mjs']);

function testLines() {
  const lines = [];
  for (const dir of ['tests/api', 'tests/web']) {
    for (const f of readdirSync(join(root, dir))) {
      if (!f.endsWith('.test.mjs') || statusOnly.has(f)) continue;
      for (const line of readFileSync(join(root, dir, f), 'utf8').split('\n')) lines.push({ file: `${dir}/${f}`, line });
    }
  }
  return lines;
}

// A path template as it appears in a test: literal segments, a parameter as a literal or a
// ${…} interpolation, a query string allowed after it.
function pathPattern(template) {
  const segment = (s) => (s.startsWith('{') ? '(?:[A-Za-z0-9_.-]+|\\$\\{[^}]+\\})' : s.replace(/[.]/g, '\\.'));
  return new RegExp(`['"\`]${template.split('/').map(segment).join('/')}(?:\\?[^'"\`]*)?['"\`]`);
}

test('every route of the API spec is called by a behavioural test', () => {
  const lines = testLines();
  const missing = [];
  for (const op of operations()) {
    const re = pathPattern(op.path);
    const called = lines.some(({ line }) => {
      if (!re.test(line)) return false;
      const method = /['"](GET|POST|PUT|DELETE)['"]/.exec(line)?.[1] ?? 'GET';  // fetch(): GET
      return method === op.method;
    });
    if (!called) missing.push(`${op.method} ${op.path}`);
  }
  assert.deepEqual(missing, [], `routes without a behavioural test:\n  ${missing.join('\n  ')}`);
});
