// Security regressions of the WebSocket stream `/api/v1/stream` (finding 2): a viewer flooding
// invalid messages and leaving, a client that never reads, deeply nested JSON (and the same
// bound on HTTP bodies). The server must stay up and answer.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import net from 'node:net';
import { randomBytes } from 'node:crypto';
import WebSocket from 'ws';
import { startServer, call, until, hostHeader, exitNote } from './harness.mjs';

let server;
before(async () => { server = await startServer(); });
after(async () => { await server?.stop(); });

/// A masked client frame (RFC 6455 5.2), FIN set.
function frame(opcode, payload) {
  const data = Buffer.from(payload);
  const len = data.length;
  const head = len < 126 ? Buffer.from([0x80 | opcode, 0x80 | len])
    : len < 65536 ? Buffer.from([0x80 | opcode, 0x80 | 126, len >> 8, len & 255])
      : Buffer.concat([Buffer.from([0x80 | opcode, 0x80 | 127]), (() => { const b = Buffer.alloc(8); b.writeBigUInt64BE(BigInt(len)); return b; })()]);
  const mask = randomBytes(4);
  const body = Buffer.alloc(len);
  for (let i = 0; i < len; i++) body[i] = data[i] ^ mask[i & 3];
  return Buffer.concat([head, mask, body]);
}

/// Completes the handshake on a raw socket; resolves the socket once the 101 has arrived.
function rawStream(s, token) {
  const { hostname, port } = new URL(s.url);
  return new Promise((resolve, reject) => {
    const sock = net.connect({ host: hostname, port: Number(port) });
    let buf = Buffer.alloc(0);
    const timer = setTimeout(() => { sock.destroy(); reject(new Error('no 101 within 30 s')); }, 30000);
    const onData = (d) => {
      buf = Buffer.concat([buf, d]);
      const end = buf.indexOf('\r\n\r\n');
      if (end < 0) return;
      clearTimeout(timer);
      sock.off('data', onData);
      const status = buf.subarray(0, end).toString('latin1').split('\r\n')[0];
      if (!/^HTTP\/1\.1 101/.test(status)) { sock.destroy(); reject(new Error(`handshake: ${status}`)); return; }
      resolve(sock);
    };
    sock.on('data', onData);
    sock.on('error', (e) => { clearTimeout(timer); reject(e); });
    sock.write(`GET /api/v1/stream?token=${token} HTTP/1.1\r\nHost: ${hostHeader(s)}\r\nUpgrade: websocket\r\n` +
               `Connection: Upgrade\r\nSec-WebSocket-Key: ${randomBytes(16).toString('base64')}\r\nSec-WebSocket-Version: 13\r\n\r\n`);
  });
}

/// A reading client: resolves once subscribed; `messages` collects its text messages.
function openStream(s, token, subscribe = { subscribe: ['state'], id: 1 }) {
  return new Promise((resolve, reject) => {
    const ws = new WebSocket(s.url.replace('http', 'ws') + '/api/v1/stream?token=' + token);
    const messages = [];
    const timer = setTimeout(() => reject(new Error('stream: no subscription ack within 60 s')), 60000);
    ws.on('message', (data, binary) => {
      if (binary) return;
      const m = JSON.parse(data.toString());
      messages.push(m);
      if (m.type === 'subscribed') { clearTimeout(timer); resolve({ ws, messages }); }
    });
    ws.on('open', () => ws.send(JSON.stringify(subscribe)));
    ws.on('error', (e) => { clearTimeout(timer); reject(e); });
  });
}

/// Closes a `ws` client and waits for the close handshake (or gives up after 30 s).
function closeWs(ws) {
  return new Promise((resolve) => {
    if (ws.readyState === WebSocket.CLOSED) return resolve();
    const timer = setTimeout(() => { ws.terminate(); resolve(); }, 30000);
    ws.once('close', () => { clearTimeout(timer); resolve(); });
    ws.close();
  });
}

/// Sends one text message on an open `ws` client and resolves the next text reply.
function ask(ws, text) {
  return new Promise((resolve, reject) => {
    const timer = setTimeout(() => reject(new Error('no reply within 60 s')), 60000);
    const on = (data, binary) => {
      if (binary) return;
      const s = data.toString();
      const m = JSON.parse(s);
      if (m.type !== 'error' && m.type !== 'subscribed') return;  // state etc.
      clearTimeout(timer);
      ws.off('message', on);
      resolve({ m, raw: s });
    };
    ws.on('message', on);
    ws.send(text);
  });
}

