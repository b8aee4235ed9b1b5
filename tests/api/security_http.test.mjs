// Security regressions of the HTTP layer, over raw sockets where fetch would normalise the request:
// static files only from the web dir (finding 1), HEAD, the Origin and Host rules on static files
// and the API (DNS rebinding), request framing (Transfer-Encoding) and the Authorization scheme,
// and the database's file mode (finding 9).
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { mkdtempSync, writeFileSync, symlinkSync, rmSync, statSync, existsSync } from 'node:fs';
import { execFileSync } from 'node:child_process';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { startServer, call, rawHttp, hostHeader, ownServerSkip, until, exitNote } from './harness.mjs';

let server;
before(async () => { server = await startServer(); });
after(async () => {
  if (server) {
    await call(server, 'DELETE', '/api/v1/robot/estop').catch(() => {});
    await call(server, 'POST', '/api/v1/tasks/resume').catch(() => {});
  }
  await server?.stop();
});

/// One raw request: METHOD PATH, the server's Host unless headers.Host is given, then the headers.
function request(s, method, path, headers = {}, body = '') {
  const h = { Host: hostHeader(s), ...headers };
  return `${method} ${path} HTTP/1.1\r\n${Object.entries(h).map(([k, v]) => `${k}: ${v}\r\n`).join('')}\r\n${body}`;
}

function assertError(r, status, code, what) {
  assert.equal(r.status, status, `${what}: ${r.status} ${r.text?.slice(0, 200)}`);
  assert.equal(r.json?.error?.code, code, `${what}: ${r.text?.slice(0, 200)}`);
  assert.equal(typeof r.json.error.message, 'string', what);
  assert.equal(typeof r.json.error.details, 'object', what);
}

async function get(s, path, headers = {}) {
  const r = await rawHttp(s, request(s, 'GET', path, headers), { timeoutMs: 30000 });
  assert.equal(r.responses.length, 1, `GET ${path}: ${r.bytes} bytes`);
  return r.responses[0];
}

test('static paths outside the web dir are 404 not_found, without a token', async () => {
  const paths = ['//etc/passwd', '//proc/self/cmdline', '//proc/self/environ', '/%2F%2Fetc/passwd',
                 '/..%2f..%2fetc/passwd', '/vendor/../../README.md', '//proc/self/cwd/youbot-data/token'];
  // The token file of this server's data dir, through the server's own view of the file system.
  if (server.dataDir) paths.push(`//proc/self/root${server.dataDir}/token`);
  for (const path of paths) {
    const r = await get(server, path);
    assertError(r, 404, 'not_found', `GET ${path}`);
    assert.doesNotMatch(r.text, /root:x:0:0/, path);
    if (server.token) assert.ok(!r.text.includes(server.token), `${path} leaks the token`);
  }
});

test('two GET //dev/zero at once leave health and the e-stop answering', async (t) => {
  // Its own server where there is a binary, with the heap capped: a server that reads the
  // device would otherwise eat the machine's memory before it fails.
  const s = ownServerSkip() ? server : await startServer({ own: true, wrapper: ['prlimit', '--data=4294967296', '--'] });
  try {
    const zeros = [rawHttp(s, request(s, 'GET', '//dev/zero'), { timeoutMs: 60000 }),
                   rawHttp(s, request(s, 'GET', '//dev/zero'), { timeoutMs: 60000 })];
    zeros.forEach((p) => p.catch(() => {}));
    const health = await call(s, 'GET', '/api/v1/health', { token: null, timeoutMs: 60000 })
      .catch(async (e) => ({ status: `no answer (${e.cause?.code ?? e.message}); ${await exitNote(s)}` }));
    assert.equal(health.status, 200, 'health while two clients ask for /dev/zero');
    const stop = await call(s, 'POST', '/api/v1/robot/estop', { timeoutMs: 60000 });
    assert.equal(stop.status, 200, stop.text);
    assert.equal((await call(s, 'GET', '/api/v1/robot', { timeoutMs: 60000 })).json.estop, true);
    for (const z of await Promise.all(zeros)) assertError(z.responses[0] ?? {}, 404, 'not_found', 'GET //dev/zero');
    assert.equal(s.exitStatus?.() ?? null, null, 'the server still runs');
  } finally {
    await call(s, 'DELETE', '/api/v1/robot/estop').catch(() => {});
    await call(s, 'POST', '/api/v1/tasks/resume').catch(() => {});
    if (s !== server) await s.stop();
  }
});

