// Where the API suite runs against: an external server (YOUBOT_URL + YOUBOT_TOKEN, e.g. the
// docker compose service) or, by default, a youbot-server started here on an ephemeral loopback
// port with the simulated robot (YOUBOT_SERVER_BIN, default build/bin/youbot-server).
//
// startServer(extraArgs) keeps that behaviour; startServer({ own: true, ... }) always starts a
// server of its own (tests that restart it, give it a --web-dir or run it under a resource
// limit), even if YOUBOT_URL is set. ownServerSkip() is the reason to skip such a test where no
// binary exists (the docker api-tests container).
import { spawn } from 'node:child_process';
import { existsSync, mkdtempSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join, dirname } from 'node:path';
import { fileURLToPath } from 'node:url';
import { createInterface } from 'node:readline';
import net from 'node:net';

const root = join(dirname(fileURLToPath(import.meta.url)), '..', '..');

export const serverBin = () => process.env.YOUBOT_SERVER_BIN || join(root, 'build', 'bin', 'youbot-server');

/// false when a server of our own can be started here (or must be: no YOUBOT_URL), else the reason
/// to skip (for the test's `skip` option).
export function ownServerSkip() {
  if (!process.env.YOUBOT_URL || existsSync(serverBin())) return false;
  return `needs a server of its own and there is no binary at ${serverBin()} (YOUBOT_URL is set: set YOUBOT_SERVER_BIN too)`;
}

/**
 * startServer(extraArgs = []) or startServer(options):
 *   args        extra command-line arguments
 *   own         start a server here even if YOUBOT_URL is set
 *   dataDir     reuse this data dir (kept by stop(); default a fresh one, removed by stop())
 *   token       fixed operator token (--token); viewerToken (default 'viewer-token-for-tests')
 *   speed       --speed (default '0')
 *   env         extra environment
 *   wrapper     command prefix, e.g. ['prlimit', '--nofile=1024:1024', '--']
 *   stderr      'capture': server.stderr = {lines: first 20,000, total, count(re) over all lines}
 *   countStderr {name: RegExp}: server.stderrCounts[name] = lines matching, over the whole run
 */
