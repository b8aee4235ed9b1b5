// The dashboard as an operator works with it (issue 18), against a server on the simulation at
// real time (--speed 1: a key held 3 s is 3 s of robot time). Screenshots go to tests/artifacts/web/.
// Every wait is on a state (robot time, DOM attributes, stream messages), never on wall time.
import { describe, it, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { startServer, launchBrowser, watchConsole, shot, waitFor, artifacts } from './harness.mjs';
import { join } from 'node:path';
import { decodePng } from './png.mjs';
import { filterParams } from '../../web/api_client.js';

const VIEWER = 'viewer-token-issue18';
let server, browser, page, errors;
const consoleTexts = [];  // every console message of the page (the token must be in none)

const robot = async () => (await server.api('GET', '/robot')).json;
const binary = async (path) => {
  const r = await fetch(server.url + '/api/v1' + path, { headers: { authorization: `Bearer ${server.token}` } });
  assert.equal(r.status, 200, path);
  return decodePng(await r.arrayBuffer());
};
/// The demo's objects: a 3 cm green cube 1 m ahead (about 10 × 11 px in the 320 × 240 camera).
const CUBE = { id: 'cube', shape: 'box', size: [0.03, 0.03, 0.03], position: [1.0, 0, 0.015], rpy: [0, 0, 0.3], colour: '#22aa44', mass: 0.05 };
const calibrationScene = (withCube) => ({
  name: 'calibration', floor: { colour: '#8c8c85' }, robot: { x: 0, y: 0, yaw: 0 },
  lighting: { ambient: 0.35, sun: { direction: [-0.28, -0.19, -0.94], intensity: 0.75 } },
  objects: [
    ...(withCube ? [CUBE] : []),
    { id: 'table', shape: 'box', size: [0.5, 0.4, 0.12], position: [0.4, 1.1, 0.06], colour: '#2244cc', fixed: true },
    { id: 'ball', shape: 'sphere', radius: 0.03, position: [1.4, -0.9, 0.03], colour: '#dd3322', mass: 0.05 },
    { id: 'can', shape: 'cylinder', radius: 0.02, length: 0.08, position: [1.6, 0.7, 0.04], colour: '#ddcc22', mass: 0.05 },
    { id: 'wedge', shape: 'prism', size: [0.06, 0.04, 0.05], position: [2.0, -0.3, 0.025], colour: '#ee7711', mass: 0.03 }],
});
/// Loads a scene and waits until the robot stands at rest where the scene puts it and the camera
/// has a frame taken after that.
async function loadScene(scene) {
  assert.equal((await server.api('PUT', '/sim/scene', scene)).status, 200);
  const settled = await waitFor(async () => {
    const r = await robot();
    return Math.hypot(r.base.pose.x, r.base.pose.y) < 0.01 && Math.hypot(r.base.velocity.vx, r.base.velocity.vy) < 0.002 &&
      r.arm.velocities.every((q) => Math.abs(q) < 0.01) && r;
  }, { interval: 50, what: 'the robot at rest at the start pose' });
  await waitFor(async () => (await server.api('GET', '/camera/info')).json.time > settled.time + 0.1,
                { interval: 50, what: 'a camera frame of the scene' });
}
/// The cube's pixels in the calibration scene, from the depth images with and without it. Leaves the scene with the cube loaded. @returns {cube (0/1 per pixel), n, u, v, W, H}
async function cubePixels() {
  await loadScene(calibrationScene(false));
  const bare = await binary('/camera/depth.png');
  await loadScene(calibrationScene(true));
  const depth = await binary('/camera/depth.png');
  const W = depth.width, H = depth.height, cube = new Uint8Array(W * H);
  let n = 0, su = 0, sv = 0;
  // Each frame draws its own noise. The two frames cancel it only when both are the same frame
  // after their scene's load, which a loaded machine does not promise: two frames of one scene
  // differ by more than 5 mm in a tenth of their pixels (beyond 2 m) and in their dropouts. The
  // cube is 1.0–1.2 m from the camera, where the noise is a few millimetres: a cube pixel reads
  // nearer than 1.4 m and 15 mm nearer than the floor behind it (two frames without the cube:
  // 2 such pixels, against the cube's 97).
  for (let i = 0; i < W * H; i += 1) {
    const d = depth.data[i];
    if (d && d < 1400 && bare.data[i] && bare.data[i] - d > 15) { cube[i] = 1; n += 1; su += i % W; sv += Math.floor(i / W); }
  }
  return { cube, n, u: su / n, v: sv / n, W, H };
}
/// mask.json of a stored filter on the live image.
const maskOf = async (name) => (await server.api('GET', '/camera/mask.json?' +
  new URLSearchParams(filterParams((await server.api('GET', `/colours/${name}`)).json)))).json;
/// Clicks pixel (u, v) of the camera image as shown (object-fit: contain).
async function clickPixel(p, u, v) {
  await p.evaluate(() => document.getElementById('camera-rgb').scrollIntoView({ block: 'center' }));
  const nat = await waitFor(() => p.evaluate(() => {
    const i = document.getElementById('camera-rgb');
    return i.naturalWidth > 0 && [i.naturalWidth, i.naturalHeight];
  }), { interval: 20, what: 'camera image shown' });
  const box = await p.locator('#camera-rgb').boundingBox();
  const s = Math.min(box.width / nat[0], box.height / nat[1]);
  await p.mouse.click(box.x + (box.width - nat[0] * s) / 2 + (u + 0.5) * s, box.y + (box.height - nat[1] * s) / 2 + (v + 0.5) * s);
}
/// Waits for a preview of the fit at the current tolerance; @returns its dataset.
async function previewShown(p, what, differentFrom = null) {
  return waitFor(async () => {
    const d = await p.evaluate(() => {
      const b = document.getElementById('calib-preview');
      return !b.hidden && b.dataset.pixels !== undefined && { ...b.dataset, bad: b.classList.contains('bad'),
        text: document.getElementById('calib-summary').textContent };
    });
    return d && (!differentFrom || d.pixels !== differentFrom.pixels) && d;
  }, { what });
}
const sameFilter = (a, b) => ['hue', 'saturation', 'lightness'].every((k) => a[k].every((x, i) => Math.abs(x - b[k][i]) < 1e-9));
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

describe('operator dashboard (issue 18)', { timeout: 420000 }, () => {
  before(async () => {
    server = await startServer({ speed: '1', args: ['--viewer-token', VIEWER] });
    browser = await launchBrowser();
    page = await browser.newPage({ viewport: { width: 1400, height: 900 } });
    errors = watchConsole(page);
    page.on('console', (m) => consoleTexts.push(m.text()));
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

  it('calibration: a click on a 10 px cube previews a mask of ≥ 80 % of it and < 1 % of the rest; Save, Cancel, Undo', async () => {
    const px = await cubePixels();
    const { cube, n, W, H } = px;
    assert.ok(n > 60 && n < 200, `the cube covers ${n} px`);
    const u = Math.round(px.u), v = Math.round(px.v);
    const judge = async (params) => {
      const mask = await binary('/camera/mask.png?' + new URLSearchParams(JSON.parse(params)));
      let hit = 0, leak = 0;
      for (let i = 0; i < W * H; i += 1) if (mask.data[i]) { if (cube[i]) hit += 1; else leak += 1; }
      return { coverage: hit / n, leakage: leak / (W * H - n) };
    };

    await page.fill('#colour-name', 'cube-green');
    await clickPixel(page, u, v);
    const good = await previewShown(page, 'the preview of the click on the cube');
    assert.equal((await server.api('GET', '/colours/cube-green')).status, 404, 'nothing stored by the click');
    // The mask drawn over the image is the previewed filter's.
    await waitFor(async () => (await page.getAttribute('#camera-mask', 'data-params')) === good.params, { what: 'preview mask shown' });
    const q = await judge(good.params);
    console.log(`calibration: cube ${n} px, preview ${good.pixels} px, coverage ${(100 * q.coverage).toFixed(1)} %, ` +
                `leakage ${(100 * q.leakage).toFixed(3)} % of the rest (tolerance ${await page.inputValue('#calib-tolerance')})`);
    assert.ok(q.coverage >= 0.8, `coverage ${q.coverage}`);
    assert.ok(q.leakage < 0.01, `leakage ${q.leakage}`);
    assert.match(good.text, /\d+ pixels match/);
    await page.locator('.camera').screenshot({ path: join(artifacts, 'i18-04-calibration-preview.png') });
    await page.click('#calib-save');
    const saved = await waitFor(async () => { const r = await server.api('GET', '/colours/cube-green'); return r.status === 200 && r.json; },
                                { what: 'saved' });
    await waitFor(async () => !(await page.isVisible('#calib-preview')), { what: 'preview closed' });

    // A bad fit (a click on the floor, the tolerance up): shown as too much, cancelled: unchanged.
    await page.fill('#calib-tolerance', '45');
    await clickPixel(page, 40, 200);
    const bad = await previewShown(page, 'the preview of a click on the floor', good);
    assert.ok(bad.bad && Number(bad.fraction) > 0.05, `the floor preview is flagged: ${JSON.stringify(bad)}`);
    await page.locator('.camera').screenshot({ path: join(artifacts, 'i18-05-calibration-bad-preview.png') });
    await page.click('#calib-cancel');
    await waitFor(async () => !(await page.isVisible('#calib-preview')), { what: 'preview cancelled' });
    assert.ok(sameFilter((await server.api('GET', '/colours/cube-green')).json, saved), 'cancel left the stored filter');
    // Saved by mistake, then undone: the stored filter is the good one again.
    await clickPixel(page, 40, 200);
    await previewShown(page, 'the floor again', good);
    await page.click('#calib-save');
    await waitFor(async () => !sameFilter((await server.api('GET', '/colours/cube-green')).json, saved), { what: 'bad fit stored' });
    await waitFor(async () => !(await page.isDisabled('#colour-undo')), { what: 'undo offered' });
    await page.click('#colour-undo');
    await waitFor(async () => sameFilter((await server.api('GET', '/colours/cube-green')).json, saved), { what: 'undone' });
    // The page shows the stored filter's mask again (its count within a few pixels of the preview's:
    // the camera is noisy from frame to frame).
    const savedParams = JSON.stringify(filterParams(saved));
    await waitFor(async () => (await page.getAttribute('#camera-mask', 'data-params')) === savedParams &&
                              Math.abs(Number(await page.getAttribute('#mask-pixels', 'data-pixels')) - Number(good.pixels)) <= 10,
                  { what: 'the good mask again' });
    await shot(page, 'i18-06-calibration-undone');
    await page.fill('#calib-tolerance', '20');
  });

  it('queue: after an e-stop release a queued task shows as paused, with "Resume" beside it', async () => {
    await page.click('#estop');
    await waitFor(async () => (await robot()).estop, { what: 'e-stop latched' });
    await page.click('#estop-release');
    await waitFor(async () => !(await robot()).estop, { what: 'released' });
    assert.equal((await server.api('GET', '/tasks')).json.queue, 'paused');
    // A task submitted now waits: the page says so and offers Resume in the task panel.
    await page.selectOption('#task-object', 'green');
    await page.selectOption('#task-release', 'blue');
    await page.click('#task-submit');
    const id = await waitFor(async () => (await server.api('GET', '/tasks')).json.tasks.find((t) => t.status === 'queued')?.id,
                             { what: 'task queued' });
    await waitFor(async () => (await page.getAttribute(`#task-history li[data-id="${id}"]`, 'data-status')) === 'paused',
                  { what: 'the queued task listed as paused' });
    await waitFor(async () => (await page.isVisible('#task-resume')) && /Paused/.test(await page.textContent('#task-outcome')) &&
                              /paused/.test(await page.textContent('#task-status')), { what: 'paused shown with Resume' });
    await shot(page, 'i18-07-queue-paused');
    const t = (await server.api('GET', `/tasks/${id}`)).json;
    assert.equal(t.status, 'queued', 'still waiting while paused');
    await page.click('#task-resume');
    await waitFor(async () => (await server.api('GET', '/tasks')).json.queue === 'running', { what: 'queue resumed' });
    await waitFor(async () => (await server.api('GET', `/tasks/${id}`)).json.status !== 'queued', { what: 'the task started' });
    await waitFor(async () => !(await page.isVisible('#task-resume')), { what: 'Resume hidden' });
    await server.api('POST', `/tasks/${id}/cancel`);
    await waitFor(async () => ['cancelled', 'failed', 'succeeded'].includes((await server.api('GET', `/tasks/${id}`)).json.status),
                  { what: 'the task ended' });
  });

  it('status: the text box names unknown colours and unsupported relations, one click says yes; plain steps and failures, top bar, event log', async () => {
    await page.fill('#command', 'pick the purple thing and put it on the blue box');
    await page.press('#command', 'Enter');
    await waitFor(async () => /"purple"/.test(await page.textContent('#command-feedback')), { what: 'the unknown colour named' });
    assert.equal(await page.isVisible('#command-yes'), false, 'nothing to say yes to');
    await page.fill('#command', 'put the red ball next to the yellow can');
    await page.press('#command', 'Enter');
    await waitFor(async () => /"next to"/.test(await page.textContent('#command-feedback')) && (await page.isVisible('#command-yes')),
                  { what: 'the relation named, a suggestion offered' });
    assert.match(await page.textContent('#command-yes'), /put it on the yellow one/);
    await shot(page, 'i18-08-command-suggestion', { clip: await page.locator('.tasks').boundingBox() });
    const before = (await server.api('GET', '/tasks')).json.tasks.length;
    await page.click('#command-yes');
    const task = await waitFor(async () => {
      const list = (await server.api('GET', '/tasks')).json.tasks;
      return list.length > before && list[list.length - 1];
    }, { what: 'the suggested task submitted' });
    assert.deepEqual([task.object_colour, task.release_colour], ['red', 'yellow']);
    // Running: the top bar says what it does, in words, with the step.
    await waitFor(async () => (await server.api('GET', `/tasks/${task.id}`)).json.status === 'running', { what: 'running' });
    const top = await waitFor(async () => {
      const t = await page.textContent('#topbar-step');
      return (await page.isVisible('#topbar-step')) && /step \d+ of 12/.test(t) && !/_/.test(t) && t;
    }, { what: 'the step in the top bar' });
    assert.match(top, new RegExp(`#${task.id} `));
    await shot(page, 'i18-09-topbar-step', { clip: { x: 0, y: 0, width: 1400, height: 120 } });
    // Stopped by the e-stop: the failure in plain words with what to do, the details apart.
    await page.click('#estop');
    const failed = await waitFor(async () => { const t = (await server.api('GET', `/tasks/${task.id}`)).json; return ['failed', 'cancelled'].includes(t.status) && t; },
                                 { what: 'the task ended by the e-stop' });
    const outcome = await waitFor(async () => { const o = await page.textContent('#task-outcome'); return /emergency stop/i.test(o) && o; },
                                  { what: 'the failure in plain words' });
    assert.match(outcome, /Release the e-stop/);
    assert.ok(!/_/.test(outcome), `no wire names: ${outcome}`);
    const logText = async () => page.textContent('#event-log');
    await waitFor(async () => new RegExp(`Task #${task.id} queued`).test(await logText()) &&
                              new RegExp(`Task #${task.id} ${failed.status}`).test(await logText()) &&
                              /Emergency stop engaged/.test(await logText()), { what: 'the event log' });
    await shot(page, 'i18-10-failure-and-log', { clip: await page.locator('.tasks').boundingBox() });
    await page.click('#estop-release');
    await waitFor(async () => !(await robot()).estop, { what: 'released' });
    await server.api('POST', '/tasks/resume');
    // The log persists across a reload.
    await page.reload();
    await waitOnline(page, 'reloaded');
    assert.match(await logText(), new RegExp(`Task #${task.id} queued`));
  });

  it('bandwidth: an idle dashboard receives ≤ 150 kB/s at the default density; the density selector decimates on the server', async () => {
    const cdp = await page.context().newCDPSession(page);
    await cdp.send('Network.enable');
    const got = { text: 0, clouds: 0, http: 0 };
    let on = false;
    cdp.on('Network.webSocketFrameReceived', (e) => {
      if (!on) return;
      const p = e.response.payloadData;
      if (e.response.opcode === 2) got.clouds += Math.floor(p.length * 3 / 4) - (p.endsWith('==') ? 2 : p.endsWith('=') ? 1 : 0);
      else got.text += Buffer.byteLength(p);
    });
    cdp.on('Network.loadingFinished', (e) => { if (on) got.http += e.encodedDataLength; });
    assert.equal(await page.inputValue('#cloud-rate'), '2');
    assert.equal(await page.inputValue('#cloud-density'), '4');
    // 10 s of robot time (the server runs at real time); the rate is over the wall time it took.
    const t0 = (await robot()).time, w0 = Date.now();
    on = true;
    await waitFor(async () => (await robot()).time >= t0 + 10, { interval: 100, timeout: 60000, what: '10 s of robot time' });
    on = false;
    const seconds = (Date.now() - w0) / 1000;
    const kBps = (got.text + got.clouds + got.http) / seconds / 1000;
    console.log(`idle dashboard: ${kBps.toFixed(1)} kB/s over ${seconds.toFixed(1)} s (clouds ${(got.clouds / seconds / 1000).toFixed(1)}, ` +
                `stream JSON ${(got.text / seconds / 1000).toFixed(1)}, HTTP ${(got.http / seconds / 1000).toFixed(1)} kB/s)`);
    assert.ok(kBps <= 150, `${kBps} kB/s`);
    await cdp.detach();
    // Density: the points per frame follow the selector (the server decimates for this page).
    const points = async () => Number((/^(\d+) points/.exec(await page.textContent('#cloud-info')) || [])[1]);
    const medium = await waitFor(points, { what: 'cloud points shown' });
    await page.selectOption('#cloud-density', '8');
    const low = await waitFor(async () => { const n = await points(); return n < medium / 2 && n; }, { what: 'fewer points at low density' });
    await page.selectOption('#cloud-density', '2');
    const high = await waitFor(async () => { const n = await points(); return n > medium * 2 && n; }, { what: 'more points at high density' });
    console.log(`cloud points per frame: low ${low}, medium ${medium}, high ${high}`);
    await shot(page, 'i18-11-cloud-density-high', { clip: await page.locator('.view3d').boundingBox() });
    await page.selectOption('#cloud-density', '4');
  });

  it('reconnect: a short drop neither dims the page nor loses edits; a long one dims it; the token never reaches the console', async () => {
    await page.selectOption('#colour-select', 'red');
    await page.fill('#slider-hue-1', '30');
    await page.selectOption('#task-object', 'yellow');
    const edits = async () => page.evaluate(() => ({ colour: document.getElementById('colour-select').value,
      hue: document.getElementById('slider-hue-1').value, object: document.getElementById('task-object').value }));
    const before = await edits();
    assert.deepEqual(before, { colour: 'red', hue: '30', object: 'yellow' });
    // Short: the stream drops and comes back by itself; the page's opacity is sampled every frame.
    await page.evaluate(() => {
      window.__minOpacity = 1;
      const grid = document.querySelector('.grid');
      const f = () => { window.__minOpacity = Math.min(window.__minOpacity, Number(getComputedStyle(grid).opacity)); requestAnimationFrame(f); };
      requestAnimationFrame(f);
      window.dashboard.stream.ws.close();
    });
    await waitFor(async () => (await page.getAttribute('#conn', 'data-state')) !== 'online', { interval: 20, what: 'the drop seen' });
    await waitOnline(page, 'after a short drop');
    assert.equal(await page.evaluate(() => window.__minOpacity), 1, 'dimmed for a short drop');
    assert.deepEqual(await edits(), before, 'edits kept over a short drop');
    // Long: the server stops; after 3 s the page dims; it comes back with the edits still there.
    const at = errors.length;
    const { port, dataDir } = server;
    await server.stop();
    await waitFor(async () => (await page.getAttribute('body', 'data-stale')) === 'true', { what: 'dimmed while offline' });
    await shot(page, 'i18-12-offline-dimmed');
    server = await startServer({ port, dataDir, speed: '1', args: ['--viewer-token', VIEWER] });
    await waitOnline(page, 'after the restart');
    await waitFor(async () => (await page.getAttribute('body', 'data-stale')) === 'false', { what: 'not dimmed once online' });
    await waitFor(() => page.evaluate(() => document.getElementById('colour-select').options.length > 0), { what: 'colours again' });
    assert.deepEqual(await edits(), before, 'edits kept over a restart');
    errors.splice(at);  // refused connections while the server was down are expected
    const leaked = consoleTexts.filter((t) => t.includes(server.token));
    assert.deepEqual(leaked, [], 'the token in the console');
    assert.ok(consoleTexts.some((t) => /WebSocket/.test(t)), 'the failed connections were logged (without the token)');
  });

  it('3-D view: follows the robot by default, layers toggle, the plan goes when the task ends or the server restarts, arm links stand out', async () => {
    assert.equal(await page.isChecked('#follow'), true, 'follow is on by default');
    const view = () => page.evaluate(() => {
      const v = window.dashboard.view;
      return { target: [v.controls.target.x, v.controls.target.y], pose: v.lastPose,
               plan: v.plannedPath.visible || v.baseGoal.children.length > 0 || v.search.children.length > 0,
               layers: Object.fromEntries(Object.entries(v.layers).map(([k, g]) => [k, g.visible])) };
    });
    // Driven away, the view's centre goes with the robot.
    await page.locator('body').click({ position: { x: 5, y: 300 } });
    await holdKey(page, 'a', 1.5);
    await baseAtRest('after driving left');
    await waitFor(async () => { const v = await view(); return Math.hypot(v.target[0] - v.pose.x, v.target[1] - v.pose.y) < 0.05; },
                  { what: 'the view centred on the robot' });
    // Layers: unticked, the group is hidden; ticked again, shown.
    await page.uncheck('.legend input[data-layer="cloud"]');
    await waitFor(async () => (await view()).layers.cloud === false, { what: 'cloud hidden' });
    await shot(page, 'i18-15-view-cloud-hidden', { clip: await page.locator('.view3d').boundingBox() });
    await page.check('.legend input[data-layer="cloud"]');
    await waitFor(async () => (await view()).layers.cloud === true, { what: 'cloud shown' });
    // A running task's plan is drawn, and goes when the task is cancelled.
    const planned = async (what) => {
      const r = await server.api('POST', '/tasks', { object_colour: 'green', release_colour: 'blue' });
      assert.equal(r.status, 202, JSON.stringify(r.json));
      await waitFor(async () => (await view()).plan, { timeout: 60000, what: `${what}: a plan drawn` });
      return r.json.id;
    };
    const id = await planned('cancel');
    await shot(page, 'i18-16-view-plan', { clip: await page.locator('.view3d').boundingBox() });
    await server.api('POST', `/tasks/${id}/cancel`);
    await waitFor(async () => !(await view()).plan, { what: 'the plan cleared when the task ended' });
    // … and when the server restarts under it (no end message comes).
    await planned('restart');
    const { port, dataDir } = server;
    const at = errors.length;
    await server.stop();
    server = await startServer({ port, dataDir, speed: '1', args: ['--viewer-token', VIEWER] });
    await waitOnline(page, 'after the restart');
    await waitFor(async () => !(await view()).plan, { what: 'the plan cleared after the restart' });
    errors.splice(at);  // refused connections while the server was down are expected
    // Arm links: every part of the drawn robot stands out from the dark background.
    const dimmest = await page.evaluate(() => {
      let min = 1;
      window.dashboard.view.robot.root.traverse((o) => {
        if (!o.isMesh || !o.material.color) return;
        const c = o.material.color;
        min = Math.min(min, 0.2126 * c.r + 0.7152 * c.g + 0.0722 * c.b);
      });
      return min;
    });
    assert.ok(dimmest >= 0.1, `the dimmest robot part has luminance ${dimmest} (background 0.012)`);
  });

  it('phone (390 × 844): the 3-D view and the joystick on one screen, 44 px targets, a compact e-stop banner', async () => {
    const ctx = await browser.newContext({ viewport: { width: 390, height: 844 }, isMobile: true, hasTouch: true, deviceScaleFactor: 1 });
    const phone = await ctx.newPage();
    const phoneErrors = watchConsole(phone);
    await phone.goto(server.startUrl);
    await waitOnline(phone, 'phone');
    await waitFor(() => phone.evaluate(() => document.getElementById('colour-select').options.length > 0), { what: 'phone: colours' });
    // Measured once the layout is the same in two successive frames.
    const measure = () => waitFor(() => phone.evaluate(async () => {
      const read = () => {
        const r = (sel) => document.querySelector(sel).getBoundingClientRect().toJSON();
        const small = [];
        for (const el of document.querySelectorAll('button, select, input[type=range], input[type=text], label.inline')) {
          const b = el.getBoundingClientRect();
          if (b.width === 0 || el.closest('[hidden]')) continue;  // not shown
          if (b.height < 44 || b.width < 44) small.push(`${el.id || el.tagName.toLowerCase()}${el.className ? '.' + el.className : ''} ${Math.round(b.width)}×${Math.round(b.height)}`);
        }
        return { scrollWidth: document.documentElement.scrollWidth, canvas: r('#view3d canvas'), joystick: r('#joystick'),
                 topbar: r('.topbar'), banner: r('#estop-banner'), placeholderFits: (() => {
                   const i = document.getElementById('command'); const c = document.createElement('canvas').getContext('2d');
                   c.font = getComputedStyle(i).font; return c.measureText(i.placeholder).width <= i.clientWidth - 16; })(), small };
      };
      const a = read();
      await new Promise((res) => requestAnimationFrame(() => requestAnimationFrame(res)));
      return JSON.stringify(a) === JSON.stringify(read()) && a;
    }), { what: 'phone layout settled' });
    const l = await measure();
    assert.ok(l.scrollWidth <= 390, `no sideways scrolling: ${l.scrollWidth}`);
    for (const k of ['canvas', 'joystick']) {
      assert.ok(l[k].top >= 0 && l[k].bottom <= 844 && l[k].height > 100, `${k} on the first screen: ${JSON.stringify(l[k])}`);
    }
    assert.deepEqual(l.small, [], 'touch targets under 44 px');
    assert.ok(l.placeholderFits, 'the text box placeholder fits');
    await shot(phone, 'i18-13-phone');
    // Latched: the banner is one compact line and the joystick is still on the first screen.
    await phone.click('#estop');
    await waitFor(async () => (await robot()).estop, { what: 'phone: e-stop' });
    await waitFor(() => phone.isVisible('#estop-banner'), { what: 'phone: banner shown' });
    const latched = await measure();
    console.log(`phone: top bar ${Math.round(l.topbar.height)} px, latched ${Math.round(latched.topbar.height)} px (banner ${Math.round(latched.banner.height)} px); ` +
                `canvas ${Math.round(l.canvas.top)}–${Math.round(l.canvas.bottom)}, joystick ${Math.round(l.joystick.top)}–${Math.round(l.joystick.bottom)} px`);
    assert.ok(latched.banner.height <= 40, `banner ${latched.banner.height} px`);
    assert.ok(latched.joystick.bottom <= 844, `joystick pushed off screen by the banner: ${JSON.stringify(latched.joystick)}`);
    await shot(phone, 'i18-14-phone-estop');
    await phone.click('#estop-release');
    await waitFor(async () => !(await robot()).estop, { what: 'phone: released' });
    assert.deepEqual(phoneErrors, []);
    await ctx.close();
  });

  it('camera: the arm leaves the whole image to the scene; the image zooms to 4× pixel for pixel and a click there still fits the cube', async () => {
    const { n, u, v } = await cubePixels();
    // The yellow can at the image's top-left (hidden by the folded gripper before): the default
    // yellow filter finds it in the image as the robot starts.
    const can = await maskOf('yellow');
    assert.ok(can.pixels >= 20, `the yellow can in view at the start: ${JSON.stringify(can)}`);
    await page.click('#camera-zoom-in');
    await page.click('#camera-zoom-in');
    await waitFor(async () => (await page.textContent('#camera-zoom-level')) === '4×', { what: 'zoomed to 4×' });
    const sizes = await page.evaluate(() => ({ box: document.getElementById('camera-box').clientWidth,
                                               img: document.getElementById('camera-rgb').getBoundingClientRect().width,
                                               rendering: getComputedStyle(document.getElementById('camera-rgb')).imageRendering }));
    assert.ok(Math.abs(sizes.img - 4 * sizes.box) < 2, `the image 4× the box: ${JSON.stringify(sizes)}`);
    assert.equal(sizes.rendering, 'pixelated');
    // Scrolled so that the cube is in the middle of the box, then clicked where it is shown.
    await page.evaluate(() => document.getElementById('camera-box').scrollIntoView({ block: 'center' }));
    const at = await page.evaluate(([u, v]) => {
      const box = document.getElementById('camera-box'), img = document.getElementById('camera-rgb');
      const s = img.getBoundingClientRect().width / img.naturalWidth;
      box.scrollLeft = (u + 0.5) * s - box.clientWidth / 2;
      box.scrollTop = (v + 0.5) * s - box.clientHeight / 2;
      const r = img.getBoundingClientRect();
      return { x: r.left + (u + 0.5) * s, y: r.top + (v + 0.5) * s, px: s };
    }, [u, v]);
    assert.ok(at.px >= 4, `a camera pixel is ${at.px} screen px`);
    await page.fill('#colour-name', 'zoom-green');
    await page.mouse.click(at.x, at.y);
    const fit = await previewShown(page, 'the preview of the click at 4×');
    assert.ok(!fit.bad && Number(fit.pixels) >= 0.8 * n && Number(fit.fraction) < 0.01,
              `the cube's ${n} px fitted from the zoomed image: ${JSON.stringify(fit)}`);
    await page.locator('.camera').screenshot({ path: join(artifacts, 'i18-17-camera-zoomed-preview.png') });
    await page.click('#calib-cancel');
    await page.click('#camera-zoom-out');
    await page.click('#camera-zoom-out');
    await waitFor(async () => (await page.textContent('#camera-zoom-level')) === '1×', { what: 'back to 1×' });
  });

  it('3-D view: a remembered map labelled by colour, grasp candidates that tell what they are when clicked, thinking time per step', async () => {
    await loadScene(calibrationScene(true));
    const labels = async () => (await page.getAttribute('#view3d', 'data-labels')) ?? '';
    // Seen from the start: the green cube 1 m ahead (labelled "cube-green" once the calibration
    // test above stored that filter, the first name that passes), the yellow can.
    await waitFor(async () => /green/.test(await labels()) && /yellow/.test(await labels()),
                  { what: 'the cube and the can labelled' });
    // Turned away (the cube out of the camera's view), the cube is still on the map.
    await page.locator('body').click({ position: { x: 5, y: 300 } });
    await holdKey(page, 'e', 2.5);
    await baseAtRest('turned away');
    assert.ok((await maskOf('green')).pixels < 5, 'the cube left the camera image');
    await waitFor(async () => /green/.test(await labels()), { what: 'the cube remembered while out of view' });
    await shot(page, 'i18-18-view-remembered-map', { clip: await page.locator('.view3d').boundingBox() });

    // A task: once it has grasp candidates, a click on one shows its score, opening and approach.
    // (The phone test's e-stop release above left the queue paused.)
    if ((await server.api('GET', '/tasks')).json.queue === 'paused') await server.api('POST', '/tasks/resume');
    const r = await server.api('POST', '/tasks', { object_colour: 'green', release_colour: 'blue' });
    assert.equal(r.status, 202, JSON.stringify(r.json));
    const id = r.json.id;
    const task = await waitFor(async () => {
      const t = (await server.api('GET', `/tasks/${id}`)).json;
      assert.ok(['queued', 'running'].includes(t.status), `the task ended early: ${JSON.stringify(t.error)}`);
      return t.step >= 5 && t.result?.grasp_candidates?.length > 0 && t;
    }, { timeout: 240000, interval: 200, what: 'grasp candidates' });
    await waitFor(async () => /green · object/.test(await labels()), { what: 'the object labelled as the task\'s' });
    await page.uncheck('#follow');  // the view stays put while the user clicks
    const target = await waitFor(() => page.evaluate(() => {
      const v = window.dashboard.view;
      if (!v.candidates.children.length) return false;
      v.render();
      const c = v.candidates.children[0];
      const p = v.toClient(c.localToWorld(c.position.clone().set(0, 0, 0)).toArray());
      return p && { x: p[0], y: p[1], n: v.candidates.children.length };
    }), { what: 'candidates drawn' });
    await page.mouse.click(target.x, target.y);
    const info = await waitFor(async () => (await page.isVisible('#grasp-info')) &&
                                 page.evaluate(() => ({ ...document.getElementById('grasp-info').dataset,
                                                        text: document.getElementById('grasp-info').textContent })),
                               { what: 'the grasp info box' });
    const listed = task.result.grasp_candidates;
    const picked = info.index === 'chosen' ? task.result.chosen_grasp : listed[Number(info.index)];
    assert.ok(picked, JSON.stringify(info));
    assert.ok(Math.abs(Number(info.score) - picked.score) < 1e-6 && Math.abs(Number(info.opening) - picked.opening) < 1e-9,
              `the box tells the clicked grasp: ${JSON.stringify(info)} vs ${JSON.stringify(picked)}`);
    assert.match(info.text, /score\s*\d+\.\d/);
    assert.match(info.text, /opening\s*\d+\.\d cm/);
    assert.match(info.text, /(from above|inclined|from the side), -?\d+° below horizontal/);
    await shot(page, 'i18-19-view-grasp-clicked', { clip: await page.locator('.view3d').boundingBox() });
    // Thinking time: step 4 (grasp synthesis) shows how long the robot stood thinking.
    const think = await waitFor(async () => page.evaluate(() => {
      const d = document.querySelector('#task-steps li[data-step="4"] .dur');
      return d && d.dataset.think && { think: Number(d.dataset.think), text: d.textContent };
    }), { what: 'step 4 thinking time shown' });
    const served = (await server.api('GET', `/tasks/${id}`)).json.result.step_think_seconds.grasp_synthesis;
    assert.ok(think.think > 0 && served >= think.think - 0.01, `shown ${JSON.stringify(think)}, served ${served}`);
    assert.match(think.text, /s · \d+\.\d s thinking/);
    await shot(page, 'i18-20-steps-thinking', { clip: await page.locator('.tasks').boundingBox() });
    await server.api('POST', `/tasks/${id}/cancel`);
    await waitFor(async () => ['cancelled', 'failed', 'succeeded'].includes((await server.api('GET', `/tasks/${id}`)).json.status),
                  { what: 'the task ended' });
    await page.check('#follow');
  });

  it('has no console errors', () => {
    assert.deepEqual(errors, []);
  });
});
