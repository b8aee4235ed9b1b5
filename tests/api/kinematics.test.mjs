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

// PUT /robot/arm given only a TCP pose (in base_footprint): every pose the arm can take is
// reached, position and orientation, whichever branch (elbow up or down, forward or over the
// shoulder) it was made on. The poses are the FK of seeded random joints inside the limits the
// server reports; the check is the server's own FK of the joints it chose, and the joints the
// arm then reports.
test('the arm reaches any pose it can take, given only the pose, to 1e-6', async () => {
  const robot = await call(server, 'GET', '/api/v1/robot');
  assert.equal(robot.status, 200, robot.text);
  const { joint_min: lo, joint_max: hi } = robot.json.limits;
  let seed = 20261218;
  const random = () => ((seed = (seed * 1103515245 + 12345) % 2147483648) / 2147483648);
  const rotationError = (A, B) => {  // angle of A^T B [rad]
    let trace = 0;
    for (let i = 0; i < 3; i++) for (let k = 0; k < 3; k++) trace += A[k][i] * B[k][i];
    return Math.acos(Math.min(1, Math.max(-1, (trace - 1) / 2)));
  };
  for (let trial = 0; trial < 25; trial++) {
    const q = lo.map((l, i) => l + 0.02 + (hi[i] - lo[i] - 0.04) * random());
    const fk = await call(server, 'POST', '/api/v1/kinematics/fk', { body: { joints: q } });
    assert.equal(fk.status, 200, fk.text);
    const pose = { position: fk.json.tcp.position, rotation: fk.json.tcp.rotation };
    const put = await call(server, 'PUT', '/api/v1/robot/arm', { body: { pose } });
    assert.equal(put.status, 200, `q = ${q}: ${put.text}`);
    const check = await call(server, 'POST', '/api/v1/kinematics/fk', { body: { joints: put.json.joints } });
    assert.equal(check.status, 200, check.text);
    check.json.tcp.position.forEach((v, i) =>
      assert.ok(Math.abs(v - pose.position[i]) < 1e-6, `q = ${q}: position ${check.json.tcp.position} vs ${pose.position}`));
    const angle = rotationError(check.json.tcp.rotation, pose.rotation);
    assert.ok(angle < 1e-6, `q = ${q}: orientation off by ${angle} rad`);
  }
  // The last one: the arm gets there (the joints it reports converge on the chosen ones).
  const target = (await call(server, 'PUT', '/api/v1/robot/arm', { body: { joints: [2.9, 1.1, -2.5, 1.7, 2.9] } })).json.joints;
  let joints;
  for (let i = 0; i < 2000; i++) {
    joints = (await call(server, 'GET', '/api/v1/robot')).json.arm.joints;
    if (joints.every((v, k) => Math.abs(v - target[k]) < 0.01)) break;
    await new Promise((r) => setTimeout(r, 20));
  }
  joints.forEach((v, k) => assert.ok(Math.abs(v - target[k]) < 0.01, `joint ${k + 1}: ${v} vs ${target[k]}`));
});

test('a pose the 5-DoF arm cannot orient to is 422 orientation, naming how far off', async () => {
  // A pose the arm takes, its approach then tilted 0.4 rad out of the arm's plane (the plane
  // holds the vertical and the approach): the position is reachable, the orientation is not.
  const fk = await call(server, 'POST', '/api/v1/kinematics/fk', { body: { joints: [2.9, 1.1, -2.0, 2.0, 2.9] } });
  assert.equal(fk.status, 200, fk.text);
  const R = fk.json.tcp.rotation;
  const z = [R[0][2], R[1][2], R[2][2]];
  const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
  const unit = (v) => { const n = Math.hypot(...v); return v.map((x) => x / n); };
  const n = cross([0, 0, 1], z);
  assert.ok(Math.hypot(...n) > 0.3, `approach ${z} too near the vertical for this check`);
  const k = unit(cross(z, unit(n)));  // in the plane, perpendicular to the approach
  const a = 0.4, c = Math.cos(a), s = Math.sin(a);
  const K = [[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]];
  const Rk = [0, 1, 2].map((i) => [0, 1, 2].map((j) =>
    (i === j ? c : 0) + s * K[i][j] + (1 - c) * k[i] * k[j]));  // Rodrigues
  const rotation = [0, 1, 2].map((i) => [0, 1, 2].map((j) => Rk[i].reduce((acc, v, m) => acc + v * R[m][j], 0)));
  const r = await call(server, 'PUT', '/api/v1/robot/arm', { body: { pose: { position: fk.json.tcp.position, rotation } } });
  assertError(r, 422, 'unreachable');
  assert.equal(r.json.error.details.condition, 'orientation');
  assert.ok(Math.abs(r.json.error.details.orientation_residual - a) < 1e-6, r.text);
});
