// Headless API suite, part 1: health, auth and the kinematics endpoints, against a live server.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { startServer, call } from './harness.mjs';

let server;
before(async () => { server = await startServer(); });
after(async () => { await server?.stop(); });

function assertError(r, status, code) {
  assert.equal(r.status, status, r.text);
  assert.equal(r.json?.error?.code, code, r.text);
  assert.equal(typeof r.json.error.message, 'string');
}

test('health is open and names the backend', async () => {
  const r = await call(server, 'GET', '/api/v1/health', { token: null });
  assert.equal(r.status, 200);
  assert.equal(r.json.status, 'ok');
  assert.ok(['sim', 'ros'].includes(r.json.backend));
});

test('kinematics needs a token', async () => {
  assertError(await call(server, 'POST', '/api/v1/kinematics/fk', { body: { joints: [1, 1, -1, 1, 1] }, token: null }),
              401, 'unauthorized');
});

test('IK then FK lands the TCP on the asked pose', async () => {
  const pose = { position: [0.8, -0.3, 0.1], rpy: [0, Math.PI, 0.5] };
  const ik = await call(server, 'POST', '/api/v1/kinematics/ik', { body: { pose } });
  assert.equal(ik.status, 200, ik.text);
  const fk = await call(server, 'POST', '/api/v1/kinematics/fk', { body: { joints: ik.json.joints, base: ik.json.base } });
  assert.equal(fk.status, 200, fk.text);
  fk.json.tcp.position.forEach((v, i) => assert.ok(Math.abs(v - pose.position[i]) < 1e-9));
});

test('an unreachable pose is 422 naming the condition', async () => {
  const r = await call(server, 'POST', '/api/v1/kinematics/ik', { body: { pose: { position: [0, 0, 2], rpy: [0, 0, 0] } } });
  assertError(r, 422, 'unreachable');
  assert.equal(r.json.error.details.condition, 'dexterous_workspace');
});

test('malformed JSON is 400 invalid_json', async () => {
  assertError(await call(server, 'POST', '/api/v1/kinematics/fk', { raw: '{"joints":', headers: { 'content-type': 'application/json' } }),
              400, 'invalid_json');
});

test('the dashboard is served with the three.js modules its import map names', async () => {
  const page = await call(server, 'GET', '/', { token: null });
  assert.equal(page.status, 200);
  assert.match(page.headers.get('content-type'), /text\/html/);
  const imports = JSON.parse(/<script type="importmap">([\s\S]*?)<\/script>/.exec(page.text)[1]).imports;
  for (const path of [imports.three, imports['three/addons/'] + 'OrbitControls.js']) {
    const r = await call(server, 'GET', path, { token: null });
    assert.equal(r.status, 200, `${path}: ${r.status}`);
    assert.match(r.headers.get('content-type'), /javascript/, path);
    assert.ok(r.text.length > 1000, `${path} is ${r.text.length} bytes`);
  }
});
