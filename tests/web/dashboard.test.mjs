// End-to-end: the dashboard in headless Chromium against a live youbot-server on the simulation.
// Screenshots of each state go to tests/artifacts/web/.
import { describe, it, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { startServer, launchBrowser, watchConsole, shot, waitFor, artifacts } from './harness.mjs';
import { writeFileSync } from 'node:fs';
import { join } from 'node:path';

let server, browser, page, errors;

const robot = async () => (await server.api('GET', '/robot')).json;
const connState = () => page.getAttribute('#conn', 'data-state');
const distance = (a, b) => Math.hypot(a.x - b.x, a.y - b.y);
/// Waits until the base is at rest (speed under 5 mm/s) and stays so for `hold` s of robot time;
/// returns its pose then. Judged on robot time and state, not on wall-clock windows.
async function baseAtRest(what, hold = 0.5) {
  const still = await waitFor(async () => {
    const r = await robot();
    return Math.hypot(r.base.velocity.vx, r.base.velocity.vy) < 0.005 && r;
  }, { what: `${what}: at rest` });
  const later = await waitFor(async () => { const r = await robot(); return r.time >= still.time + hold && r; },
                              { what: `${what}: ${hold} s of robot time` });
  assert.ok(distance(later.base.pose, still.base.pose) < 0.005,
            `${what}: moved ${distance(later.base.pose, still.base.pose)} m while at rest`);
  return later.base.pose;
}

/// Pixels of the 3-D canvas that change when the point cloud is hidden.
function cloudPixels() {
  return page.evaluate(() => {
    const v = window.dashboard.view;
    const grab = () => {
      v.render();
      const c = v.renderer.domElement;
      const o = document.createElement('canvas');
      o.width = c.width; o.height = c.height;
      const g = o.getContext('2d');
      g.drawImage(c, 0, 0);
      return g.getImageData(0, 0, o.width, o.height).data;
    };
    const withCloud = grab();
    v.points.visible = false;
    const without = grab();
    v.points.visible = true;
    let n = 0;
    for (let i = 0; i < withCloud.length; i += 4) {
      const d = Math.abs(withCloud[i] - without[i]) + Math.abs(withCloud[i + 1] - without[i + 1]) +
                Math.abs(withCloud[i + 2] - without[i + 2]);
      if (d > 24) n += 1;
    }
    return { changed: n, total: withCloud.length / 4 };
  });
}

/// Waits until a freshly opened dashboard shows what it loads: the robot time advancing in the
/// top bar (state flowing), the joint readout, the colour lists, the mask statistics of the
/// selected colour, a camera image decoded, the cloud readout, and the 3-D canvas having drawn a
/// frame with a cloud and a robot state in it (#view3d data-drawn-cloud-frames, data-drawn-time).
async function waitLoaded(p, what) {
  const t0 = await waitFor(async () => { const t = await p.textContent('#robot-time'); return /\d/.test(t) && t; },
                           { what: `${what}: robot time shown` });
  await waitFor(async () => (await p.textContent('#robot-time')) !== t0, { what: `${what}: robot time advancing` });
  const shown = () => p.evaluate(() => {
    const $ = (id) => document.getElementById(id);
    const img = $('camera-rgb'), v = $('view3d').dataset;
    return {
      joints: /^joints /.test($('joints').textContent),
      colours: $('task-object').options.length > 0 && $('colour-select').options.length > 0,
      mask: $('mask-pixels').dataset.pixels !== undefined && $('camera-mask').dataset.params !== undefined,
      camera: img.complete && img.naturalWidth > 0,
      cloudInfo: /\d+ points/.test($('cloud-info').textContent),
      drawn: Number(v.drawnCloudFrames) >= 1 && v.drawnTime !== undefined,
    };
  });
  let last;
  await waitFor(async () => { last = await shown(); return Object.values(last).every(Boolean); },
                { what: `${what}: dashboard loaded` }).catch((e) => { throw new Error(`${e.message}: ${JSON.stringify(last)}`); });
}

/// selectOption that retries while the panel is (re)filling its options.
const select = (sel, value) => waitFor(async () => {
  try { await page.selectOption(sel, value, { timeout: 2000 }); return true; } catch { return false; }
}, { what: `${sel} = ${value}` });

async function cancelOpenTasks() {
  for (const t of (await server.api('GET', '/tasks')).json.tasks) {
    if (t.status === 'queued' || t.status === 'running') await server.api('POST', `/tasks/${t.id}/cancel`);
  }
  await waitFor(async () => (await server.api('GET', '/tasks')).json.tasks.every((t) => !['queued', 'running'].includes(t.status)),
                { what: 'no open task' });
}

async function releaseEstopIfLatched() {
  if ((await robot()).estop) await server.api('DELETE', '/robot/estop');
}

describe('dashboard', { timeout: 400000 }, () => {
  before(async () => {
    server = await startServer();
    browser = await launchBrowser();
    page = await browser.newPage({ viewport: { width: 1400, height: 1000 } });
    errors = watchConsole(page);
  });
  after(async () => {
    await browser?.close();
    await server?.stop({ remove: true });
  });

  it('loads with no console error, takes the token out of the address bar and goes online', async () => {
    await page.goto(server.startUrl);
    await waitFor(async () => (await connState()) === 'online', { what: 'stream online' });
    assert.equal(new URL(page.url()).search, '', 'token stripped from the URL');
    assert.equal(await page.evaluate(() => sessionStorage.getItem('youbot.token')), server.token);
    await waitFor(async () => (await page.textContent('#mode')) !== 'mode: –', { what: 'robot state' });
    await waitFor(() => page.evaluate(() => document.getElementById('camera-rgb').naturalWidth > 0), { what: 'camera image' });
    await waitFor(() => page.evaluate(() => document.getElementById('task-object').options.length > 0), { what: 'colours' });
    await waitLoaded(page, 'loaded');
    await shot(page, '01-loaded');
    assert.deepEqual(errors, [], 'no console errors');
  });

  it('renders non-empty point-cloud pixels in the 3-D canvas', async () => {
    await waitFor(() => page.evaluate(() => window.dashboard.view.cloudFrames >= 2), { what: 'cloud frames' });
    const px = await cloudPixels();
    assert.ok(px.changed > 2000, `cloud pixels: ${px.changed} of ${px.total}`);
    assert.match(await page.textContent('#cloud-info'), /\d+ points/);
    await shot(page, '02-cloud', { clip: await page.locator('.view3d').boundingBox() });
  });

  it('calibrates a colour by clicking the camera image, and the mask changes', async () => {
    // The default colour with the most pixels in view, and where it is in the image.
    let red = null;
    for (const c of ['green', 'red', 'orange', 'yellow', 'blue']) {
      const m = (await server.api('GET', `/camera/mask.json?colour=${c}`)).json;
      if (m.centroid && (!red || m.pixels > red.pixels)) red = { ...m, colour: c };
    }
    assert.ok(red, 'a coloured object is in view');
    await select('#colour-select', 'blue');
    await waitFor(async () => (await page.getAttribute('#mask-pixels', 'data-pixels')) !== null, { what: 'mask stats' });
    const before = { px: await page.getAttribute('#mask-pixels', 'data-pixels'), src: await page.getAttribute('#camera-mask', 'data-url'),
                     params: await page.getAttribute('#camera-mask', 'data-params') };
    await page.fill('#colour-name', 'picked');
    await page.evaluate(() => document.getElementById('camera-rgb').scrollIntoView({ block: 'center' }));
    // The live image loads while the panel is in view (as the user sees it before clicking).
    const nat = await waitFor(() => page.evaluate(() => {
      const i = document.getElementById('camera-rgb');
      return i.naturalWidth > 0 && [i.naturalWidth, i.naturalHeight];
    }), { interval: 20, what: 'camera image shown' });
    const box = await page.locator('#camera-rgb').boundingBox();
    const s = Math.min(box.width / nat[0], box.height / nat[1]);
    const x = box.x + (box.width - nat[0] * s) / 2 + (red.centroid.u + 0.5) * s;
    const y = box.y + (box.height - nat[1] * s) / 2 + (red.centroid.v + 0.5) * s;
    // A user clicks again when nothing happens; on a loaded machine one camera frame takes > 1 s.
    // The click shows a preview; Save stores it.
    let shown = false;
    for (let attempt = 0; attempt < 3 && !shown; attempt += 1) {
      await page.mouse.click(x, y);
      shown = await waitFor(() => page.isVisible('#calib-preview'), { timeout: 10000, what: 'fit preview shown' }).catch(() => false);
    }
    assert.ok(shown, 'a preview after clicking the camera image');
    assert.equal((await server.api('GET', '/colours/picked')).status, 404, 'nothing stored before Save');
    await page.click('#calib-save');
    const stored = await waitFor(async () => { const r = await server.api('GET', '/colours/picked'); return r.status === 200 && r.json; },
                                 { timeout: 10000, what: 'colour "picked" stored' }).catch(() => null);
    assert.ok(stored, 'colour "picked" stored after clicking the camera image');
    assert.ok(stored.hue.length === 2, `fitted around the ${red.colour} object: ${JSON.stringify(stored)}`);
    await waitFor(async () => (await page.inputValue('#colour-select')) === 'picked', { what: 'picked selected' });
    await waitFor(async () => {
      const p = await page.getAttribute('#camera-mask', 'data-params');
      return p !== before.params && Number(await page.getAttribute('#mask-pixels', 'data-pixels')) > 20;
    }, { what: 'mask of the fitted filter' });
    assert.notEqual(await page.getAttribute('#camera-mask', 'data-url'), before.src, 'mask image replaced');
    assert.notEqual(await page.getAttribute('#mask-pixels', 'data-pixels'), before.px, 'mask pixel count changed');
    await shot(page, '03-calibrated');
  });

  let taskEnd = null;  // {status, outcome} of the task submitted from the text box
  it('submits a task from the text box and shows its steps advancing to the end', async () => {
    await page.fill('#command', 'pick the green object and put it on the blue one');
    await page.press('#command', 'Enter');
    await waitFor(async () => /Understood/.test(await page.textContent('#command-feedback')), { what: 'command understood' });
    const seen = new Set();
    let shotTaken = false, planShot = false;
    const drawn = { path: 0, goal: 0, candidates: 0, graspObstacles: 0 };
    const ended = (st) => ['succeeded', 'failed', 'cancelled'].includes(st);
    // Waits for the end; when success is not asserted, four steps are enough, then Cancel.
    let status = await waitFor(async () => {
      const step = await page.getAttribute('#task-steps', 'data-step');
      if (step !== null) seen.add(Number(step));
      if (!shotTaken && Number(step) >= 3) { shotTaken = true; await shot(page, '04-task-running'); }
      // What the 3-D view draws of the plan: path and goal (stream `plan`), candidates (result).
      const d = await page.evaluate(() => {
        const v = window.dashboard.view;
        return { path: v.plannedPath.visible ? v.plannedPath.geometry.attributes.position.count : 0,
                 goal: v.baseGoal.children.length, candidates: v.candidates.children.length,
                 graspObstacles: v.graspObstacles.visible ? v.graspObstacles.geometry.attributes.position.count : 0 };
      });
      for (const k of Object.keys(drawn)) drawn[k] = Math.max(drawn[k], d[k]);
      if (!planShot && d.candidates > 0) { planShot = true; await shot(page, '04b-grasp-candidates-and-plan'); }
      const st = await page.getAttribute('#task-status', 'data-status');
      return ended(st) && st;
    }, { timeout: 240000, interval: 100, what: 'task end' });
    await shot(page, '05-task-ended');
    assert.ok(drawn.path >= 2 && drawn.goal >= 1, `planned base path and goal drawn: ${JSON.stringify(drawn)}`);
    assert.ok(drawn.graspObstacles > 0, `obstacle perceptions drawn: ${JSON.stringify(drawn)}`);
    // The task as the API has it, one event per line, for the assertion below (and kept).
    const list = (await server.api('GET', '/tasks')).json;
    const tasks = Array.isArray(list) ? list : (list?.tasks ?? []);
    const last = tasks.length ? (await server.api('GET', `/tasks/${tasks[tasks.length - 1].id}`)).json : null;
    if (last) writeFileSync(join(artifacts, 'task-from-ui.json'), JSON.stringify(last, null, 1));
    const log = last?.events?.map((e) => `  t=${e.time.toFixed(1)} step ${e.step}: ${e.message}`).join('\n') ?? '';
    // The outcome line follows the status: waited for, not read once at the change.
    const outcome = await waitFor(async () => {
      const text = await page.textContent('#task-outcome');
      return /Succeeded|Failed at step \d+|Cancelled/.test(text ?? '') && text;
    }, { what: 'the outcome shown' });
    taskEnd = { status, outcome, candidates: drawn.candidates, log };
    assert.ok(seen.size >= 3, `steps seen: ${[...seen]}`);
    assert.match(taskEnd.outcome, /Succeeded|Failed at step \d+|Cancelled/, 'outcome shown');
    const current = await page.locator('#task-steps li.current, #task-steps li.failed, #task-steps li.done').count();
    assert.ok(current >= 1, 'steps highlighted');
  });

  it('the task submitted from the UI ends in success (fast simulation)', () => {
    assert.ok(taskEnd, 'the task ran');
    assert.equal(taskEnd.status, 'succeeded', `${taskEnd.outcome}\n${taskEnd.log}`);
    assert.match(taskEnd.outcome, /Succeeded in/);
    assert.ok(taskEnd.candidates >= 1, 'grasp candidates drawn while it ran');
  });

  it('e-stop button stops a running task, latches, and is released explicitly', async () => {
    await cancelOpenTasks();
    await releaseEstopIfLatched();
    assert.equal((await server.api('POST', '/sim/reset')).status, 200);  // the cube is on the table now
    await select('#task-object', 'green');
    await select('#task-release', 'blue');
    await page.click('#task-submit');
    const id = await waitFor(async () => {
      const r = (await server.api('GET', '/tasks')).json;
      const t = r.tasks.find((k) => k.status === 'running' && k.step >= 1);
      return t && t.id;
    }, { interval: 50, what: 'task running' });
    await page.click('#estop');
    await waitFor(async () => (await page.getAttribute('#estop', 'aria-pressed')) === 'true', { what: 'latched shown' });
    await waitFor(async () => (await robot()).estop, { what: 'robot e-stop' });
    const task = await waitFor(async () => {
      const t = (await server.api('GET', `/tasks/${id}`)).json;
      return ['cancelled', 'failed'].includes(t.status) && t;
    }, { what: 'task stopped' });
    assert.ok(task.status === 'cancelled' || /estop|e-stop/i.test(JSON.stringify(task.error)), JSON.stringify(task.error));
    const r = await robot();
    assert.equal(r.estop, true);
    await waitFor(async () => (await page.getAttribute('#estop', 'aria-pressed')) === 'true', { what: 'latched shown' });
    assert.equal(await page.isVisible('#estop-banner'), true);
    assert.equal(await page.isVisible('#estop-release'), true);
    await shot(page, '06-estop-latched');
    await page.click('#estop-release');
    await waitFor(async () => !(await robot()).estop, { what: 'released' });
    await waitFor(async () => (await page.getAttribute('#estop', 'aria-pressed')) === 'false', { what: 'released shown' });
    // A release never starts motion: the queue stays paused until the operator presses "Resume tasks".
    assert.equal((await server.api('GET', '/tasks')).json.queue, 'paused');
    // Both together (a state message sent before the release may still arrive and hide them).
    await waitFor(async () => (await page.isVisible('#queue-resume')) && (await page.isVisible('#queue-banner')),
                  { what: 'Resume tasks and the paused-queue banner shown' });
    await shot(page, '06c-queue-paused');
    await page.click('#queue-resume');
    await waitFor(async () => (await server.api('GET', '/tasks')).json.queue === 'running', { what: 'queue resumed' });
    await waitFor(async () => !(await page.isVisible('#queue-resume')), { what: 'Resume tasks hidden' });
  });

  it('drives with a held key (dead-man) and the e-stop stops the motion', async () => {
    await cancelOpenTasks();
    await releaseEstopIfLatched();
    await page.locator('body').click({ position: { x: 5, y: 300 } });
    const x0 = (await robot()).base.pose;
    await page.keyboard.down('w');
    const moving = await waitFor(async () => {
      const p = (await robot()).base.pose;
      return Math.hypot(p.x - x0.x, p.y - x0.y) > 0.05 && p;
    }, { timeout: 15000, what: 'base moving' }).catch(async (e) => {
      throw new Error(`${e.message}: ${JSON.stringify(await page.evaluate(() => ({ focus: document.activeElement?.id || document.activeElement?.tagName, estop: document.body.dataset.estop, conn: document.body.dataset.conn, messages: document.getElementById('messages')?.textContent })))} robot ${JSON.stringify(await robot())} from ${JSON.stringify(x0)}`);
    });
    assert.ok(moving);
    const atClick = errors.length;
    await page.click('#estop');
    const latched = await waitFor(async () => { const r = await robot(); return r.estop && r; }, { what: 'estop' });
    // A drive command already in flight when the stop lands is refused (409 estop): expected.
    for (let i = errors.length - 1; i >= atClick; i -= 1) {
      if (/409/.test(errors[i]) && (/base\/velocity/.test(errors[i]) || /^Failed to load resource/.test(errors[i]))) errors.splice(i, 1);
    }
    // Stopped with the key still held, within a short way of where the stop was clicked.
    const stoppedAt = await baseAtRest('after the e-stop, key held');
    await page.keyboard.up('w');
    assert.ok(distance(stoppedAt, latched.base.pose) < 0.15, `coasted ${distance(stoppedAt, latched.base.pose)} m after the e-stop`);
    await page.click('#estop-release');
    await waitFor(async () => !(await robot()).estop, { what: 'released' });
    // Dead-man: held, the key drives the base (5 cm at least); released, it comes to rest by
    // itself a short way on.
    const held = (await robot()).base.pose;
    await page.keyboard.down('w');
    await waitFor(async () => distance((await robot()).base.pose, held) > 0.05, { timeout: 15000, what: 'the held key drives' });
    await page.keyboard.up('w');
    const releasedAt = (await robot()).base.pose;
    const restedAt = await baseAtRest('after the key is released');
    assert.ok(distance(restedAt, releasedAt) < 0.15, `coasted ${distance(restedAt, releasedAt)} m after the key was released`);
    // The on-screen joystick: hold and drag down = backwards (back along the way it came); letting go stops.
    const pad = page.locator('#joystick');
    await pad.hover();  // scrolled into view and stable (a toast can still be moving the layout)
    const jb = await pad.boundingBox();
    const start = (await robot()).base.pose;
    await page.mouse.move(jb.x + jb.width / 2, jb.y + jb.height / 2);
    await page.mouse.down();
    await waitFor(() => page.evaluate(() => document.getElementById('joystick').classList.contains('active')),
                  { what: 'the joystick held' });
    await page.mouse.move(jb.x + jb.width / 2, jb.y + jb.height - 5, { steps: 4 });
    await waitFor(async () => { const p = (await robot()).base.pose; return Math.hypot(p.x - start.x, p.y - start.y) > 0.03; },
                  { timeout: 15000, what: 'joystick drives' }).catch(async (e) => {
      throw new Error(`${e.message}: ${JSON.stringify(await page.evaluate(() => ({ active: document.getElementById('joystick').className, estop: document.body.dataset.estop, toast: document.querySelector('.toast, #toasts')?.textContent })))} robot ${JSON.stringify((await robot()).base)}`);
    });
    await shot(page, '06b-joystick');
    await page.mouse.up();
    const letGo = (await robot()).base.pose;
    const restAfterPad = await baseAtRest('after the joystick is let go');
    assert.ok(distance(restAfterPad, letGo) < 0.15, `coasted ${distance(restAfterPad, letGo)} m after the joystick was let go`);
  });

  it('reconnects by itself after a server restart (same port and data dir)', async () => {
    const before = errors.length;
    const { port, dataDir } = server;
    await server.stop();
    await waitFor(async () => ['offline', 'reconnecting'].includes(await connState()), { what: 'offline shown' });
    await shot(page, '07-offline');
    server = await startServer({ port, dataDir });
    await waitFor(async () => (await connState()) === 'online', { timeout: 30000, what: 'online again' });
    const t0 = await page.textContent('#robot-time');
    await waitFor(async () => (await page.textContent('#robot-time')) !== t0, { what: 'state flowing again' });
    await waitFor(() => page.evaluate(() => document.getElementById('colour-select').options.length > 0), { what: 'colours' });
    await shot(page, '08-reconnected');
    errors.splice(before);  // refused connections while the server is down are expected
  });

  it('has no console errors over the whole session (except while the server was down)', () => {
    assert.deepEqual(errors, []);
  });

  it('works at phone width (390 x 844)', async () => {
    const ctx = await browser.newContext({ viewport: { width: 390, height: 844 }, isMobile: true, hasTouch: true, deviceScaleFactor: 1 });
    const phone = await ctx.newPage();
    const phoneErrors = watchConsole(phone);
    await phone.goto(server.startUrl);
    await waitFor(async () => (await phone.getAttribute('#conn', 'data-state')) === 'online', { what: 'phone online' });
    await waitLoaded(phone, 'phone');
    // Read once what is measured is the same in two successive animation frames (the layout has
    // settled after the image, the colours and the first drawn frame came in).
    const layout = await waitFor(() => phone.evaluate(async () => {
      const read = () => {
        const r = (sel) => document.querySelector(sel).getBoundingClientRect().toJSON();
        return { scrollWidth: document.documentElement.scrollWidth, estop: r('#estop'), canvas: r('#view3d canvas'),
                 joystick: r('#joystick'), command: r('#command'), camera: r('#camera-rgb') };
      };
      const a = read();
      await new Promise((res) => requestAnimationFrame(() => requestAnimationFrame(res)));
      return JSON.stringify(a) === JSON.stringify(read()) && a;
    }), { what: 'phone layout settled' });
    assert.ok(layout.scrollWidth <= 390, `no horizontal scrolling: ${layout.scrollWidth}`);
    assert.ok(layout.estop.top >= 0 && layout.estop.bottom <= 844 && layout.estop.right <= 390, 'e-stop visible');
    assert.ok(layout.estop.width >= 44 && layout.estop.height >= 44, 'e-stop is a big touch target');
    for (const k of ['canvas', 'joystick', 'command', 'camera']) {
      assert.ok(layout[k].width > 100 && layout[k].right <= 390, `${k} fits: ${JSON.stringify(layout[k])}`);
    }
    await shot(phone, '09-phone');
    await shot(phone, '10-phone-full', { fullPage: true });
    // The e-stop stays on screen while scrolling.
    await phone.evaluate(() => window.scrollTo(0, document.body.scrollHeight));
    const e = await phone.evaluate(() => document.querySelector('#estop').getBoundingClientRect().toJSON());
    assert.ok(e.top >= 0 && e.bottom <= 844, 'e-stop visible after scrolling');
    await shot(phone, '11-phone-scrolled');
    assert.deepEqual(phoneErrors, []);
    await ctx.close();
  });
});
