// E-stop latency under load: from the request reaching the server to the zero set-point applied
// to the robot (GET /api/v1/robot `estop_latency`, wall and robot time), and the client's round
// trip of POST /api/v1/robot/estop (from a worker thread that does nothing else). First a baseline with no load, then with the load of the issue:
// 8 viewers downloading /api/v1/camera/cloud.ply in loops, 20 stream clients subscribed to state
// and clouds at 15 Hz that never read (kept at 20: the server closes stalled ones), and a
// pick-and-place task running at each engagement. Its own server (sim, --speed 1, own data dir,
// fixed tokens) on loopback; it stops by itself. Exit 1 on a failed request.
//   node scripts/bench/estop-latency.mjs [engagements=40]
import { loadavg, cpus } from 'node:os';
import { Worker } from 'node:worker_threads';
import net from 'node:net';
import { randomBytes } from 'node:crypto';
import { startServer, call, until } from '../../tests/api/harness.mjs';

const engagements = Number(process.argv[2] ?? 40);
if (!Number.isInteger(engagements) || engagements < 1 || engagements > 10000) {
  console.error('usage: node scripts/bench/estop-latency.mjs [engagements=40]');
  process.exit(2);
}
const server = await startServer({ own: true, speed: '1', token: 'bench-operator-token',
                                   viewerToken: 'bench-viewer-token', args: ['--seed', '1'] });
const failures = [];
const fail = (what) => { failures.push(what); console.error(`FAILED: ${what}`); };

/// A control request that must succeed (2xx).
async function must(method, path, options = {}) {
  const r = await call(server, method, path, { timeoutMs: 60000, ...options })
    .catch((e) => ({ status: `no answer (${e.cause?.code ?? e.message})`, text: '' }));
  if (!(r.status >= 200 && r.status < 300)) {
    fail(`${method} ${path}: ${r.status} ${r.text?.slice(0, 200)}`);
    throw new Error(`${method} ${path} failed`);
  }
  return r;
}
const robot = async () => (await must('GET', '/api/v1/robot')).json;
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

// The e-stop is sent from a worker thread of its own, so that the round trip does not include this
// thread's event loop (busy reading the viewers' clouds).
const prober = new Worker(`
  const { parentPort, workerData } = require('node:worker_threads');
  parentPort.on('message', async () => {
    const t0 = performance.now();
    try {
      const res = await fetch(workerData.url + '/api/v1/robot/estop', { method: 'POST',
        headers: { authorization: 'Bearer ' + workerData.token }, signal: AbortSignal.timeout(60000) });
      const text = await res.text();
      parentPort.postMessage({ rtt: performance.now() - t0, status: res.status, text });
    } catch (e) {
      parentPort.postMessage({ rtt: performance.now() - t0, status: 'no answer (' + (e.cause?.code ?? e.message) + ')', text: '' });
    }
  });`, { eval: true, workerData: { url: server.url, token: server.token } });
function engage() {
  return new Promise((resolve) => { prober.once('message', resolve); prober.postMessage('engage'); });
}

// ---- load ---------------------------------------------------------------------------------------
let loading = false;
let cloudDownloads = 0;
async function viewer() {
  while (loading) {
    const r = await call(server, 'GET', '/api/v1/camera/cloud.ply', { token: server.viewerToken, timeoutMs: 60000 })
      .catch((e) => ({ status: `no answer (${e.cause?.code ?? e.message})`, text: '' }));
    if (r.status !== 200) { fail(`GET /api/v1/camera/cloud.ply: ${r.status} ${r.text?.slice(0, 120)}`); return; }
    cloudDownloads++;
  }
}

/// A stream client that completes the handshake, subscribes to state and clouds at 15 Hz and then
/// never reads (its socket is paused).
const stalled = [];
function stalledClient() {
  const { hostname, port } = new URL(server.url);
  return new Promise((resolve) => {
    const sock = net.connect({ host: hostname, port: Number(port) });
    let buf = Buffer.alloc(0);
    const timer = setTimeout(() => { fail('stream handshake: no 101 within 60 s'); sock.destroy(); resolve(); }, 60000);
    sock.on('error', () => {});
    sock.on('data', function onData(d) {
      buf = Buffer.concat([buf, d]);
      const end = buf.indexOf('\r\n\r\n');
      if (end < 0) return;
      clearTimeout(timer);
      sock.off('data', onData);
      if (!/^HTTP\/1\.1 101/.test(buf.toString('latin1', 0, 12))) fail(`stream handshake: ${buf.toString('latin1', 0, 40)}`);
      const payload = Buffer.from(JSON.stringify({ subscribe: ['state', 'cloud'], cloud_hz: 15 }));
      const mask = randomBytes(4);
      const masked = Buffer.from(payload.map((b, i) => b ^ mask[i & 3]));
      sock.write(Buffer.concat([Buffer.from([0x81, 0x80 | 126, payload.length >> 8, payload.length & 255]), mask, masked]));
      sock.pause();  // never read again
      stalled.push(sock);
      resolve();
    });
    sock.write(`GET /api/v1/stream?token=${server.viewerToken} HTTP/1.1\r\nHost: ${new URL(server.url).host}\r\n` +
               `Upgrade: websocket\r\nConnection: Upgrade\r\nSec-WebSocket-Key: ${randomBytes(16).toString('base64')}\r\n` +
               'Sec-WebSocket-Version: 13\r\n\r\n');
  });
}
const metric = async (name) => Number(new RegExp(`^${name} (\\S+)`, 'm').exec((await must('GET', '/metrics')).text)?.[1]);
/// Keeps 20 stalled clients connected while loading (the server closes clients that stop reading).
const connected = [];  // youbot_ws_clients samples while loading
async function keepStalled() {
  while (loading) {
    const have = await metric('youbot_ws_clients');
    connected.push(have);
    for (let i = have; i < 20 && loading; i++) await stalledClient();
    await sleep(500);
  }
}

