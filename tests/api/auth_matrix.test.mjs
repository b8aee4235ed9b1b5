// Every operation of the spec × {no token, bad token, viewer, operator}: who gets in is exactly
// what the operation's x-access says. Bodies are empty: the handlers' validation may answer 4xx,
// but never 401/403 to a caller who is allowed, and always 401/403 to one who is not.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { startServer, call } from './harness.mjs';
import { operations } from './spec.mjs';

let server;
before(async () => { server = await startServer(); });
after(async () => {
  if (server) {
    // Leave a shared server as found: e-stop released and the task queue resumed (a release
    // leaves it paused), default colours, the scene reset.
    await call(server, 'DELETE', '/api/v1/robot/estop');
    await call(server, 'POST', '/api/v1/tasks/resume');
    await call(server, 'POST', '/api/v1/colours/defaults');
    await call(server, 'POST', '/api/v1/sim/reset');
  }
  await server?.stop();
});

// A colour name nobody stored: as the operator the matrix calls DELETE /colours/{name} too, and
// on a shared server (the compose test runs the files one after another against one) deleting
// "green" would break the next file's tasks.
function concrete(path) {
  return path.replace('{name}', 'auth-matrix-probe').replace('{id}', 'no-such-id');
}

// Operations that would change the world are still called: with an empty or invalid body they
// are refused by validation (4xx), which is all the matrix needs.
const callers = [
  ['no token', () => null, (access) => (access === 'open' ? 'in' : 401)],
  ['bad token', () => 'not-a-valid-token', (access) => (access === 'open' ? 'in' : 401)],
  ['viewer', () => server.viewerToken, (access) => (access === 'operator' ? 403 : 'in')],
  ['operator', () => server.token, () => 'in'],
];

for (const [who, token, expected] of callers) {
  test(`auth matrix: ${who}`, async () => {
    let checked = 0;
    for (const op of operations()) {
      if (op.operationId === 'resetSim' || op.operationId === 'restoreDefaultColours' || op.operationId === 'engageEstop') {
        // Side effects on the shared server: checked for refusal only (no/bad token, viewer where refused).
        if (expected(op.access) === 'in') continue;
      }
      const path = concrete(op.path);
      const r = await call(server, op.method, path, { token: token() });  // no body at all
      const want = expected(op.access);
      if (want === 'in') {
        assert.ok(r.status !== 401 && r.status !== 403, `${who}: ${op.method} ${path} got ${r.status} ${r.text.slice(0, 200)}`);
      } else if (who === 'bad token' && r.status === 429) {
        // After 20 wrong tokens the address is throttled: still refused, with 429.
        assert.equal(r.json?.error?.code, 'too_many_requests');
      } else {
        assert.equal(r.status, want, `${who}: ${op.method} ${path} got ${r.status} ${r.text.slice(0, 200)}`);
        assert.equal(r.json?.error?.code, want === 401 ? 'unauthorized' : 'forbidden');
      }
      checked++;
    }
    assert.ok(checked >= 25, `only ${checked} operations checked`);
  });
}

test('the e-stop is open to the viewer and idempotent', async () => {
  const a = await call(server, 'POST', '/api/v1/robot/estop', { token: server.viewerToken });
  const b = await call(server, 'POST', '/api/v1/robot/estop', { token: server.viewerToken });
  assert.equal(a.status, 200);
  assert.equal(b.status, 200);
  assert.equal(b.json.already_engaged, true);
  assert.equal((await call(server, 'DELETE', '/api/v1/robot/estop', { token: server.viewerToken })).status, 403);
  assert.equal((await call(server, 'DELETE', '/api/v1/robot/estop')).status, 200);
});

test('repeated failed logins are throttled with 429', async () => {
  let last;
  for (let i = 0; i < 25; i++) last = await call(server, 'GET', '/api/v1/robot', { token: `wrong-${i}` });
  assert.equal(last.status, 429);
  assert.equal(last.json.error.code, 'too_many_requests');
});