test('--web-dir: regular files are served; symlinks, a symlinked dir, a FIFO and big files are not', { skip: ownServerSkip() }, async () => {
  const dir = mkdtempSync(join(tmpdir(), 'youbot-web-dir-'));
  let s;
  try {
    writeFileSync(join(dir, 'ok.txt'), 'a regular file\n');
    writeFileSync(join(dir, 'big.bin'), Buffer.alloc(9 << 20, 1));  // 9 MiB: over the 8 MiB cap
    symlinkSync('/etc/passwd', join(dir, 'leak.txt'));
    symlinkSync('/etc', join(dir, 'etc'));
    symlinkSync('/dev/zero', join(dir, 'zero'));
    execFileSync('mkfifo', [join(dir, 'pipe')]);
    s = await startServer({ own: true, args: ['--web-dir', dir] });  // starts despite the FIFO
    const ok = await get(s, '/ok.txt');
    assert.equal(ok.status, 200);
    assert.equal(ok.text, 'a regular file\n');
    for (const path of ['/leak.txt', '/etc/passwd', '/etc/hostname', '/zero', '/pipe', '/big.bin', '/missing.txt']) {
      const r = await get(s, path);
      assertError(r, 404, 'not_found', `GET ${path}`);
      assert.doesNotMatch(r.text, /root:x:0:0/, path);
    }
    assert.equal((await call(s, 'GET', '/api/v1/health', { token: null })).status, 200);
  } finally {
    await s?.stop();
    rmSync(dir, { recursive: true, force: true });
  }
});

test('HEAD / has the Content-Length of GET / and no body; HEAD then GET pipelined parse', async () => {
  const both = await rawHttp(server, request(server, 'HEAD', '/') + request(server, 'GET', '/'),
                             { methods: ['HEAD', 'GET'], responses: 2, timeoutMs: 30000 });
  const [head, getr] = both.responses;
  assert.equal(head.status, 200);
  assert.equal(getr.status, 200, 'the second response starts right after the HEAD headers');
  assert.match(getr.text, /<html/i);
  assert.equal(Number(head.headers['content-length']), getr.body.length, 'HEAD says the length GET sends');
  assert.equal(Number(getr.headers['content-length']), getr.body.length);
  // Alone, with Connection: close: nothing after the headers.
  const alone = await rawHttp(server, request(server, 'HEAD', '/', { Connection: 'close' }),
                              { methods: ['HEAD'], waitClose: true, timeoutMs: 30000 });
  assert.equal(alone.responses.length, 1);
  assert.equal(alone.rest.length, 0, `body bytes after a HEAD response: ${alone.rest.length}`);
});

test('Origin and Host rules apply to static files as to the API', async () => {
  const port = new URL(server.url).port;
  const auth = server.token ? { Authorization: `Bearer ${server.token}` } : {};
  for (const path of ['/', '/index.html', '/api/v1/robot']) {
    assertError(await get(server, path, { ...auth, Origin: 'http://evil.example' }), 403, 'origin_not_allowed', `${path} from evil`);
    // DNS rebinding: a name that resolves to us, with or without a same-host Origin.
    assertError(await get(server, path, { ...auth, Host: `evil.example:${port}` }), 403, 'host_not_allowed', `${path} Host evil`);
    assertError(await get(server, path, { ...auth, Host: `evil.example:${port}`, Origin: `http://evil.example:${port}` }),
                403, 'host_not_allowed', `${path} Host + Origin evil`);
  }
  assertError(await get(server, '/api/v1/health', { Host: `evil.example:${port}` }), 403, 'host_not_allowed', 'health Host evil');
  // Admitted: IP literals, localhost, a same-host Origin.
  for (const host of [hostHeader(server), `localhost:${port}`, `127.0.0.1:${port}`, `[::1]:${port}`]) {
    assert.equal((await get(server, '/', { Host: host })).status, 200, `Host ${host}`);
    assert.equal((await get(server, '/api/v1/robot', { ...auth, Host: host, Origin: `http://${host}` })).status, 200, `API Host ${host}`);
  }
});