// ---- the task -----------------------------------------------------------------------------------
async function taskRunning() {
  if ((await must('GET', '/api/v1/tasks?limit=1')).json.queue === 'paused') await must('POST', '/api/v1/tasks/resume');
  const id = (await must('POST', '/api/v1/tasks', { body: { object_colour: 'green', release_colour: 'blue' } })).json.id;
  await until(`task ${id} running`, async () => (await must('GET', `/api/v1/tasks/${id}`)).json.status !== 'queued',
              { timeoutMs: 120000 });
  const status = (await must('GET', `/api/v1/tasks/${id}`)).json.status;
  if (status !== 'running') console.error(`note: task ${id} was ${status} before the engagement`);
}

// ---- one phase ----------------------------------------------------------------------------------
async function measure(name, withTask) {
  const wall = [], robotMs = [], rtt = [];
  let count = (await robot()).estop_latency?.count ?? 0;
  for (let i = 0; i < engagements; i++) {
    if (withTask) await taskRunning();
    await sleep(200 + Math.random() * 800);
    const r = await engage();
    if (r.status !== 200) {
      fail(`POST /api/v1/robot/estop: ${r.status} ${r.text.slice(0, 200)}`);
      throw new Error('the e-stop failed');
    }
    rtt.push(r.rtt);
    if (JSON.parse(r.text).already_engaged) fail('the e-stop was already engaged');
    const l = await until('estop_latency.count to increment', async () => {
      const x = (await robot()).estop_latency;
      return x && x.count > count ? x : null;
    }, { timeoutMs: 60000 });
    if (l.count !== count + 1) fail(`estop_latency.count went from ${count} to ${l.count}`);
    count = l.count;
    wall.push(l.wall * 1000);
    robotMs.push(l.robot * 1000);
    await must('DELETE', '/api/v1/robot/estop');
    await must('POST', '/api/v1/tasks/resume');
  }
  return { name, wall, robot: robotMs, rtt, load: loadavg().map((x) => +x.toFixed(2)) };
}

const q = (a, p) => { const s = [...a].sort((x, y) => x - y); return s[Math.min(s.length - 1, Math.max(0, Math.ceil(p * s.length) - 1))]; };
const fig = (a) => ({ p50: +q(a, 0.5).toFixed(2), p99: +q(a, 0.99).toFixed(2), max: +Math.max(...a).toFixed(2) });

let results;
try {
  await until('the robot started', async () => (await robot()).mode !== 'starting', { timeoutMs: 60000 });
  const baseline = await measure('baseline (no load)', false);
  loading = true;
  const load = [...Array.from({ length: 8 }, viewer), keepStalled()];
  await until('20 stalled stream clients opened', () => stalled.length >= 20, { timeoutMs: 120000 });
  const loaded = await measure('loaded (8 cloud.ply viewers, 20 stalled stream clients, a task)', true);
  loading = false;
  await Promise.all(load);
  results = [baseline, loaded];
} catch (e) {
  fail(e.message);
} finally {
  loading = false;
  stalled.forEach((s) => s.destroy());
  await prober.terminate();
  await server.stop();
}

if (results) {
  console.log(`e-stop latency over ${engagements} engagements per phase (${cpus().length} cores; server --speed 1)`);
  for (const r of results) {
    console.log(`\n${r.name}; load average at the end ${r.load.join(' ')}`);
    console.log(`  server, wall  [ms]  ${JSON.stringify(fig(r.wall))}`);
    console.log(`  server, robot [ms]  ${JSON.stringify(fig(r.robot))}`);
    console.log(`  client round trip [ms]  ${JSON.stringify(fig(r.rtt))}`);
  }
  const avg = connected.reduce((a, b) => a + b, 0) / Math.max(1, connected.length);
  console.log(`\ncloud.ply downloads during the loaded phase: ${cloudDownloads}; stalled stream clients opened: ` +
              `${stalled.length} (the server closes those that stop reading; connected at a time: ` +
              `min ${Math.min(...connected)}, mean ${avg.toFixed(1)}, max ${Math.max(...connected)})`);
}
if (failures.length) {
  console.error(`${failures.length} failed request(s)`);
  process.exit(1);
}
process.exit(0);
