// Scripted calls against the live server; every response is validated against api/openapi.yaml.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { startServer, call, until } from './harness.mjs';
import { assertConforms, spec } from './spec.mjs';
import { Validator } from '@seriousme/openapi-schema-validator';

let server;
before(async () => { server = await startServer(); });
after(async () => {
  if (server) {  // a release leaves the task queue paused: resume it for the shared server's next file
    await call(server, 'DELETE', '/api/v1/robot/estop');
    await call(server, 'POST', '/api/v1/tasks/resume');
  }
  await server?.stop();
});

// The status each call must get, not merely one the spec lists (every route lists 4xx, so a
// handler that always refused would pass a looser check), and a body of the spec's shape.
async function checked(method, path, options, status) {
  const r = await call(server, method, path, options);
  assertConforms(method, path, r);
  if (status !== undefined) assert.equal(r.status, status, `${method} ${path}: ${r.text.slice(0, 300)}`);
  return r;
}

test('the spec is a valid OpenAPI 3.1 document', async () => {
  const result = await new Validator().validate(spec);
  assert.equal(result.valid, true, JSON.stringify(result.errors));
  assert.equal(spec.openapi, '3.1.0');
});

test('system and kinematics responses match the spec', async () => {
  await checked('GET', '/api/v1/health', { token: null }, 200);
  const metrics = await checked('GET', '/metrics', undefined, 200);
  assert.match(metrics.text, /youbot_http_requests_total/);
  await checked('POST', '/api/v1/kinematics/fk', { body: { joints: [1, 1, -1, 1, 1] } }, 200);
  await checked('POST', '/api/v1/kinematics/ik', { body: { pose: { position: [1, 0, 0.05], rpy: [0, Math.PI, 0] } } }, 200);
  await checked('POST', '/api/v1/kinematics/ik', { body: { pose: { position: [1, 0, 3], rpy: [0, 0, 0] } } }, 422);
  await checked('POST', '/api/v1/kinematics/fk', { body: { joints: [1, 1] } }, 422);
  await checked('POST', '/api/v1/kinematics/fk', { raw: '{', headers: { 'content-type': 'application/json' } }, 400);
  await checked('POST', '/api/v1/kinematics/fk', { body: { joints: [1, 1, -1, 1, 1] }, token: null }, 401);
});

test('robot, camera and colour responses match the spec', async () => {
  const robot = await checked('GET', '/api/v1/robot', undefined, 200);
  assert.equal(robot.json.backend, 'sim');
  await checked('GET', '/api/v1/camera/info', undefined, 200);
  const jpg = await checked('GET', '/api/v1/camera/rgb.jpg', undefined, 200);
  assert.equal(jpg.headers.get('content-type'), 'image/jpeg');
  await checked('GET', '/api/v1/camera/depth.png', undefined, 200);
  await checked('GET', '/api/v1/camera/mask.png?colour=green', undefined, 200);
  const stats = await checked('GET', '/api/v1/camera/mask.json?colour=green', undefined, 200);
  assert.ok(stats.json.pixels > 0, 'the demo scene has a green cube in view');
  await checked('GET', '/api/v1/camera/mask.json?colour=nosuchcolour', undefined, 404);
  await checked('GET', '/api/v1/camera/mask.json?hue_lo=abc', undefined, 422);
  await checked('GET', '/api/v1/camera/cloud.pcd', undefined, 200);
  await checked('GET', '/api/v1/camera/cloud.ply', undefined, 200);
  await checked('GET', '/api/v1/colours', undefined, 200);
  await checked('GET', '/api/v1/colours/green', undefined, 200);
  await checked('GET', '/api/v1/colours/mauve', undefined, 404);
  await checked('PUT', '/api/v1/colours/mauve', { body: { hue: [280, 300], saturation: [0.2, 1], lightness: [0.2, 0.8] } }, 200);
  await checked('PUT', '/api/v1/colours/mauve', { body: { hue: [280, 400], saturation: [0.2, 1], lightness: [0.2, 0.8] } }, 422);
  await checked('POST', '/api/v1/colours/picked/sample', { body: { u: stats.json.centroid.u, v: stats.json.centroid.v, radius: 2 } }, 200);
  await checked('DELETE', '/api/v1/colours/mauve', undefined, 200);
  await checked('DELETE', '/api/v1/colours/mauve', undefined, 404);
  await checked('POST', '/api/v1/colours/defaults', undefined, 200);
});

