// Headless API suite: the WebSocket stream's `tasks` topic while a task runs — task objects on
// every change (queued, running, each step, the end), and the `plan` messages (base goal, planned
// base path, obstacle perceptions), against a live server.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import WebSocket from 'ws';
import { startServer, call } from './harness.mjs';

let server;
before(async () => { server = await startServer(); });
after(async () => {
  if (server) await call(server, 'POST', '/api/v1/sim/reset');  // the shared server's next file
  await server?.stop();
});

/// Opens the stream, subscribes to `tasks`, and collects its text messages.
function openStream(token) {
  return new Promise((resolve, reject) => {
    const ws = new WebSocket(server.url.replace('http', 'ws') + '/api/v1/stream?token=' + token);
    const messages = [];
    ws.on('message', (data, binary) => {
      if (binary) return;
      const m = JSON.parse(data.toString());
      messages.push(m);
      if (m.type === 'subscribed') resolve({ ws, messages });
    });
    ws.on('open', () => ws.send(JSON.stringify({ subscribe: ['tasks'], id: 1 })));
    ws.on('error', reject);
  });
}

async function until(what, pred, timeoutMs) {
  const end = Date.now() + timeoutMs;
  for (;;) {
    const v = await pred();
    if (v) return v;
    if (Date.now() > end) throw new Error(`timed out waiting for ${what}`);
    await new Promise((r) => setTimeout(r, 50));
  }
}

test('a running task is streamed: its object on every step and what it plans', async () => {
  assert.equal((await call(server, 'POST', '/api/v1/sim/reset')).status, 200);
  // On a shared server an earlier file's e-stop release may have left the queue paused.
  assert.equal((await call(server, 'POST', '/api/v1/tasks/resume')).status, 200);
  const { ws, messages } = await openStream(server.viewerToken ?? server.token);
  try {
    const submitted = await call(server, 'POST', '/api/v1/tasks', { body: { object_colour: 'green', release_colour: 'blue' } });
    assert.equal(submitted.status, 202, submitted.text);
    const id = submitted.json.id;
    const mine = (type) => messages.filter((m) => m.type === type && (m.task?.id ?? m.task_id) === id);
    // Up to the grasp synthesis (step 4 done) or the end, whichever comes first.
    await until('step 5 or the end', () => mine('task').some((m) => m.task.step >= 5 ||
      ['succeeded', 'failed', 'cancelled'].includes(m.task.status)), 240000);
    const statuses = mine('task').map((m) => m.task.status);
    assert.ok(statuses.includes('queued') || statuses.includes('running'), statuses.join());
    const steps = [...new Set(mine('task').map((m) => m.task.step))];
    assert.ok(steps.length >= 3, `steps streamed: ${steps}`);
    for (let i = 1; i < steps.length; i += 1) assert.ok(steps[i] > steps[i - 1], `in order: ${steps}`);

    // Every plan with a base goal has a path from the robot's pose to it; the approach (step 2)
    // and the view poses of the circling (step 3) are different goals. A plan is sent at every
    // step change and new goal, so this holds however fast the simulation runs.
    const withGoal = mine('plan').filter((m) => m.active && m.base_goal);
    assert.ok(withGoal.length >= 1, `plan messages: ${JSON.stringify(mine('plan').slice(0, 3))}`);
    for (const p of withGoal) {
      assert.ok(p.base_path.length >= 2, JSON.stringify(p.base_path));
      const last = p.base_path[p.base_path.length - 1];
      assert.ok(Math.hypot(last[0] - p.base_goal.x, last[1] - p.base_goal.y) < 0.002, 'path ends at the goal');
      assert.ok(Array.isArray(p.obstacles) && Array.isArray(p.grasp_obstacles));
      assert.equal(p.target.length, 3);
      const mode = p.step === 2 ? ['reactive', 'global_path', 'arrived'] : ['direct', 'reactive', 'global_path', 'arrived'];
      assert.ok(mode.includes(p.navigation_mode), `${p.step}: ${p.navigation_mode}`);
    }
    assert.ok(withGoal.some((p) => Math.hypot(p.base_goal.x, p.base_goal.y) > 0.2), 'a goal away from the start');
    const goals = new Set(withGoal.filter((m) => m.step === 2 || m.step === 3)
      .map((m) => `${m.base_goal.x.toFixed(2)},${m.base_goal.y.toFixed(2)}`));
    assert.ok(goals.size >= 2, `approach and view poses: ${[...goals]}`);
    // Views taken: the obstacle cloud of grasp selection has points (the table is in the demo).
    const withCloud = mine('plan').filter((m) => m.step >= 4 && m.grasp_obstacles.length > 0);
    assert.ok(withCloud.length >= 1, 'grasp obstacle cloud streamed');

    // After step 4 the task object lists the grasp candidates with the chosen one among them
    // (the demo reaches step 5; a task that ended before it fails this test, with its error).
    const t = mine('task').find((m) => m.task.step >= 5)?.task;
    const last = mine('task').at(-1)?.task;
    assert.ok(t, `the task never reached step 5: ${last?.status} ${JSON.stringify(last?.error)}`);
    const c = t.result.grasp_candidates;
    assert.ok(c.length >= 1 && c.length <= 12, `candidates: ${c.length}`);
    assert.ok(c.every((g) => g.position.length === 3 && g.approach.length === 3 && typeof g.feasible === 'boolean'));
    assert.ok(c.some((g) => g.feasible && g.position.every((v, i) => Math.abs(v - t.result.chosen_grasp.position[i]) < 1e-9)),
              'the chosen grasp is a listed candidate');

    // Cancel (if still running); the end is streamed, then the plan goes inactive.
    await call(server, 'POST', `/api/v1/tasks/${id}/cancel`);
    const end = await until('the end streamed', () => mine('task').find((m) => ['succeeded', 'failed', 'cancelled'].includes(m.task.status)), 10000);
    const stored = (await call(server, 'GET', `/api/v1/tasks/${id}`)).json;
    assert.equal(end.task.status, stored.status);
    await until('plan inactive', () => mine('plan').some((m) => m.active === false), 5000);
    // The same observer counts the outcome in /metrics.
    const metrics = (await call(server, 'GET', '/metrics')).text;
    const counted = new RegExp(`youbot_tasks_total\\{status="${stored.status}"\\} ([1-9]\\d*)`).exec(metrics);
    assert.ok(counted, `outcome ${stored.status} counted: ${metrics.split('\n').filter((l) => l.startsWith('youbot_tasks')).join('; ')}`);
  } finally {
    ws.close();
  }
});
