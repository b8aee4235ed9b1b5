// Where the API suite runs against: an external server (YOUBOT_URL + YOUBOT_TOKEN, e.g. the
// docker compose service) or, by default, a youbot-server started here on an ephemeral loopback
// port with the simulated robot (YOUBOT_SERVER_BIN, default build/bin/youbot-server).
import { spawn } from 'node:child_process';
import { mkdtempSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join, dirname } from 'node:path';
import { fileURLToPath } from 'node:url';
import { createInterface } from 'node:readline';

const root = join(dirname(fileURLToPath(import.meta.url)), '..', '..');

export async function startServer(extraArgs = []) {
  if (process.env.YOUBOT_URL) {
    return { url: process.env.YOUBOT_URL.replace(/\/$/, ''), token: process.env.YOUBOT_TOKEN,
             viewerToken: process.env.YOUBOT_VIEWER_TOKEN, external: true, stop: async () => {} };
  }
  const bin = process.env.YOUBOT_SERVER_BIN || join(root, 'build', 'bin', 'youbot-server');
  const dataDir = mkdtempSync(join(tmpdir(), 'youbot-api-'));
  const viewerToken = 'viewer-token-for-tests';
  const child = spawn(bin, ['--port', '0', '--data-dir', dataDir, '--speed', '0',
                            '--viewer-token', viewerToken, ...extraArgs],
                      { stdio: ['ignore', 'pipe', process.env.YOUBOT_SERVER_LOG ? 'inherit' : 'ignore'] });
  const lines = createInterface({ input: child.stdout });
  const first = await new Promise((resolve, reject) => {
    const timer = setTimeout(() => reject(new Error('server did not start within 60 s')), 60000);
    child.once('exit', (code) => reject(new Error(`server exited with ${code}`)));
    lines.once('line', (line) => { clearTimeout(timer); resolve(line); });
  });
  const m = /^listening on (http:\/\/[^/]+)\/\?token=(\S+)$/.exec(first);
  if (!m) throw new Error(`unexpected start line: ${first}`);
  return {
    url: m[1], token: m[2], viewerToken, external: false, child, dataDir,
    stop: async () => {
      if (child.exitCode === null) {
        const exited = new Promise((r) => child.once('exit', r));
        child.kill('SIGTERM');
        await exited;
      }
      rmSync(dataDir, { recursive: true, force: true });
    },
  };
}

export async function call(server, method, path, { body, token = server.token, raw, headers = {} } = {}) {
  const h = { ...headers };
  if (token) h.authorization = `Bearer ${token}`;
  let payload;
  if (raw !== undefined) payload = raw;
  else if (body !== undefined) { payload = JSON.stringify(body); h['content-type'] = 'application/json'; }
  const res = await fetch(server.url + path, { method, headers: h, body: payload });
  const text = await res.text();
  let json;
  try { json = JSON.parse(text); } catch { json = undefined; }
  return { status: res.status, headers: res.headers, text, json };
}
