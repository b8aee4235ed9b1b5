// Browser tests: a youbot-server (YOUBOT_SERVER_BIN, default build/bin/youbot-server) on the
// simulation serving this checkout's web/, and Debian's Chromium driven by playwright-core.
import { spawn, execFileSync } from 'node:child_process';
import { createWriteStream, existsSync, mkdirSync, mkdtempSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join, dirname } from 'node:path';
import { fileURLToPath } from 'node:url';
import { createInterface } from 'node:readline';
import { chromium } from 'playwright-core';

export const root = join(dirname(fileURLToPath(import.meta.url)), '..', '..');
export const artifacts = join(root, 'tests', 'artifacts', 'web');
mkdirSync(artifacts, { recursive: true });

function ensureVendor() {
  if (!existsSync(join(root, 'web', 'vendor', 'three.module.js'))) {
    execFileSync('bash', [join(root, 'scripts', 'web-deps.sh')], { stdio: 'inherit' });
  }
}

/// Starts the server; pass {port, dataDir} to restart on the same ones, `args` for more options.
export async function startServer({ port = 0, dataDir, speed = '0', args = [] } = {}) {
  ensureVendor();
  const bin = process.env.YOUBOT_SERVER_BIN || join(root, 'build', 'bin', 'youbot-server');
  const dir = dataDir || mkdtempSync(join(tmpdir(), 'youbot-web-'));
  const child = spawn(bin, ['--port', String(port), '--data-dir', dir, '--speed', speed,
                            '--web-dir', join(root, 'web'), ...args], { stdio: ['ignore', 'pipe', 'pipe'] });
  const log = createWriteStream(join(artifacts, `server-${Date.now()}.log`));
  child.stderr.pipe(log);
  const lines = createInterface({ input: child.stdout });
  const first = await new Promise((resolve, reject) => {
    const timer = setTimeout(() => reject(new Error('server did not start within 60 s')), 60000);
    child.once('exit', (code) => { clearTimeout(timer); reject(new Error(`server exited with ${code}`)); });
    lines.once('line', (line) => { clearTimeout(timer); resolve(line); });
  });
  lines.on('line', () => {});
  const m = /^listening on (http:\/\/[^/]+)\/\?token=(\S+)$/.exec(first);
  if (!m) throw new Error(`unexpected start line: ${first}`);
  const url = m[1];
  const server = {
    url, token: m[2], dataDir: dir, child, port: Number(new URL(url).port),
    startUrl: `${url}/?token=${m[2]}`,
    async api(method, path, body) {
      const res = await fetch(url + '/api/v1' + path, {
        method, headers: { authorization: `Bearer ${m[2]}`, ...(body ? { 'content-type': 'application/json' } : {}) },
        body: body ? JSON.stringify(body) : undefined });
      const text = await res.text();
      try { return { status: res.status, json: JSON.parse(text) }; } catch { return { status: res.status, text }; }
    },
    /// SIGTERM, SIGKILL after 10 s; keeps the data dir unless remove.
    async stop({ remove = false } = {}) {
      if (child.exitCode === null && child.signalCode === null) {
        const exited = new Promise((r) => child.once('exit', r));
        child.kill('SIGTERM');
        const t = setTimeout(() => child.kill('SIGKILL'), 10000);
        await exited;
        clearTimeout(t);
      }
      if (remove) rmSync(dir, { recursive: true, force: true });
    },
  };
  // Wait until the control loop runs (robot time advancing), so the camera answers.
  const deadline = Date.now() + 60000;
  for (;;) {
    const r = await server.api('GET', '/robot').catch(() => null);
    if (r && r.status === 200 && r.json.time > 0.5 && r.json.mode !== 'starting') break;
    if (Date.now() > deadline) throw new Error('robot did not leave "starting" within 60 s');
    await new Promise((res) => setTimeout(res, 200));
  }
  return server;
}

export async function launchBrowser() {
  return chromium.launch({
    executablePath: process.env.CHROMIUM_BIN || '/usr/lib/chromium/chromium',
    headless: true,
    args: ['--no-sandbox', '--disable-gpu', '--disable-background-networking', '--disable-component-update',
           '--disable-sync', '--no-first-run', '--use-angle=swiftshader', '--enable-unsafe-swiftshader'],
  });
}

/// Records console errors and page errors of a page (WebGL driver performance warnings are warnings).
export function watchConsole(page) {
  const errors = [];
  page.on('console', (m) => { if (m.type() === 'error') errors.push(m.text()); });
  page.on('pageerror', (e) => errors.push('pageerror: ' + e.message));
  page.on('response', (r) => { if (r.status() >= 400) errors.push(`(response ${r.status()} ${r.request().method()} ${r.url()})`); });
  return errors;
}

export const shot = (page, name, opts = {}) => page.screenshot({ path: join(artifacts, name + '.png'), ...opts });

export async function waitFor(fn, { timeout = 30000, interval = 200, what = 'condition' } = {}) {
  const deadline = Date.now() + timeout;
  let last;
  for (;;) {
    last = await fn();
    if (last) return last;
    if (Date.now() > deadline) throw new Error(`timed out waiting for ${what}`);
    await new Promise((r) => setTimeout(r, interval));
  }
}
