// The committed corpus of malformed requests (tests/api/malformed_corpus.json, made by
// make_corpus.mjs): every one is answered 4xx with the error shape, and the server stays up.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { readFileSync } from 'node:fs';
import { join, dirname } from 'node:path';
import { fileURLToPath } from 'node:url';
import { startServer, call } from './harness.mjs';

const corpus = JSON.parse(readFileSync(join(dirname(fileURLToPath(import.meta.url)), 'malformed_corpus.json'), 'utf8'));
let server;
before(async () => { server = await startServer(); });
after(async () => {
  if (server) {  // a release leaves the task queue paused: resume it for the shared server's next file
    await call(server, 'DELETE', '/api/v1/robot/estop');
    await call(server, 'POST', '/api/v1/tasks/resume');
  }
  await server?.stop();
});

function payload(c) {
  if (c.body === undefined) return undefined;
  if (c.encoding === 'base64') return Buffer.from(c.body, 'base64');
  if (c.encoding === 'huge') return c.body.replace('__HUGE__', 'z'.repeat(200000));
  return c.body;
}

test(`the corpus has at least 300 malformed requests (${corpus.length})`, () => {
  assert.ok(corpus.length >= 300);
});

test('every malformed request gets 4xx and the error shape', async () => {
  const failures = [];
  for (const c of corpus) {
    const r = await call(server, c.method, c.path, { raw: payload(c), headers: { 'content-type': 'application/json' } });
    const ok = r.status >= 400 && r.status < 500 && typeof r.json?.error?.code === 'string' &&
               typeof r.json.error.message === 'string' && typeof r.json.error.details === 'object';
    if (!ok) failures.push(`${c.method} ${c.path} (${c.why}): ${r.status} ${r.text.slice(0, 160)}`);
  }
  assert.deepEqual(failures, []);
  const health = await call(server, 'GET', '/api/v1/health', { token: null });
  assert.equal(health.status, 200);
});