test('--allow-host and the host of an --allow-origin are admitted, other names are not', { skip: ownServerSkip() }, async () => {
  const s = await startServer({ own: true, args: ['--allow-host', 'robot.local', '--allow-origin', 'http://dash.example:8443'] });
  try {
    const auth = { Authorization: `Bearer ${s.token}` };
    for (const host of [`robot.local:${s.port}`, 'robot.local', `dash.example:${s.port}`]) {
      assert.equal((await get(s, '/', { Host: host })).status, 200, `static, Host ${host}`);
      assert.equal((await get(s, '/api/v1/robot', { ...auth, Host: host })).status, 200, `API, Host ${host}`);
    }
    const listed = await get(s, '/api/v1/robot', { ...auth, Host: `robot.local:${s.port}`, Origin: 'http://dash.example:8443' });
    assert.equal(listed.status, 200, 'a listed Origin');
    assertError(await get(s, '/api/v1/robot', { ...auth, Host: `robot.local:${s.port}`, Origin: 'http://evil.example' }),
                403, 'origin_not_allowed', 'an unlisted Origin');
    for (const host of [`evil.example:${s.port}`, `robot.local.evil.example:${s.port}`, `local:${s.port}`]) {
      assertError(await get(s, '/', { Host: host }), 403, 'host_not_allowed', `static, Host ${host}`);
      assertError(await get(s, '/api/v1/robot', { ...auth, Host: host }), 403, 'host_not_allowed', `API, Host ${host}`);
    }
  } finally {
    await s.stop();
  }
});

// A smuggled request in the body: if the server read no body, or read the chunks, the bytes
// after the framing it chose would be answered as a second request.
const smuggled = (s) => `0\r\n\r\nGET /api/v1/health HTTP/1.1\r\nHost: ${hostHeader(s)}\r\n\r\n`;

async function framing(s, headers, body) {
  const r = await rawHttp(s, request(s, 'POST', '/api/v1/kinematics/fk',
    { Authorization: `Bearer ${s.token}`, 'Content-Type': 'application/json', ...headers }, body),
    { waitClose: true, timeoutMs: 30000 });
  assert.ok(r.closed, 'the server closes the connection');
  assert.equal(r.responses.length, 1, `exactly one response, got ${r.responses.map((x) => x.status)}`);
  return r.responses[0];
}

test('Transfer-Encoding: chunked, identity, chunked with Content-Length, gzip: 400 (gzip: or 501) and the connection closed', async () => {
  const listed = await framing(server, { 'Transfer-Encoding': 'chunked, identity' }, smuggled(server));
  assert.equal(listed.status, 400, `chunked, identity: ${listed.text}`);
  assert.equal(typeof listed.json?.error?.code, 'string', listed.text);

  const json = '{"joints":[1,1,-1,1,1]}';
  const body = `${json.length.toString(16)}\r\n${json}\r\n${smuggled(server)}`;
  const both = await framing(server, { 'Transfer-Encoding': 'chunked', 'Content-Length': String(body.length) }, body);
  assert.equal(both.status, 400, `chunked + Content-Length: ${both.text}`);
  assert.equal(typeof both.json?.error?.code, 'string', both.text);

  const gzip = await framing(server, { 'Transfer-Encoding': 'gzip' }, smuggled(server));
  assert.ok(gzip.status === 400 || gzip.status === 501, `gzip: ${gzip.status} ${gzip.text}`);
  assert.equal(typeof gzip.json?.error?.code, 'string', gzip.text);
});

test('Authorization needs the Bearer scheme, in any case', async () => {
  const bare = await call(server, 'GET', '/api/v1/robot', { token: null, headers: { authorization: server.token } });
  assertError(bare, 401, 'unauthorized', 'Authorization: <token>');
  for (const scheme of ['bearer', 'BEARER', 'Bearer']) {
    const r = await call(server, 'GET', '/api/v1/robot', { token: null, headers: { authorization: `${scheme} ${server.token}` } });
    assert.equal(r.status, 200, `${scheme}: ${r.text.slice(0, 200)}`);
  }
});

test('youbot.db and its -wal/-shm files are mode 0600', { skip: ownServerSkip() }, async () => {
  const umask = process.umask(0o022);  // the usual umask: the server, not the umask, must restrict
  let s;
  try {
    s = await startServer({ own: true });
  } finally {
    process.umask(umask);
  }
  try {
    // Something persisted, so the WAL exists.
    assert.equal((await call(s, 'PUT', '/api/v1/colours/mode-probe', { body: { hue: [10, 20], saturation: [0.2, 1], lightness: [0.2, 0.8] } })).status, 200);
    const db = join(s.dataDir, 'youbot.db');
    await until('youbot.db', () => existsSync(db), { timeoutMs: 30000 });
    for (const f of [db, `${db}-wal`, `${db}-shm`]) {
      if (!existsSync(f)) continue;
      const mode = statSync(f).mode & 0o777;
      assert.equal(mode.toString(8), '600', `${f} is ${mode.toString(8)}`);
    }
  } finally {
    await s.stop();
  }
});
