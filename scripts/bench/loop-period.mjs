// The control loop's period while the robot thinks (issue: "a control loop that never waits").
// Each run: its own youbot-server on the simulation at --speed 1 (the loop at 50 Hz of wall
// time), a pick-and-place task green → blue, and beside it 8 viewers downloading
// /api/v1/camera/rgb.jpg in loops and 5 dashboard-like stream clients (state, clouds at 5 Hz,
// tasks) that read everything. First the demo scene, then random scenes of task-batch.mjs.
// Figures: the wall time between two cycle starts (the server's histogram
// youbot_control_loop_period_wall_seconds, read before and after each task: p50, p99 as the
// bucket bound, the longest), the viewers' rgb.jpg latency (all, and while grasp synthesis
// runs), and how often a stream client was closed. A baseline: the same server idle, no load.
//   node scripts/bench/loop-period.mjs [random_scenes=20] [first_seed=1001]
// Exit 1 on a failed request or a closed stream; the figures are reported, not asserted.
import { mkdtempSync, writeFileSync } from 'node:fs';
import { join } from 'node:path';
import { tmpdir, loadavg, cpus } from 'node:os';
import WebSocket from 'ws';
import { startServer, call, until } from '../../tests/api/harness.mjs';
import { makeScene } from './task-batch.mjs';

const [scenes = 20, firstSeed = 1001] = process.argv.slice(2).map(Number);
if (!Number.isInteger(scenes) || scenes < 0 || !Number.isInteger(firstSeed)) {
  console.error('usage: node scripts/bench/loop-period.mjs [random_scenes=20] [first_seed=1001]');
  process.exit(2);
}
const failures = [];
const fail = (what) => { failures.push(what); console.error(`FAILED: ${what}`); };
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
const q = (a, p) => { const s = [...a].sort((x, y) => x - y); return s.length ? s[Math.min(s.length - 1, Math.max(0, Math.ceil(p * s.length) - 1))] : NaN; };