test('control responses match the spec', async () => {
  await checked('POST', '/api/v1/robot/base/velocity', { body: { vx: 0.1 } }, 200);
  await checked('POST', '/api/v1/robot/base/velocity', { body: { vx: 5 } }, 422);
  await checked('PUT', '/api/v1/robot/arm', { body: { named: 'home' } }, 200);
  await checked('PUT', '/api/v1/robot/arm', { body: { joints: [9, 1, -1, 1, 1] } }, 422);
  await checked('PUT', '/api/v1/robot/gripper', { body: { state: 'open' } }, 200);
  await checked('PUT', '/api/v1/robot/gripper', { body: { opening: 1 } }, 422);
  await checked('POST', '/api/v1/robot/estop', { token: server.viewerToken }, 200);
  await checked('POST', '/api/v1/robot/base/velocity', { body: { vx: 0.1 } }, 409);  // estop
  await checked('DELETE', '/api/v1/robot/estop', { token: server.viewerToken }, 403);  // 403
  await checked('DELETE', '/api/v1/robot/estop', undefined, 200);
});

test('sim responses match the spec', async () => {
  const scene = await checked('GET', '/api/v1/sim/scene', undefined, 200);
  assert.ok(scene.json.objects.length > 0);
  const cube = scene.json.objects.find((o) => !o.fixed);
  await checked('PUT', `/api/v1/sim/objects/${cube.id}/pose`, { body: { pose: { position: [1.1, 0.1, 0.05], rpy: [0, 0, 0] } } }, 200);
  await checked('PUT', '/api/v1/sim/objects/nope/pose', { body: { pose: { position: [1, 0, 0.05], rpy: [0, 0, 0] } } }, 404);
  await checked('PUT', '/api/v1/sim/scene', { body: { objects: [{ shape: 'blob', position: [1, 0, 0] }] } }, 422);
  const { time, ...original } = scene.json;
  await checked('PUT', '/api/v1/sim/scene', { body: original }, 200);
  await checked('POST', '/api/v1/sim/reset', undefined, 200);
});

test('task responses match the spec', async () => {
  const created = await checked('POST', '/api/v1/tasks', { body: { object_colour: 'green', release_colour: 'blue' } }, 202);
  assert.equal(created.status, 202);
  assert.ok(['queued', 'running'].includes(created.json.status));
  const list = await checked('GET', '/api/v1/tasks', undefined, 200);
  // The chart comes from the engine's table, and the spec names the same steps in order.
  const named = spec.components.schemas.TaskList.properties.steps.items.properties.name.enum;
  assert.deepEqual(list.json.steps.map((s) => s.name), named);
  assert.deepEqual(list.json.steps.map((s) => s.step), named.map((_, i) => i));
  assert.deepEqual(spec.components.schemas.Task.properties.step_name.enum, named);
  assert.deepEqual(list.json.steps.filter((s) => s.navigates).map((s) => s.step), [1, 2, 7, 8]);
  for (const t of list.json.tasks) assert.equal(t.step_name, named[t.step], JSON.stringify(t));
  await checked('GET', '/api/v1/tasks?limit=1', undefined, 200);
  await checked('GET', '/api/v1/tasks?limit=0');
  await checked('GET', `/api/v1/tasks/${created.json.id}`, undefined, 200);
  await checked('POST', '/api/v1/tasks', { body: { object_colour: 'chartreuse', release_colour: 'blue' } }, 422);
  // One colour for both would have the robot put the object on itself: refused, naming the field.
  const same = await checked('POST', '/api/v1/tasks', { body: { object_colour: 'green', release_colour: 'green' } }, 422);
  assert.equal(same.json.error.details.field, 'release_colour', same.text);
  const cancelled = await checked('POST', `/api/v1/tasks/${created.json.id}/cancel`);
  // Queued: cancelled at once (200). Running: asked to end (202, still running), ended within
  // a few cycles; an ended one would be 409.
  if (cancelled.status === 202) {
    assert.equal(cancelled.json.status, 'running', cancelled.text);
    assert.equal(cancelled.json.cancel_requested, true, cancelled.text);
    const end = await until('the cancelled task ends', async () => {
      const t = (await call(server, 'GET', `/api/v1/tasks/${created.json.id}`)).json;
      return t.status !== 'running' && t;
    });
    assert.ok(['cancelled', 'failed'].includes(end.status), JSON.stringify(end.error));
  } else if (cancelled.status === 409) {  // it had ended by itself meanwhile
    assert.equal(cancelled.json.error.code, 'task_finished', cancelled.text);
  } else {
    assert.equal(cancelled.status, 200, cancelled.text);
    assert.equal(cancelled.json.status, 'cancelled', cancelled.text);
  }
  await checked('GET', '/api/v1/tasks/no-such-task', undefined, 404);
  await checked('POST', '/api/v1/tasks/resume', { token: server.viewerToken }, 403);  // 403
  await checked('POST', '/api/v1/tasks/resume', undefined, 200);
});