export async function startServer(extraArgs = []) {
  const o = Array.isArray(extraArgs) ? { args: extraArgs } : extraArgs;
  if (process.env.YOUBOT_URL && !o.own) {
    return { url: process.env.YOUBOT_URL.replace(/\/$/, ''), token: process.env.YOUBOT_TOKEN,
             viewerToken: process.env.YOUBOT_VIEWER_TOKEN, external: true, stop: async () => {} };
  }
  const bin = serverBin();
  const ownDir = !o.dataDir;
  const dataDir = o.dataDir || mkdtempSync(join(tmpdir(), 'youbot-api-'));
  const viewerToken = o.viewerToken || 'viewer-token-for-tests';
  const args = ['--port', '0', '--data-dir', dataDir, '--speed', String(o.speed ?? '0'),
                '--viewer-token', viewerToken, ...(o.token ? ['--token', o.token] : []), ...(o.args || [])];
  const [cmd, ...argv] = o.wrapper?.length ? [...o.wrapper, bin, ...args] : [bin, ...args];
  const capture = o.stderr === 'capture' || o.countStderr;
  const child = spawn(cmd, argv, {
    env: o.env ? { ...process.env, ...o.env } : process.env,
    stdio: ['ignore', 'pipe', capture ? 'pipe' : process.env.YOUBOT_SERVER_LOG ? 'inherit' : 'ignore'] });
  const exited = new Promise((r) => child.once('exit', (code, signal) => r({ code, signal })));
  const server = { token: undefined, viewerToken, external: false, child, dataDir, exited,
                   stderr: { lines: [], total: 0 }, stderrCounts: {} };
  if (capture) {
    const counts = Object.entries(o.countStderr || {});
    for (const [name] of counts) server.stderrCounts[name] = 0;
    server.stderr.count = (re) => server.stderr.lines.filter((l) => re.test(l)).length;
    server.stderrDone = new Promise((r) => child.stderr.once('close', r));
    createInterface({ input: child.stderr }).on('line', (line) => {
      server.stderr.total += 1;
      if (server.stderr.lines.length < 20000) server.stderr.lines.push(line);
      for (const [name, re] of counts) if (re.test(line)) server.stderrCounts[name] += 1;
      if (process.env.YOUBOT_SERVER_LOG) process.stderr.write(line + '\n');
    });
  }
  const lines = createInterface({ input: child.stdout });
  const first = await new Promise((resolve, reject) => {
    const timer = setTimeout(() => reject(new Error('server did not start within 60 s')), 60000);
    child.once('exit', (code, signal) => { clearTimeout(timer); reject(new Error(`server exited with ${code ?? signal}`)); });
    child.once('error', (e) => { clearTimeout(timer); reject(e); });
    lines.once('line', (line) => { clearTimeout(timer); resolve(line); });
  });
  lines.on('line', () => {});  // keep draining stdout
  const m = /^listening on (http:\/\/[^/]+)\/\?token=(\S+)$/.exec(first);
  if (!m) throw new Error(`unexpected start line: ${first}`);
  Object.assign(server, {
    url: m[1], token: m[2], port: Number(new URL(m[1]).port),
    /// Stops the server (SIGTERM, or signal: 'SIGKILL'); removes the data dir it made unless keepDataDir.
    stop: async ({ signal = 'SIGTERM', keepDataDir = false } = {}) => {
      if (child.exitCode === null && child.signalCode === null) {
        child.kill(signal);
        const t = setTimeout(() => child.kill('SIGKILL'), 30000);
        await exited;
        clearTimeout(t);
      }
      await server.stderrDone;  // every line counted
      if (ownDir && !keepDataDir) rmSync(dataDir, { recursive: true, force: true });
    },
    /// null while it runs; {code, signal} once it has exited (a crash shows as signal SIGSEGV/SIGABRT).
    exitStatus: () => (child.exitCode === null && child.signalCode === null ? null
      : { code: child.exitCode, signal: child.signalCode }),
  });
  return server;
}

/// One REST call through fetch; timeoutMs (optional) only turns a hang into an error.
export async function call(server, method, path, { body, token = server.token, raw, headers = {}, timeoutMs } = {}) {
  const h = { ...headers };
  if (token) h.authorization = `Bearer ${token}`;
  let payload;
  if (raw !== undefined) payload = raw;
  else if (body !== undefined) { payload = JSON.stringify(body); h['content-type'] = 'application/json'; }
  const res = await fetch(server.url + path, { method, headers: h, body: payload,
                                               ...(timeoutMs ? { signal: AbortSignal.timeout(timeoutMs) } : {}) });
  const text = await res.text();
  let json;
  try { json = JSON.parse(text); } catch { json = undefined; }
  return { status: res.status, headers: res.headers, text, json };
}

/// Polls fn() until it returns a truthy value; throws after timeoutMs (failure detection only).
export async function until(what, fn, { timeoutMs = 120000, intervalMs = 50 } = {}) {
  const end = Date.now() + timeoutMs;
  for (;;) {
    const v = await fn();
    if (v) return v;
    if (Date.now() > end) throw new Error(`timed out after ${timeoutMs} ms waiting for ${what}`);
    await new Promise((r) => setTimeout(r, intervalMs));
  }
}

