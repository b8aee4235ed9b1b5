// Bounds a runaway script or a flood meets: descriptor exhaustion (finding 7), at most 16 queued
// tasks, at most 64 stored colour filters and the paginated task list (finding 10).
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { spawn } from 'node:child_process';
import { join, dirname } from 'node:path';
import { fileURLToPath } from 'node:url';
import { createInterface } from 'node:readline';
import { startServer, call, until, ownServerSkip } from './harness.mjs';

const here = dirname(fileURLToPath(import.meta.url));
let server;
before(async () => { server = await startServer(); });
after(async () => {
  if (server) {
    await call(server, 'DELETE', '/api/v1/robot/estop').catch(() => {});
    await cancelOpen(server).catch(() => {});
    await call(server, 'POST', '/api/v1/tasks/resume').catch(() => {});
  }
  await server?.stop();
});

const task = { object_colour: 'green', release_colour: 'blue' };
const isOpen = (t) => t.status === 'queued' || t.status === 'running';

/// Every task, newest page first, whatever the page size (follows next_before when there is one).
async function allTasks(s) {
  const out = [];
  let before = null;
  for (let page = 0; page < 1000; page++) {
    const r = await call(s, 'GET', `/api/v1/tasks?limit=200${before === null ? '' : `&before=${before}`}`);
    assert.equal(r.status, 200, r.text);
    out.unshift(...r.json.tasks);
    before = r.json.next_before ?? null;
    if (before === null) return out;
  }
  throw new Error('more than 1000 pages of tasks');
}

async function cancelOpen(s) {
  for (const t of (await allTasks(s)).filter(isOpen)) await call(s, 'POST', `/api/v1/tasks/${t.id}/cancel`);
}

/// Engage and release: the queue is then paused, so submitted tasks stay queued.
async function pauseQueue(s) {
  assert.equal((await call(s, 'POST', '/api/v1/robot/estop')).status, 200);
  assert.equal((await call(s, 'DELETE', '/api/v1/robot/estop')).status, 200);
}

test('at most 16 queued tasks: 40 quick submissions, the rest 409 queue_full', async () => {
  await cancelOpen(server);
  await pauseQueue(server);  // nothing runs: all that are accepted stay queued
  const ids = [];
  const refused = [];
  try {
    for (let i = 0; i < 40; i++) {
      const r = await call(server, 'POST', '/api/v1/tasks', { body: task });
      if (r.status === 202) ids.push(r.json.id);
      else refused.push(r);
    }
    assert.equal(ids.length, 16, `accepted ${ids.length}; refused: ${refused.slice(0, 1).map((r) => r.text)}`);
    assert.equal(refused.length, 24);
    for (const r of refused) {
      assert.equal(r.status, 409, r.text);
      assert.equal(r.json.error.code, 'queue_full', r.text);
      assert.equal(r.json.error.details.limit, 16, r.text);
    }
  } finally {
    for (const id of ids) await call(server, 'POST', `/api/v1/tasks/${id}/cancel`);
    await call(server, 'POST', '/api/v1/tasks/resume');
  }
  for (const id of ids) {  // a running one ends at the next cycle (202 at once)
    await until(`task ${id} cancelled`, async () => (await call(server, 'GET', `/api/v1/tasks/${id}`)).json.status === 'cancelled');
  }
});

test('at most 64 stored colour filters: beyond, 409 limit_reached; replacing a name still works', async () => {
  const filter = { hue: [100, 120], saturation: [0.2, 1], lightness: [0.2, 0.8] };
  const stored = Object.keys((await call(server, 'GET', '/api/v1/colours')).json.colours);
  const mine = [];
  try {
    let i = 0, refused;
    while (stored.length + mine.length < 80) {
      const name = `limit-probe-${i++}`;
      const r = await call(server, 'PUT', `/api/v1/colours/${name}`, { body: filter });
      if (r.status !== 200) { refused = r; break; }
      mine.push(name);
    }
    assert.equal(stored.length + mine.length, 64, `stored ${stored.length + mine.length} filters`);
    assert.equal(refused?.status, 409, refused?.text);
    assert.equal(refused.json.error.code, 'limit_reached');
    assert.equal(refused.json.error.details.limit, 64);
    const replaced = await call(server, 'PUT', `/api/v1/colours/${mine.at(-1) ?? stored[0]}`, { body: { ...filter, hue: [130, 140] } });
    assert.equal(replaced.status, 200, `replacing at the limit: ${replaced.text}`);
  } finally {
    for (const name of mine) await call(server, 'DELETE', `/api/v1/colours/${name}`);
  }
  assert.deepEqual(Object.keys((await call(server, 'GET', '/api/v1/colours')).json.colours).sort(), [...stored].sort());
});

