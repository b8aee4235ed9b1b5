// The e-stop and the task queue (finding 5), the latch across restarts (finding 6) and the
// e-stop latency figure of GET /api/v1/robot (finding 11).
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { mkdtempSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { startServer, call, until, ownServerSkip } from './harness.mjs';

let server;
before(async () => { server = await startServer(); });
after(async () => {
  if (server) await leaveAsFound(server);
  await server?.stop();
});

const task = { object_colour: 'green', release_colour: 'blue' };
const open = (t) => t.status === 'queued' || t.status === 'running';

async function robot(s) {
  const r = await call(s, 'GET', '/api/v1/robot', { timeoutMs: 60000 });
  assert.equal(r.status, 200, r.text);
  return r.json;
}

async function tasks(s) {
  const r = await call(s, 'GET', '/api/v1/tasks', { timeoutMs: 60000 });
  assert.equal(r.status, 200, r.text);
  return r.json;
}

async function cancelOpen(s) {
  for (const t of (await tasks(s)).tasks.filter(open)) await call(s, 'POST', `/api/v1/tasks/${t.id}/cancel`);
  await until('no open task', async () => !(await tasks(s)).tasks.some(open), { timeoutMs: 60000 });
}

async function leaveAsFound(s) {
  await call(s, 'DELETE', '/api/v1/robot/estop').catch(() => {});
  await cancelOpen(s).catch(() => {});
  await call(s, 'POST', '/api/v1/tasks/resume').catch(() => {});
  await call(s, 'POST', '/api/v1/sim/reset', { timeoutMs: 120000 }).catch(() => {});
}

const taskStatus = async (s, id) => (await call(s, 'GET', `/api/v1/tasks/${id}`)).json.status;

test('no task is accepted while the e-stop is latched; after the release the queue stays paused until resumed', async () => {
  await cancelOpen(server);
  assert.equal((await call(server, 'POST', '/api/v1/robot/estop')).status, 200);
  try {
    const refused = await call(server, 'POST', '/api/v1/tasks', { body: task });
    assert.equal(refused.status, 409, `a task while latched: ${refused.status} ${refused.text.slice(0, 200)}`);
    assert.equal(refused.json.error.code, 'estop');
  } finally {
    assert.equal((await call(server, 'DELETE', '/api/v1/robot/estop')).status, 200);
  }
  assert.equal((await tasks(server)).queue, 'paused', 'the queue after the release');
  const submitted = await call(server, 'POST', '/api/v1/tasks', { body: task });
  assert.equal(submitted.status, 202, submitted.text);
  const id = submitted.json.id;
  try {
    const t0 = (await robot(server)).time;
    await until('2 s of robot time', async () => (await robot(server)).time >= t0 + 2, { timeoutMs: 120000 });
    assert.equal(await taskStatus(server, id), 'queued', 'the task waits for the resume');
    const r = await robot(server);
    const v = r.base.velocity;
    assert.ok(Math.abs(v.vx) < 1e-3 && Math.abs(v.vy) < 1e-3 && Math.abs(v.wz) < 1e-3, `base at rest: ${JSON.stringify(v)}`);
    assert.notEqual(r.mode, 'task');
    const viewer = await call(server, 'POST', '/api/v1/tasks/resume', { token: server.viewerToken });
    assert.equal(viewer.status, 403, viewer.text);
    const resumed = await call(server, 'POST', '/api/v1/tasks/resume');
    assert.equal(resumed.status, 200, resumed.text);
    assert.equal(resumed.json.queue, 'running');
    assert.equal((await tasks(server)).queue, 'running');
    await until('the task runs', async () => (await taskStatus(server, id)) !== 'queued', { timeoutMs: 120000 });
  } finally {
    await call(server, 'POST', `/api/v1/tasks/${id}/cancel`);
  }
});

test('engaging the e-stop cancels the running and the queued tasks and pauses the queue', async () => {
  await cancelOpen(server);
  await call(server, 'POST', '/api/v1/tasks/resume');
  const a = (await call(server, 'POST', '/api/v1/tasks', { body: task })).json.id;
  const b = (await call(server, 'POST', '/api/v1/tasks', { body: task })).json.id;
  await until('the first task runs', async () => (await taskStatus(server, a)) === 'running', { timeoutMs: 120000 });
  assert.equal((await call(server, 'POST', '/api/v1/robot/estop')).status, 200);
  try {
    await until('both ended', async () => !['queued', 'running'].includes(await taskStatus(server, a)) &&
                !['queued', 'running'].includes(await taskStatus(server, b)), { timeoutMs: 60000 });
    // The running one ends failed with code estop (always: not cancelled by a race with the
    // control cycle); the queued one is cancelled.
    const ta = (await call(server, 'GET', `/api/v1/tasks/${a}`)).json;
    assert.equal(`${ta.status}/${ta.error && ta.error.code}`, 'failed/estop',
                 `the running task: ${ta.status} ${JSON.stringify(ta.error)}`);
    assert.equal(await taskStatus(server, b), 'cancelled', 'the queued task');
    assert.equal((await tasks(server)).queue, 'paused');
  } finally {
    await call(server, 'DELETE', '/api/v1/robot/estop');
  }
  assert.equal((await tasks(server)).queue, 'paused', 'still paused after the release');
  assert.equal((await call(server, 'POST', '/api/v1/tasks/resume')).status, 200);
});

test('GET /robot gives the latency of the last engagement that latched the e-stop', async () => {
  await call(server, 'DELETE', '/api/v1/robot/estop');
  const r0 = await robot(server);
  assert.ok('estop_latency' in r0, `GET /robot has no estop_latency: ${Object.keys(r0)}`);
  const before = r0.estop_latency;
  assert.ok(before === null || Number.isInteger(before.count), `estop_latency: ${JSON.stringify(before)}`);
  const n0 = before?.count ?? 0;
  const check = (l, count) => {
    assert.equal(l.count, count);
    for (const k of ['wall', 'robot']) assert.ok(Number.isFinite(l[k]) && l[k] >= 0 && l[k] < 60, `${k}: ${l[k]}`);
  };
  try {
    assert.equal((await call(server, 'POST', '/api/v1/robot/estop')).status, 200);
    const first = await until('the latency of the engagement', async () => {
      const l = (await robot(server)).estop_latency;
      return l && l.count > n0 ? l : null;
    }, { timeoutMs: 60000 });
    check(first, n0 + 1);
    // Again while latched: not a new engagement.
    assert.equal((await call(server, 'POST', '/api/v1/robot/estop')).json.already_engaged, true);
    const t0 = (await robot(server)).time;
    await until('0.5 s of robot time', async () => (await robot(server)).time >= t0 + 0.5, { timeoutMs: 60000 });
    check((await robot(server)).estop_latency, n0 + 1);
    assert.equal((await call(server, 'DELETE', '/api/v1/robot/estop')).status, 200);
    assert.equal((await call(server, 'POST', '/api/v1/robot/estop')).status, 200);
    check(await until('the second engagement', async () => {
      const l = (await robot(server)).estop_latency;
      return l.count > n0 + 1 ? l : null;
    }, { timeoutMs: 60000 }), n0 + 2);
  } finally {
    await call(server, 'DELETE', '/api/v1/robot/estop');
    await call(server, 'POST', '/api/v1/tasks/resume');
  }
});

test('the latch and the paused queue survive kill -9 and SIGTERM; a release survives a restart', { skip: ownServerSkip() }, async () => {
  const dataDir = mkdtempSync(join(tmpdir(), 'youbot-latch-'));
  const token = 'latch-operator-token';
  const start = async () => {
    const s = await startServer({ own: true, dataDir, token });
    // Past start-up: the mode says what the control loop does.
    await until('the robot started', async () => (await robot(s)).mode !== 'starting', { timeoutMs: 60000 });
    return s;
  };
  let s;
  try {
    s = await start();
    assert.equal((await robot(s)).estop, false);
    assert.equal((await call(s, 'POST', '/api/v1/robot/estop')).status, 200);
    for (const signal of ['SIGKILL', 'SIGTERM']) {
      await s.stop({ signal });
      s = await start();
      const r = await robot(s);
      assert.equal(r.estop, true, `latched after ${signal}`);
      assert.equal(r.mode, 'estop', `mode after ${signal}`);
      assert.equal((await tasks(s)).queue, 'paused', `queue after ${signal}`);
      const refused = await call(s, 'POST', '/api/v1/tasks', { body: task });
      assert.equal(refused.status, 409, `a task after ${signal}: ${refused.text.slice(0, 200)}`);
    }
    assert.equal((await call(s, 'DELETE', '/api/v1/robot/estop')).status, 200);
    await s.stop({ signal: 'SIGKILL' });
    s = await start();
    assert.equal((await robot(s)).estop, false, 'released after a restart');
    assert.equal((await tasks(s)).queue, 'paused', 'the paused queue survives a restart');
    assert.equal((await call(s, 'POST', '/api/v1/tasks/resume')).status, 200);
  } finally {
    await s?.stop();
    rmSync(dataDir, { recursive: true, force: true });
  }
});
