// WebSocket stream under load: N reading + M non-reading clients, clouds at 10 Hz.
// Reports server memory over time (must stay bounded and flat), the age of the cloud frames the
// readers get (robot time of the latest state minus the frame's robot time, at --speed 1 ≈ wall
// time), dropped/closed counters from /metrics, and whether every control message (subscription
// acknowledgements sent by the readers during the run) arrived.
//   node scripts/bench/stream-load.mjs [seconds=30] [readers=50] [stalled=10]
import { readFileSync } from 'node:fs';
import WebSocket from 'ws';
import { startServer, call } from '../../tests/api/harness.mjs';

const [secs = 30, readers = 50, stalled = 10] = process.argv.slice(2).map(Number);
process.env.YOUBOT_SERVER_ARGS = '';
const server = await startServer(['--speed', '1']);
const wsUrl = server.url.replace('http', 'ws') + '/api/v1/stream?token=' + server.token;
const pid = server.child?.pid ?? Number(process.env.YOUBOT_SERVER_PID);
const rss = () => Number(/VmRSS:\s+(\d+)/.exec(readFileSync(`/proc/${pid}/status`, 'utf8'))[1]) / 1024;

const ages = [];
let clouds = 0, acksExpected = 0, acksGot = 0;
const sockets = [];
function open(reading) {
  return new Promise((resolve) => {
    const ws = new WebSocket(wsUrl);
    let stateTime = null;
    ws.on('open', () => {
      ws.send(JSON.stringify({ subscribe: ['state', 'tasks', 'cloud'], cloud_hz: 10, id: 0 }));
      if (!reading) ws._socket.pause();  // never read again: the server must cope
      resolve(ws);
    });
    ws.on('message', (data, binary) => {
      if (!reading) return;
      if (binary) {
        clouds++;
        const t = data.readDoubleLE(8);
        if (stateTime !== null) ages.push(stateTime - t);
      } else {
        const m = JSON.parse(data);
        if (m.type === 'state') stateTime = m.time;
        if (m.type === 'subscribed' && m.id > 0) acksGot++;
      }
    });
    ws.on('error', () => {});
    sockets.push(ws);
  });
}
for (let i = 0; i < readers; i++) await open(true);
for (let i = 0; i < stalled; i++) await open(false);

const memory = [];
const t0 = Date.now();
let n = 0;
while (Date.now() - t0 < secs * 1000) {
  await new Promise((r) => setTimeout(r, 1000));
  memory.push(Math.round(rss()));
  // One control message per reader per second: each must be acknowledged.
  n++;
  sockets.slice(0, readers).forEach((ws) => { if (ws.readyState === 1) { ws.send(JSON.stringify({ subscribe: ['state', 'tasks', 'cloud'], cloud_hz: 10, id: n })); acksExpected++; } });
}
await new Promise((r) => setTimeout(r, 1000));
const metrics = (await call(server, 'GET', '/metrics')).text;
const metric = (name) => Number(new RegExp(`^${name} (\\S+)`, 'm').exec(metrics)?.[1]);
ages.sort((a, b) => a - b);
const q = (p) => ages.length ? ages[Math.min(ages.length - 1, Math.floor(p * ages.length))] : NaN;
const half = Math.floor(memory.length / 2);
const avg = (a) => a.reduce((x, y) => x + y, 0) / a.length;
console.log(JSON.stringify({
  seconds: secs, readers, stalled,
  cloud_frames_per_reader_per_s: +(clouds / readers / secs).toFixed(2),
  cloud_age_s: { p50: +q(0.5).toFixed(3), p99: +q(0.99).toFixed(3), max: +q(1).toFixed(3) },
  server_rss_mb: { first: memory[0], last: memory.at(-1), max: Math.max(...memory),
                   first_half_avg: +avg(memory.slice(0, half)).toFixed(1), second_half_avg: +avg(memory.slice(half)).toFixed(1) },
  control_acks: `${acksGot}/${acksExpected}`,
  dropped_cloud_frames: metric('youbot_ws_dropped_cloud_frames_total'),
  closed_slow_clients: metric('youbot_ws_closed_slow_total'),
  clients_at_end: metric('youbot_ws_clients'),
}, null, 1));
sockets.forEach((ws) => ws.terminate());
await server.stop();
process.exit(0);
