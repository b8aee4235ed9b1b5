// The dashboard as an operator works with it (issue 18), against a server on the simulation at
// real time (--speed 1: a key held 3 s is 3 s of robot time). Screenshots go to tests/artifacts/web/.
// Every wait is on a state (robot time, DOM attributes, stream messages), never on wall time.
import { describe, it, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { startServer, launchBrowser, watchConsole, shot, waitFor } from './harness.mjs';

const VIEWER = 'viewer-token-issue18';
let server, browser, page, errors;

const robot = async () => (await server.api('GET', '/robot')).json;
const distance = (a, b) => Math.hypot(a.x - b.x, a.y - b.y);

/// Waits until the base is at rest (under 5 mm/s) for `hold` s of robot time; returns the state then.
async function baseAtRest(what, hold = 0.3) {
  const still = await waitFor(async () => {
    const r = await robot();
    return Math.hypot(r.base.velocity.vx, r.base.velocity.vy) < 0.005 && Math.abs(r.base.velocity.wz) < 0.01 && r;
  }, { interval: 50, what: `${what}: at rest` });
  const later = await waitFor(async () => { const r = await robot(); return r.time >= still.time + hold && r; },
                              { interval: 50, what: `${what}: ${hold} s of robot time` });
  assert.ok(distance(later.base.pose, still.base.pose) < 0.005, `${what}: moved while at rest`);
  return later;
}

/// Until the page is online with state flowing (the robot time in the top bar advancing).
async function waitOnline(p, what) {
  await waitFor(async () => (await p.getAttribute('#conn', 'data-state')) === 'online', { what: `${what}: online` });
  const t0 = await waitFor(async () => { const t = await p.textContent('#robot-time'); return /\d/.test(t) && t; },
                           { what: `${what}: robot time shown` });
  await waitFor(async () => (await p.textContent('#robot-time')) !== t0, { what: `${what}: robot time advancing` });
}

/// Holds `key` on the page for `seconds` of robot time; `during` starts half way and runs beside
/// the hold (it never delays the release). @returns the robot states at press and release.
async function holdKey(p, key, seconds, during = async () => {}, onUp = () => {}) {
  const down = await robot();
  await p.keyboard.down(key);
  let running = null;
  const up = await waitFor(async () => {
    const r = await robot();
    if (!running && r.time >= down.time + seconds / 2) running = during();
    return r.time >= down.time + seconds && r;
  }, { interval: 10, timeout: 60000, what: `${key} held ${seconds} s of robot time` });
  await p.keyboard.up(key);
  onUp();
  await running;
  return { down, up };
}

describe('operator dashboard (issue 18)', { timeout: 300000 }, () => {
  before(async () => {
    server = await startServer({ speed: '1', args: ['--viewer-token', VIEWER] });
    browser = await launchBrowser();
    page = await browser.newPage({ viewport: { width: 1400, height: 900 } });
    errors = watchConsole(page);
    await page.goto(server.startUrl);
    await waitOnline(page, 'dashboard');
  });
  after(async () => {
    await browser?.close();
    await server?.stop({ remove: true });
  });

  it('teleop: W held 3 s at 0.2 m/s moves the base ≥ 0.55 m with the CPU throttled 4×, speeds shown', async () => {
    const cdp = await page.context().newCDPSession(page);
    await cdp.send('Emulation.setCPUThrottlingRate', { rate: 4 });
    try {
      await page.fill('#speed', '0.2');
      await page.locator('body').click({ position: { x: 5, y: 300 } });
      await baseAtRest('before driving');
      let shown = null, released = false;
      const { down, up } = await holdKey(page, 'w', 3.0, async () => {
        // Half way: what the page shows — commanded 0.2 m/s and the measured speed close to it.
        // (read until it shows, or the key is up)
        for (;;) {
          const d = await page.evaluate(() => ({ ...document.getElementById('drive-speeds').dataset,
                                                  text: document.getElementById('drive-speeds').textContent }));
          shown = d;
          if ((Number(d.commanded) === 0.2 && Number(d.actual) > 0.15) || released) break;
        }
      }, () => { released = true; });
      await shot(page, 'i18-01-teleop-throttled', { clip: await page.locator('.teleop').boundingBox() });
      const rest = await baseAtRest('after the key is released');
      const moved = distance(rest.base.pose, down.base.pose);
      const atRelease = distance(up.base.pose, down.base.pose);
      console.log(`teleop under 4x CPU throttle: ${moved.toFixed(3)} m in total, ${atRelease.toFixed(3)} m at the release ` +
                  `after ${(up.time - down.time).toFixed(2)} s of robot time; page showed "${shown.text}"`);
      assert.ok(up.time - down.time < 3.3, `held ${up.time - down.time} s`);
      assert.ok(moved >= 0.55, `moved ${moved} m`);
      assert.ok(Number(shown.commanded) === 0.2 && Number(shown.actual) > 0.15, `shown while held: ${JSON.stringify(shown)}`);
      assert.match(shown.text, /commanded 0\.20 m\/s.*actual 0\.\d\d m\/s/);
    } finally {
      await cdp.send('Emulation.setCPUThrottlingRate', { rate: 1 });
      await cdp.detach();
    }
  });

  it('teleop: after an e-stop a held key moves nothing and the page says why', async () => {
    await page.click('#estop');
    await waitFor(async () => (await robot()).estop, { what: 'e-stop latched' });
    await waitFor(async () => (await page.getAttribute('body', 'data-estop')) === 'true', { what: 'latched shown' });
    await page.locator('body').click({ position: { x: 5, y: 300 } });
    const before = await baseAtRest('latched');
    await holdKey(page, 'w', 1.0);
    const after = await baseAtRest('latched, key released');
    assert.ok(distance(after.base.pose, before.base.pose) < 0.005, 'no motion after the e-stop');
    await waitFor(async () => /E-stop latched/.test(await page.textContent('#messages')), { what: 'the page says why' });
    await shot(page, 'i18-02-teleop-estop');
    await page.click('#estop-release');
    await waitFor(async () => !(await robot()).estop, { what: 'released' });
  });

  it('teleop: a viewer token cannot drive (the stream refuses it, the page says so)', async () => {
    const ctx = await browser.newContext({ viewport: { width: 1400, height: 900 } });
    const viewer = await ctx.newPage();
    await viewer.goto(`${server.url}/?token=${VIEWER}`);
    await waitOnline(viewer, 'viewer');
    await viewer.locator('body').click({ position: { x: 5, y: 300 } });
    const before = await baseAtRest('viewer: before');
    await holdKey(viewer, 'w', 1.0);
    const after = await baseAtRest('viewer: after');
    assert.ok(distance(after.base.pose, before.base.pose) < 0.005, 'a viewer moved the robot');
    await waitFor(async () => /read-only/.test(await viewer.textContent('#messages')), { what: 'viewer told it is read-only' });
    await shot(viewer, 'i18-03-teleop-viewer');
    await ctx.close();
  });

  it('has no console errors', () => {
    assert.deepEqual(errors, []);
  });
});