/// Parses as many complete HTTP/1.1 responses as `buf` holds; `methods` are the requests' methods
/// in order (a response to HEAD has no body whatever its Content-Length says).
export function parseResponses(buf, methods = []) {
  const out = [];
  let at = 0;
  for (;;) {
    const end = buf.indexOf('\r\n\r\n', at);
    if (end < 0) break;
    const head = buf.subarray(at, end).toString('latin1').split('\r\n');
    const sm = /^HTTP\/1\.[01] (\d{3})/.exec(head[0]);
    if (!sm) throw new Error(`not an HTTP response at byte ${at}: ${JSON.stringify(head[0].slice(0, 80))}`);
    const headers = {};
    for (const l of head.slice(1)) {
      const i = l.indexOf(':');
      headers[l.slice(0, i).trim().toLowerCase()] = l.slice(i + 1).trim();
    }
    let bodyStart = end + 4, body;
    if (methods[out.length] === 'HEAD' || /^1\d\d$|^204$|^304$/.test(sm[1])) {
      body = Buffer.alloc(0);
    } else if (/chunked/i.test(headers['transfer-encoding'] || '')) {
      const parts = [];
      let p = bodyStart, last = -1;
      for (;;) {
        const le = buf.indexOf('\r\n', p);
        if (le < 0) break;
        const size = parseInt(buf.subarray(p, le).toString('latin1'), 16);
        if (size === 0) {
          const te = buf.subarray(le, le + 4).toString('latin1') === '\r\n\r\n' ? le : buf.indexOf('\r\n\r\n', le);
          if (te >= 0) last = te + 4;
          break;
        }
        if (buf.length < le + 2 + size + 2) break;
        parts.push(buf.subarray(le + 2, le + 2 + size));
        p = le + 2 + size + 2;
      }
      if (last < 0) break;
      body = Buffer.concat(parts);
      at = last;
      out.push({ status: Number(sm[1]), headers, body, text: body.toString('utf8') });
      continue;
    } else if (headers['content-length'] !== undefined) {
      const n = Number(headers['content-length']);
      if (buf.length < bodyStart + n) break;
      body = buf.subarray(bodyStart, bodyStart + n);
    } else {
      break;  // body until close: not used by this server
    }
    at = bodyStart + body.length;
    let json;
    try { json = JSON.parse(body.toString('utf8')); } catch { json = undefined; }
    out.push({ status: Number(sm[1]), headers, body, text: body.toString('utf8'), json });
  }
  return { responses: out, rest: buf.subarray(at) };
}

/**
 * Sends `data` (string or Buffer) on a raw TCP socket to the server and collects the responses
 * until `responses` of them have arrived and then (with waitClose) the server closes, or the
 * server closes. Resolves {responses, rest, closed, bytes}; timeoutMs only detects a hang.
 */
export function rawHttp(server, data, { methods = [], responses: want = 1, waitClose = false, timeoutMs = 60000 } = {}) {
  const { hostname, port } = new URL(server.url);
  return new Promise((resolve, reject) => {
    const sock = net.connect({ host: hostname, port: Number(port) });
    let buf = Buffer.alloc(0), closed = false, settled = false;
    const finish = (err) => {
      if (settled) return;
      settled = true;
      clearTimeout(timer);
      sock.destroy();
      if (err) return reject(err);
      try { resolve({ ...parseResponses(buf, methods), closed, bytes: buf.length, raw: buf }); } catch (e) { reject(e); }
    };
    const timer = setTimeout(() => {
      let parsed = '';
      try { parsed = ` (${parseResponses(buf, methods).responses.length} responses so far)`; } catch {}
      finish(new Error(`raw request: no ${waitClose ? 'close' : `${want} responses`} within ${timeoutMs} ms; got ${buf.length} bytes${parsed}: ${JSON.stringify(buf.subarray(0, 300).toString('latin1'))}`));
    }, timeoutMs);
    sock.on('data', (d) => {
      buf = Buffer.concat([buf, d]);
      if (!waitClose) {
        try { if (parseResponses(buf, methods).responses.length >= want) finish(); } catch (e) { finish(e); }
      }
    });
    sock.on('end', () => { closed = true; finish(); });
    sock.on('close', () => { closed = true; finish(); });
    sock.on('error', (e) => { if (e.code === 'ECONNRESET') { closed = true; finish(); } else finish(e); });
    sock.write(data);
  });
}

/// The Host header value of the server (what a client on loopback sends).
export const hostHeader = (server) => new URL(server.url).host;

/// For failure messages: how the server ended (waits up to 5 s for a crash to show), or that it runs.
export async function exitNote(s) {
  if (!s.exited) return 'external server';
  const st = await Promise.race([s.exited, new Promise((r) => setTimeout(() => r(null), 5000))]);
  return st ? `the server exited (${st.signal ?? `code ${st.code}`})` : 'the server still runs';
}
