// Security regressions of the simulation endpoints: absurd scene values (finding 3), object poses
// below the floor or far away (finding 4), and huge scenes (finding 8). Each is refused with 422
// naming the field, and the simulation goes on (robot time advances, the e-stop applies).
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { startServer, call, until, exitNote } from './harness.mjs';

let server, original;
before(async () => {
  server = await startServer();
  const scene = await call(server, 'GET', '/api/v1/sim/scene');
  assert.equal(scene.status, 200, scene.text);
  original = scene.json;
});
after(async () => {
  if (server) {  // the shared server's next file: e-stop released, queue running, the scene reset
    await call(server, 'DELETE', '/api/v1/robot/estop').catch(() => {});
    await call(server, 'POST', '/api/v1/tasks/resume').catch(() => {});
    await call(server, 'POST', '/api/v1/sim/reset', { timeoutMs: 120000 }).catch(() => {});
  }
  await server?.stop();
});

const robot = async () => {
  const r = await call(server, 'GET', '/api/v1/robot', { timeoutMs: 60000 });
  assert.equal(r.status, 200, r.text);
  return r.json;
};

/// Robot time moves on by `dt` [s] from now (the control loop and the simulation run).
async function timeAdvances(what, dt = 0.5) {
  const t0 = (await robot()).time;
  await until(`robot time to advance ${dt} s ${what}`, async () => (await robot()).time >= t0 + dt, { timeoutMs: 120000 });
}

/// Loads the scene found at the start again (POST /sim/reset resets the scene loaded last).
async function restoreScene() {
  const { time, ...scene } = original;
  const r = await call(server, 'PUT', '/api/v1/sim/scene', { body: scene, timeoutMs: 120000 });
  assert.equal(r.status, 200, `restoring the scene: ${r.text.slice(0, 300)}`);
}

function assertInvalid(r, field, what) {
  assert.equal(r.status, 422, `${what}: ${r.status} ${r.text.slice(0, 300)}`);
  assert.equal(r.json?.error?.code, 'invalid_request', `${what}: ${r.text.slice(0, 300)}`);
  const named = `${r.json.error.details?.field ?? ''} ${r.json.error.message}`;
  assert.ok(named.includes(field), `${what}: the error names ${field}: ${r.text.slice(0, 300)}`);
}

/// A box standing on the floor at (1.5, 1.5) unless `extra` says otherwise.
function box(extra) {
  const size = extra.size ?? [0.05, 0.05, 0.05];
  return { id: 'probe', shape: 'box', size, position: [1.5, 1.5, size[2] / 2], mass: 0.1, ...extra };
}
const scene = (objects) => ({ name: 'bounds-probe', robot: { x: 0, y: 0, yaw: 0 }, objects });

test('absurd scene values are 422 naming the field, and the server runs on', async () => {
  const ids = (s) => s.objects.map((o) => o.id).join();
  const cases = [
    ['size', box({ size: [1e100, 0.1, 0.1] })],
    ['size', box({ size: [1e199, 0.1, 0.1] })],
    ['size', box({ size: [100, 0.1, 0.1], position: [30, 30, 0.05] })],
    ['size', box({ size: [0.0001, 0.05, 0.05], position: [1.5, 1.5, 0.025] })],
    ['mass', box({ mass: 1e30 })],
    ['mass', box({ mass: 1e-6 })],
    ['position', box({ position: [1e6, 0, 0.05] })],
    ['position', box({ position: [0, 60, 0.05] })],
    ['position', box({ position: [1.5, 1.5, 11] })],
    ['', box({ position: [1.5, 1.5, -0.5] })],  // the older floor check may answer first: names the object
    ['radius', { id: 'ball', shape: 'sphere', radius: 1e100, position: [1.5, 1.5, 0.05] }],
    ['radius', { id: 'can', shape: 'cylinder', radius: 25, length: 0.08, position: [30, 30, 0.04] }],
    ['length', { id: 'can', shape: 'cylinder', radius: 0.02, length: 1e100, position: [1.5, 1.5, 0.04] }],
    ['size', { id: 'bench', shape: 'compound', fixed: true, position: [2, 2, 0],
               parts: [{ shape: 'box', size: [1e100, 0.3, 0.02], position: [0, 0, 0.25] }] }],
    ['parts', { id: 'bench', shape: 'compound', fixed: true, position: [2, 2, 0],
                parts: Array.from({ length: 17 }, (_, i) => ({ shape: 'box', size: [0.02, 0.02, 0.02], position: [0.03 * i, 0, 0.01] })) }],
  ];
  for (const [field, object] of cases) {
    const r = await call(server, 'PUT', '/api/v1/sim/scene', { body: scene([object]), timeoutMs: 120000 })
      .catch(async (e) => ({ status: `no answer (${e.cause?.code ?? e.message}); ${await exitNote(server)}`, text: '' }));
    assertInvalid(r, field, JSON.stringify(object).slice(0, 120));
  }
  await timeAdvances('after the refused scenes');
  const now = await call(server, 'GET', '/api/v1/sim/scene');
  assert.equal(ids(now.json), ids(original), 'the scene in force is unchanged');
  // The bounds themselves are allowed.
  const edge = await call(server, 'PUT', '/api/v1/sim/scene', { body: scene([
    box({ id: 'heavy', mass: 1000, size: [0.5, 0.5, 0.5], position: [49, -49, 0.25] }),
    box({ id: 'wall', fixed: true, size: [20, 0.1, 1], position: [0, 40, 0.5] })]), timeoutMs: 120000 });
  assert.equal(edge.status, 200, edge.text);
  await restoreScene();
  await timeAdvances('after the scene is restored');
});