async function assertAlive(s, what) {
  const h = await call(s, 'GET', '/api/v1/health', { token: null, timeoutMs: 60000 }).catch((e) => ({ status: e.message }));
  if (h.status !== 200) assert.fail(`${what}: health ${h.status}; ${await exitNote(s)}`);
}

const metric = async (s, name) => Number(new RegExp(`^${name} (\\S+)`, 'm').exec((await call(s, 'GET', '/metrics')).text)?.[1]);

test('a viewer sending 2,000 invalid messages at once and leaving does not crash the server (5 times)', async () => {
  const token = server.viewerToken ?? server.token;
  const flood = Buffer.concat(Array.from({ length: 2000 }, () => frame(0x1, 'x')));
  for (let round = 1; round <= 5; round++) {
    const sock = await rawStream(server, token);
    // One write, then the FIN at once (half-close: the server's replies go unread).
    const closed = new Promise((r) => { sock.once('close', r); setTimeout(r, 60000).unref(); });
    sock.on('error', () => {});
    sock.end(flood);
    await closed;
    sock.destroy();
    await assertAlive(server, `after flood ${round}`);
  }
  const { ws, messages } = await openStream(server, token);
  try {
    assert.equal(messages.find((m) => m.type === 'subscribed')?.state, true, 'a new stream subscribes');
    await until('a state message on the new stream', () => messages.some((m) => m.type === 'state'), { timeoutMs: 60000 });
  } finally {
    await closeWs(ws);
  }
});

test('a client that subscribes to clouds at 15 Hz and never reads is closed, and the server lives', async () => {
  const token = server.viewerToken ?? server.token;
  // No other stream client (the earlier tests' have closed), so the count tells ours apart.
  await until('no stream client', async () => (await metric(server, 'youbot_ws_clients')) === 0, { timeoutMs: 60000 });
  const sock = await rawStream(server, token);
  sock.on('error', () => {});
  sock.write(frame(0x1, JSON.stringify({ subscribe: ['state', 'cloud'], cloud_hz: 15 })));
  sock.pause();  // never read again
  try {
    await until('the stalled client counted', async () => (await metric(server, 'youbot_ws_clients')) === 1, { timeoutMs: 60000 });
    await until('the server closes the stalled client', async () => (await metric(server, 'youbot_ws_clients')) === 0,
                { timeoutMs: 180000, intervalMs: 200 });
    await assertAlive(server, 'after the stalled client');
    const { ws } = await openStream(server, token);
    await closeWs(ws);
  } finally {
    sock.destroy();
  }
});

test('nesting: 30,000 nested arrays get invalid_json (not echoed); 32 levels are accepted; HTTP bodies deeper than 32 are 400', async () => {
  const token = server.viewerToken ?? server.token;
  const nest = (n) => '['.repeat(n) + ']'.repeat(n);
  const { ws } = await openStream(server, token);
  try {
    const deep = await ask(ws, `{"id":${nest(30000)}}`);
    assert.equal(deep.m.type, 'error', deep.raw.slice(0, 200));
    assert.equal(deep.m.error.code, 'invalid_json');
    assert.ok(!deep.raw.includes('[[[['), `the reply echoes the nesting (${deep.raw.length} bytes)`);
    const fine = await ask(ws, `{"id":${nest(31)},"subscribe":["state"]}`);  // the object + 31 arrays = 32 levels
    assert.equal(fine.m.type, 'subscribed', fine.raw.slice(0, 200));
    const over = await ask(ws, `{"id":${nest(32)},"subscribe":["state"]}`);  // 33 levels
    assert.equal(over.m.type, 'error', over.raw.slice(0, 200));
    assert.equal(over.m.error.code, 'invalid_json');
  } finally {
    await closeWs(ws);
  }
  const post = (body) => call(server, 'POST', '/api/v1/kinematics/fk', { raw: body, headers: { 'content-type': 'application/json' } });
  for (const n of [32, 30000]) {
    const r = await post(`{"joints":${nest(n)}}`);
    assert.equal(r.status, 400, `${n + 1} levels: ${r.status} ${r.text.slice(0, 200)}`);
    assert.equal(r.json?.error?.code, 'invalid_json');
  }
  const ok = await post(`{"joints":${nest(31)}}`);
  assert.equal(ok.status, 422, `32 levels are parsed (and refused as joints): ${ok.text.slice(0, 200)}`);
  assert.equal(ok.json.error.code, 'invalid_request');
  await assertAlive(server, 'after the nesting');
});