/// The period histogram of /metrics: {bounds, cumulative counts, max}.
async function histogram(server) {
  const text = (await call(server, 'GET', '/metrics', { timeoutMs: 60000 })).text;
  const buckets = [...text.matchAll(/^youbot_control_loop_period_wall_seconds_bucket\{le="([^"]+)"\} (\d+)/mg)]
    .map((m) => [m[1] === '+Inf' ? Infinity : Number(m[1]), Number(m[2])]);
  const max = Number(/^youbot_control_loop_period_max_seconds (\S+)/m.exec(text)?.[1]);
  return { buckets, max };
}
/// p50, p99 (as the bound of the bucket holding them) and the longest period between two reads.
function periods(before, after) {
  const d = after.buckets.map(([le, n], i) => [le, n - (before.buckets[i]?.[1] ?? 0)]);
  const total = d[d.length - 1][1];
  const at = (p) => d.find(([, n]) => n >= p * total)?.[0];
  let highest = 0;
  for (let i = 0; i < d.length; i++) if (d[i][1] > (i ? d[i - 1][1] : 0)) highest = i;
  const longest = after.max > before.max ? after.max : `≤ ${d[highest][0]}`;
  const over = (le) => total - (d.find(([b]) => b === le)?.[1] ?? 0);
  return { cycles: total, p50: at(0.5), p99: at(0.99), max: longest, over22ms: over(0.022), over40ms: over(0.04) };
}

/// One task on `server` with the load beside it.
async function run(server, label) {
  let loading = true;
  const jpeg = [], jpegSynthesis = [];
  let step = -1;
  async function viewer() {
    while (loading) {
      const t0 = performance.now();
      const r = await call(server, 'GET', '/api/v1/camera/rgb.jpg', { token: server.viewerToken, timeoutMs: 60000 })
        .catch((e) => ({ status: `no answer (${e.cause?.code ?? e.message})` }));
      const ms = performance.now() - t0;
      if (r.status !== 200) { fail(`${label}: rgb.jpg ${r.status}`); return; }
      jpeg.push(ms);
      if (step === 4) jpegSynthesis.push(ms);
    }
  }
  let closes = 0;
  const clients = Array.from({ length: 5 }, () => {
    const ws = new WebSocket(server.url.replace('http', 'ws') + '/api/v1/stream?token=' + server.viewerToken);
    ws.on('open', () => ws.send(JSON.stringify({ subscribe: ['state', 'cloud', 'tasks'], cloud_hz: 5 })));
    ws.on('message', () => {});
    ws.on('close', () => { if (loading) closes++; });
    ws.on('error', () => {});
    return ws;
  });
  await until('stream clients open', () => clients.every((c) => c.readyState === WebSocket.OPEN), { timeoutMs: 60000 });
  const before = await histogram(server);
  const load = Array.from({ length: 8 }, viewer);
  const post = await call(server, 'POST', '/api/v1/tasks', { body: { object_colour: 'green', release_colour: 'blue' } });
  if (post.status !== 202) throw new Error(`POST /tasks: ${post.status} ${post.text}`);
  let task = post.json;
  while (!['succeeded', 'failed', 'cancelled'].includes(task.status)) {
    await sleep(100);
    task = (await call(server, 'GET', `/api/v1/tasks/${task.id}`, { timeoutMs: 60000 })).json;
    step = task.step;
  }
  const after = await histogram(server);
  loading = false;
  await Promise.all(load);
  clients.forEach((c) => c.close());
  if (closes) fail(`${label}: ${closes} stream client(s) closed by the server during the task`);
  return { label, status: task.status, error: task.error?.code, durations: task.result?.step_durations ?? {},
           sim: task.result?.duration ?? 0, think: task.result?.think_seconds ?? 0,
           period: periods(before, after), jpeg, jpegSynthesis, closes };
}

const fmt = (x) => (typeof x === 'number' ? (x * 1000).toFixed(1) : x);
function report(r) {
  const p = r.period;
  console.log(`${r.label}: ${r.status}${r.error ? ` (${r.error})` : ''}, sim ${r.sim.toFixed(1)} s (thinking ${r.think.toFixed(1)} s) | ` +
              `period [ms] p50 ${fmt(p.p50)} p99 ${fmt(p.p99)} max ${fmt(p.max)} (${p.cycles} cycles, ${p.over22ms} > 22 ms, ${p.over40ms} > 40 ms) | ` +
              `rgb.jpg [ms] p99 ${q(r.jpeg, 0.99).toFixed(1)} (${r.jpeg.length}), during synthesis p99 ${q(r.jpegSynthesis, 0.99).toFixed(1)} (${r.jpegSynthesis.length})`);
}

const results = [];
const dir = mkdtempSync(join(tmpdir(), 'youbot-loop-period-'));
try {
  {
    const server = await startServer({ own: true, speed: '1', token: 'bench-operator-token', args: ['--seed', '1'] });
    try {
      await until('the robot started', async () => (await call(server, 'GET', '/api/v1/robot')).json.mode !== 'starting');
      const before = await histogram(server);
      await sleep(10000);
      const idle = periods(before, await histogram(server));
      console.log(`baseline, idle 10 s, no load: period [ms] p50 ${fmt(idle.p50)} p99 ${fmt(idle.p99)} max ${fmt(idle.max)} (${idle.cycles} cycles)`);
      const r = await run(server, 'demo scene');
      report(r);
      results.push(r);
    } finally {
      await server.stop();
    }
  }
  for (let seed = firstSeed; seed < firstSeed + scenes; seed++) {
    const file = join(dir, `scene-${seed}.json`);
    writeFileSync(file, JSON.stringify(makeScene(seed)));
    const server = await startServer({ own: true, speed: '1', token: 'bench-operator-token', args: ['--scene', file, '--seed', String(seed)] });
    try {
      const r = await run(server, `random scene ${seed}`);
      report(r);
      results.push(r);
    } catch (e) {
      fail(`scene ${seed}: ${e.message}`);
    } finally {
      await server.stop();
    }
  }
} catch (e) {
  fail(e.message);
}

if (results.length) {
  const all = results.map((r) => r.period);
  const jpeg = results.flatMap((r) => r.jpeg), synth = results.flatMap((r) => r.jpegSynthesis);
  const numeric = all.map((p) => (typeof p.max === 'number' ? p.max : Number(String(p.max).replace('≤ ', ''))));
  console.log(`\n${results.length} tasks (${results.filter((r) => r.status === 'succeeded').length} succeeded) on ${cpus().length} cores, load average ${loadavg().map((x) => x.toFixed(2)).join(' ')}`);
  console.log(`period: p99 per task ≤ ${fmt(Math.max(...all.map((p) => p.p99)))} ms; the longest ${fmt(Math.max(...numeric))} ms; ` +
              `${all.reduce((a, p) => a + p.over22ms, 0)} of ${all.reduce((a, p) => a + p.cycles, 0)} cycles > 22 ms, ${all.reduce((a, p) => a + p.over40ms, 0)} > 40 ms`);
  console.log(`rgb.jpg: p99 ${q(jpeg, 0.99).toFixed(1)} ms over ${jpeg.length}; during grasp synthesis p99 ${q(synth, 0.99).toFixed(1)} ms over ${synth.length}`);
  console.log(`stream clients closed by the server: ${results.reduce((a, r) => a + r.closes, 0)}`);
}
process.exit(failures.length ? 1 : 0);