test('an object pose below the floor or at 1e308 is 422; the simulation runs on and the e-stop applies', async () => {
  assert.equal((await call(server, 'POST', '/api/v1/sim/reset', { timeoutMs: 120000 })).status, 200);
  const objects = (await call(server, 'GET', '/api/v1/sim/scene')).json.objects;
  const cube = objects.find((o) => !o.fixed);
  assert.ok(cube, 'the scene has a free object');
  for (const [what, position] of [['below the floor', [1.1, 0.1, -10]], ['x = 1e308', [1e308, 0, 0.05]],
                                  ['far away', [1e6, 0, 0.05]]]) {
    const r = await call(server, 'PUT', `/api/v1/sim/objects/${cube.id}/pose`,
                         { body: { pose: { position, rpy: [0, 0, 0] } }, timeoutMs: 120000 });
    assertInvalid(r, 'pose', what);
  }
  await timeAdvances('after the refused poses', 1.0);
  try {
    const stop = await call(server, 'POST', '/api/v1/robot/estop', { timeoutMs: 60000 });
    assert.equal(stop.status, 200, stop.text);
    await until('the e-stop applied (estop, base at rest)', async () => {
      const r = await robot();
      const v = r.base.velocity;
      return r.estop === true && Math.abs(v.vx) < 0.01 && Math.abs(v.vy) < 0.01 && Math.abs(v.wz) < 0.01;
    }, { timeoutMs: 60000 });
  } finally {
    await call(server, 'DELETE', '/api/v1/robot/estop');
    await call(server, 'POST', '/api/v1/tasks/resume').catch(() => {});
  }
  const ok = await call(server, 'PUT', `/api/v1/sim/objects/${cube.id}/pose`,
                        { body: { pose: { position: [1.1, 0.1, 0.05], rpy: [0, 0, 0] } } });
  assert.equal(ok.status, 200, ok.text);
  assert.equal((await call(server, 'POST', '/api/v1/sim/reset', { timeoutMs: 120000 })).status, 200);
});

test('2,000 spheres in one scene are 422 (at most 200 objects); two such PUTs at once, and the e-stop applies meanwhile', async () => {
  const spheres = Array.from({ length: 2000 }, (_, i) => ({
    id: `s${i}`, shape: 'sphere', radius: 0.02, mass: 0.01,
    position: [2 + (i % 50) * 0.06, -1.5 + Math.floor(i / 50) * 0.06, 0.02] }));
  const one = await call(server, 'PUT', '/api/v1/sim/scene', { body: scene(spheres), timeoutMs: 120000 });
  assertInvalid(one, 'objects', '2,000 spheres');
  assert.equal(one.json.error.details?.limit ?? 200, 200);
  const max = await call(server, 'PUT', '/api/v1/sim/scene', { body: scene(spheres.slice(0, 201)), timeoutMs: 120000 });
  assertInvalid(max, 'objects', '201 spheres');
  try {
    // Two at once (four, so that they overlap even on a loaded machine): each is refused for its size.
    const puts = [1, 2, 3, 4].map(() => call(server, 'PUT', '/api/v1/sim/scene', { body: scene(spheres), timeoutMs: 120000 }));
    const stop = await call(server, 'POST', '/api/v1/robot/estop', { timeoutMs: 60000 });
    assert.equal(stop.status, 200, stop.text);
    assert.equal((await robot()).estop, true);
    for (const r of await Promise.all(puts)) assertInvalid(r, 'objects', 'concurrent 2,000 spheres');
  } finally {
    await call(server, 'DELETE', '/api/v1/robot/estop');
    await call(server, 'POST', '/api/v1/tasks/resume').catch(() => {});
  }
  await timeAdvances('after the refused scenes');
  assert.equal((await call(server, 'POST', '/api/v1/sim/reset', { timeoutMs: 120000 })).status, 200);
});