test('GET /tasks?limit=N&before=ID pages from the newest, oldest first in a page, with next_before', async () => {
  await cancelOpen(server);
  await pauseQueue(server);
  const made = [];
  try {
    for (let i = 0; i < 5; i++) made.push((await call(server, 'POST', '/api/v1/tasks', { body: task })).json.id);
  } finally {
    for (const id of made) await call(server, 'POST', `/api/v1/tasks/${id}/cancel`);
    await call(server, 'POST', '/api/v1/tasks/resume');
  }
  const all = (await allTasks(server)).map((t) => t.id);
  assert.deepEqual(all, [...all].sort((a, b) => a - b), 'oldest first');
  const newest = Math.max(...all);
  assert.ok(made.every((id) => all.includes(id)));

  const first = await call(server, 'GET', '/api/v1/tasks');
  assert.equal(first.status, 200);
  assert.ok(['running', 'paused'].includes(first.json.queue), first.json.queue);
  assert.equal(first.json.tasks.length, Math.min(100, all.length), 'default limit 100');
  assert.equal(first.json.tasks.at(-1).id, newest);
  assert.equal(first.json.next_before, all.length > 100 ? first.json.tasks[0].id : null);

  // Pages of 2 from the newest down to the first task.
  const pages = [];
  let before = null;
  for (;;) {
    const r = await call(server, 'GET', `/api/v1/tasks?limit=2${before === null ? '' : `&before=${before}`}`);
    assert.equal(r.status, 200, r.text);
    const ids = r.json.tasks.map((t) => t.id);
    assert.ok(ids.length >= 1 && ids.length <= 2, `page ${ids}`);
    assert.deepEqual(ids, [...ids].sort((a, b) => a - b), 'oldest first in a page');
    if (before !== null) assert.ok(ids.every((id) => id < before), `ids < ${before}: ${ids}`);
    pages.unshift(...ids);
    const older = all.some((id) => id < ids[0]);
    assert.equal(r.json.next_before, older ? ids[0] : null, `next_before of page ${ids}`);
    if (r.json.next_before === null) break;
    before = r.json.next_before;
  }
  assert.deepEqual(pages, all, 'the pages cover every task once');
  const below = await call(server, 'GET', `/api/v1/tasks?limit=3&before=${made[3]}`);
  assert.deepEqual(below.json.tasks.map((t) => t.id), all.filter((id) => id < made[3]).slice(-3));
  assert.equal((await call(server, 'GET', '/api/v1/tasks?limit=200')).status, 200);
  assert.equal((await call(server, 'GET', '/api/v1/tasks?limit=1')).json.tasks.length, 1);
  for (const q of ['limit=0', 'limit=201', 'limit=-1', 'limit=abc', 'limit=1.5', 'limit=', 'before=abc', 'before=1.5', 'before=-x']) {
    const r = await call(server, 'GET', `/api/v1/tasks?${q}`);
    assert.equal(r.status, 422, `${q}: ${r.status} ${r.text.slice(0, 200)}`);
    assert.equal(r.json.error.code, 'invalid_request', q);
  }
});

test('1,100 idle connections against a 1,024 fd limit: the e-stop still answers, the log stays short', { skip: ownServerSkip() }, async () => {
  const s = await startServer({ own: true, token: 'fd-operator-token', wrapper: ['prlimit', '--nofile=1024:1024', '--'],
                                countStderr: { emfile: /Too many open files/ } });
  const { hostname, port } = new URL(s.url);
  // The flood in a child with a raised limit of its own (this process may have only 1,024).
  const flood = spawn('sh', ['-c', 'ulimit -n 4096 2>/dev/null || ulimit -n "$(ulimit -Hn)"; exec "$0" "$@"',
                             process.execPath, join(here, 'fd_flood.mjs'), hostname, port, '1100'],
                      { stdio: ['pipe', 'pipe', 'inherit'] });
  const lines = [];
  createInterface({ input: flood.stdout }).on('line', (l) => lines.push(JSON.parse(l)));
  try {
    const opened = await until('the 1,100 connections settled', () => lines.find((l) => 'opened' in l), { timeoutMs: 120000 });
    assert.ok(opened.opened >= 1050, `connections opened: ${JSON.stringify(opened)}`);
    const stop = await call(s, 'POST', '/api/v1/robot/estop', { timeoutMs: 60000 })
      .catch((e) => ({ status: `no answer: ${e.name} ${e.cause?.code ?? e.message}` }));
    assert.equal(stop.status, 200, 'the operator e-stop through the flood');
    assert.equal((await call(s, 'GET', '/api/v1/robot', { timeoutMs: 60000 })).json.estop, true);
    assert.equal((await call(s, 'DELETE', '/api/v1/robot/estop', { timeoutMs: 60000 })).status, 200);
    // At its cap the server makes room by closing idle unauthenticated connections.
    await until('the server closes some of the idle connections', () => lines.some((l) => l.closed_by_server > 0),
                { timeoutMs: 120000 });
  } finally {
    flood.stdin.end();
    await new Promise((r) => (flood.exitCode === null ? flood.once('exit', r) : r()));
  }
  assert.equal((await call(s, 'GET', '/api/v1/health', { token: null, timeoutMs: 60000 })).status, 200);
  await s.stop();
  assert.ok(s.stderrCounts.emfile < 100, `"Too many open files" logged ${s.stderrCounts.emfile} times (of ${s.stderr.total} lines)`);
});
