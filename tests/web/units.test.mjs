// Pure modules of the dashboard in Node: text command parser and colour filters; and, against a
// live youbot-server on the simulation (YOUBOT_SERVER_BIN), the dashboard's YBC1 decoder on the
// server's own stream frames and its drawn youBot on the server's own states and FK.
import { test, describe, before, after } from 'node:test';
import assert from 'node:assert/strict';
import WebSocket from 'ws';
import { startServer, waitFor } from './harness.mjs';
import { parseCommand } from '../../web/command_parser.js';
import { stepText, failureText } from '../../web/status_text.js';
import { decodeCloud } from '../../web/ws_client.js';
import { rgbToHsl, hslPasses } from '../../web/colour.js';
import { WorldMemory } from '../../web/panels/world_memory.js';

const colours = ['red', 'green', 'blue', 'yellow', 'orange', 'light-blue'];

test('parseCommand understands the usual phrasings', () => {
  const cases = [
    ['pick the green object and put it on the blue one', 'green', 'blue'],
    ['Put the red cube onto the yellow table.', 'red', 'yellow'],
    ['on the blue one, place the green', 'green', 'blue'],
    ['take green to light blue', 'green', 'light-blue'],
    ['Pick up the ORANGE thing and put it in the red box', 'orange', 'red'],
  ];
  for (const [text, object, release] of cases) {
    assert.deepEqual(parseCommand(text, colours), { ok: true, object_colour: object, release_colour: release }, text);
  }
});

test('parseCommand explains what it did not understand', () => {
  for (const [text, re] of [['', /Type or say/], ['hello robot', /No known colour/], ['pick the green one', /only one colour/],
                            ['grab the purple thing', /Known colours: red/], ['green blue', /Did you mean/]]) {
    const r = parseCommand(text, colours);
    assert.equal(r.ok, false, text);
    assert.match(r.message, re, text);
  }
});

test('parseCommand names unknown colours and unsupported relations, and suggests what it can do', () => {
  const purple = parseCommand('pick the purple thing and put it on the blue box', colours);
  assert.equal(purple.ok, false);
  assert.deepEqual(purple.unknown, ['purple']);
  assert.match(purple.message, /"purple"/);
  assert.equal(purple.suggestion, undefined);
  const next = parseCommand('put the red ball next to the yellow can', colours);
  assert.equal(next.ok, false);
  assert.equal(next.relation, 'next to');
  assert.deepEqual([next.suggestion.object_colour, next.suggestion.release_colour], ['red', 'yellow']);
  assert.equal(parseCommand('green blue', colours).suggestion.release_colour, 'blue');
  assert.doesNotMatch(parseCommand('pick the blue one', colours).message, /blue object and put it on the blue/);
});

test('steps and failures read as plain language, never wire names', () => {
  const t = { status: 'failed', step: 2, step_name: 'approach_object', object_colour: 'green', release_colour: 'blue',
              error: { code: 'hardware_fault', message: 'motion of step 0 phase 0 did not complete in time (base at (0.585, 0.562, 1.837))' } };
  assert.equal(stepText(t), 'Driving to the green object');
  const f = failureText(t);
  assert.doesNotMatch(f.what + f.hint, /_|phase|\(0\./);
  for (const step_name of ['start', 'find_object', 'approach_object', 'circle_object', 'grasp_synthesis', 'plan_grasp', 'grasp',
                           'find_release_surface', 'approach_release_surface', 'circle_release_surface', 'placing', 'plan_place', 'place']) {
    assert.doesNotMatch(stepText({ ...t, step_name }), /_/, step_name);
  }
  for (const code of ['object_not_found', 'release_surface_not_found', 'no_grasp', 'grasp_failed', 'no_path', 'unreachable', 'estop']) {
    const x = failureText({ ...t, error: { code, message: 'x' } });
    assert.ok(x.what.length > 10 && x.hint.length > 10 && !/_/.test(x.what + x.hint), code);
  }
});

test('HSL filters match the server convention (hue in degrees, wrapping)', () => {
  const red = { hue: [340, 20], saturation: [0.35, 1], lightness: [0.12, 0.85] };
  assert.ok(hslPasses(red, rgbToHsl(220, 30, 30)));
  assert.ok(!hslPasses(red, rgbToHsl(30, 200, 60)));
  const [h, s, l] = rgbToHsl(0, 0, 255);
  assert.equal(h, 240); assert.equal(s, 1); assert.equal(l, 0.5);
});

/// GET /camera/cloud.pcd parsed: {count, x, y, z: Float32Array, rgb: [r, g, b] per point}.
function parsePcd(bytes) {
  const text = Buffer.from(bytes.buffer, bytes.byteOffset, Math.min(bytes.length, 4096)).toString('latin1');
  const end = text.indexOf('DATA binary\n');
  assert.ok(end > 0, 'PCD header');
  const count = Number(/\nPOINTS (\d+)\n/.exec(text)[1]);
  const view = new DataView(bytes.buffer, bytes.byteOffset + end + 'DATA binary\n'.length);
  assert.equal(view.byteLength, 16 * count, 'PCD size');
  const x = new Float32Array(count), y = new Float32Array(count), z = new Float32Array(count), rgb = new Uint32Array(count);
  for (let i = 0; i < count; i += 1) {
    x[i] = view.getFloat32(16 * i, true); y[i] = view.getFloat32(16 * i + 4, true);
    z[i] = view.getFloat32(16 * i + 8, true); rgb[i] = view.getUint32(16 * i + 12, true);
  }
  return { count, x, y, z, rgb };
}

describe('against a live server', { timeout: 240000 }, () => {
  // Robot time at a tenth of wall time: one camera frame (10 Hz of robot time) lasts about 1 s of
  // wall time, so the stream and GET /camera/cloud.pcd can be caught on the same frame.
  let server, ws;
  const clouds = new Map();  // robot time [s] → the raw binary frame (ArrayBuffer) as received
  const states = [];
  before(async () => {
    server = await startServer({ speed: '0.1' });
    ws = new WebSocket(server.url.replace('http', 'ws') + '/api/v1/stream?token=' + server.token);
    ws.binaryType = 'arraybuffer';
    ws.on('open', () => ws.send(JSON.stringify({ subscribe: ['state', 'cloud'], cloud_hz: 5 })));
    ws.on('message', (data, binary) => {
      if (!binary) {
        const m = JSON.parse(data.toString());
        if (m.type === 'state') states.push(m);
        return;
      }
      const c = decodeCloud(data);
      if (c && !clouds.has(c.time)) clouds.set(c.time, data);
      if (clouds.size > 20) clouds.delete(clouds.keys().next().value);
    });
  });
  after(async () => {
    ws?.close();
    await server?.stop({ remove: true });
  });

  test('decodeCloud reads the server\'s stream frames as the points of GET /camera/cloud.pcd', async (t) => {
    // A camera frame read over REST (its time from /camera/info before and after the cloud: the
    // same time, so the cloud is of that frame) that the stream also sent.
    const pcds = new Map();
    const [time, raw, pcd] = await waitFor(async () => {
      const t0 = (await server.api('GET', '/camera/info')).json.time;
      const res = await fetch(server.url + '/api/v1/camera/cloud.pcd', { headers: { authorization: `Bearer ${server.token}` } });
      assert.equal(res.status, 200);
      const bytes = new Uint8Array(await res.arrayBuffer());
      const t1 = (await server.api('GET', '/camera/info')).json.time;
      if (t0 === t1) pcds.set(t0, bytes);
      for (const [t, b] of pcds) if (clouds.has(t)) return [t, clouds.get(t), parsePcd(b)];
      return false;
    }, { timeout: 120000, interval: 100, what: 'a camera frame both streamed and read as cloud.pcd' });

    const c = decodeCloud(raw);
    assert.equal(c.time, time, 'frame time = the camera frame\'s robot time (/camera/info)');
    assert.ok(c.time <= (await server.api('GET', '/robot')).json.time, 'not later than the robot time');
    assert.equal(c.flags, 0);
    assert.equal(c.scale, Math.fround(0.001), '1 mm steps (the cloud is narrower than ±32 m)');
    assert.equal(raw.byteLength, 36 + 9 * c.count);
    // The stream sends every second pixel in u and v: a quarter of the valid pixels, in the same
    // (row-major) order. Each decoded point p = origin + scale·q is the next matching REST point:
    // within half a step (0.5 mm) plus 10 µm per axis, and of the same colour.
    assert.ok(c.count > 1000, `points in view: ${c.count}`);
    const ratio = c.count / pcd.count;
    assert.ok(ratio > 0.2 && ratio < 0.3, `stream ${c.count} of ${pcd.count} REST points`);
    const tol = c.scale / 2 + 1e-5;
    const lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
    let j = 0, worst = 0;
    for (let i = 0; i < c.count; i += 1) {
      const p = [0, 1, 2].map((k) => c.origin[k] + c.scale * c.positions[3 * i + k]);
      const rgb = (c.colours[3 * i] << 16) | (c.colours[3 * i + 1] << 8) | c.colours[3 * i + 2];
      for (;; j += 1) {
        assert.ok(j < pcd.count, `stream point ${i} (${p.map((v) => v.toFixed(4))}, rgb ${rgb.toString(16)}) ` +
                                 'is not among the REST points after the previous one');
        const e = Math.max(Math.abs(p[0] - pcd.x[j]), Math.abs(p[1] - pcd.y[j]), Math.abs(p[2] - pcd.z[j]));
        if (e <= tol && pcd.rgb[j] === rgb) { worst = Math.max(worst, e); break; }
      }
      for (const [k, v] of [pcd.x[j], pcd.y[j], pcd.z[j]].entries()) { lo[k] = Math.min(lo[k], v); hi[k] = Math.max(hi[k], v); }
      j += 1;
    }
    assert.ok(worst <= tol, `largest error ${worst} m`);
    t.diagnostic(`frame t = ${c.time} s: ${c.count} of ${pcd.count} REST points, largest error ${worst.toExponential(2)} m`);
    // The origin is the middle of the points' bounding box (float32 arithmetic on the server).
    for (let k = 0; k < 3; k += 1) {
      assert.ok(Math.abs(c.origin[k] - (lo[k] + hi[k]) / 2) < 1e-5, `origin[${k}] ${c.origin[k]} vs ${(lo[k] + hi[k]) / 2}`);
    }
    // Not a YBC1 frame, or cut short: null.
    assert.equal(decodeCloud(raw.slice(0, raw.byteLength - 1)), null, 'truncated');
    assert.equal(decodeCloud(raw.slice(0, 35)), null, 'shorter than the header');
    const other = raw.slice(0);
    new Uint8Array(other)[3] = 0x32;  // "YBC2"
    assert.equal(decodeCloud(other), null, 'other magic');
  });

  test('stream frames carry advancing robot time', async () => {
    const seen = await waitFor(() => clouds.size >= 2 && [...clouds.keys()], { timeout: 60000, what: 'two cloud frames' });
    for (let i = 1; i < seen.length; i += 1) assert.ok(seen[i] > seen[i - 1], `in order: ${seen}`);
  });

  test('the drawn youBot puts its tcp where the server does (streamed state, FK endpoint)', async () => {
    const { YouBotModel } = await import('../../web/robot_model.js');
    const m = new YouBotModel();
    const near = (a, b, what) => {
      const e = Math.hypot(a.x - b[0], a.y - b[1], a.z - b[2]);
      assert.ok(e < 1e-5, `${what}: model (${a.x}, ${a.y}, ${a.z}) vs server (${b}) [m]`);
    };
    // A state from the stream: its joints and base pose drawn; its tcp is the server's FK of them.
    const s = await waitFor(() => states.length > 0 && states[states.length - 1], { timeout: 60000, what: 'a state message' });
    m.setBasePose(s.base.pose);
    m.setJoints(s.arm.joints);
    near(m.tcpWorld(), s.arm.tcp.position, `streamed state at t = ${s.time}`);
    // POST /kinematics/fk: at rest, folded-out zero, the candle, and joint vectors drawn (seed 42)
    // within the limits GET /robot gives, on a moved and turned base.
    const { joint_min: qmin, joint_max: qmax } = (await server.api('GET', '/robot')).json.limits;
    let seed = 42;
    const rand = () => ((seed = (seed * 16807) % 2147483647) / 2147483647);  // Park–Miller
    const cases = [{ joints: [0, 0, 0, 0, 0] }, { joints: [2.96706, 1.13446, -2.54818, 1.78896, 2.92343] }];
    for (let i = 0; i < 10; i += 1) {
      cases.push({ joints: qmin.map((lo, k) => lo + rand() * (qmax[k] - lo)),
                   base: { x: 4 * rand() - 2, y: 4 * rand() - 2, yaw: 6 * rand() - 3 } });
    }
    for (const c of cases) {
      const fk = await server.api('POST', '/kinematics/fk', c);
      assert.equal(fk.status, 200, JSON.stringify(fk.json));
      m.setBasePose(c.base ?? { x: 0, y: 0, yaw: 0 });
      m.setJoints(c.joints);
      near(m.tcpWorld(), fk.json.tcp.position, JSON.stringify(c));
    }
  });
});

// A cloud of the given points [[x, y, z, r, g, b]] as ws_client.decodeCloud gives it (1 mm steps).
function cloudOf(points, time) {
  const positions = new Int16Array(3 * points.length), colours = new Uint8Array(3 * points.length);
  points.forEach(([x, y, z, r, g, b], n) => {
    positions.set([Math.round(x * 1000), Math.round(y * 1000), Math.round(z * 1000)], 3 * n);
    colours.set([r, g, b], 3 * n);
  });
  return { count: points.length, time, scale: 0.001, origin: [0, 0, 0], positions, colours };
}
/// A solid block of points (2 cm apart) of one colour, from (x0, y0, z0) to (x1, y1, z1).
function block([x0, y0, z0], [x1, y1, z1], rgb) {
  const out = [];
  for (let x = x0; x <= x1 + 1e-9; x += 0.02) for (let y = y0; y <= y1 + 1e-9; y += 0.02) for (let z = z0; z <= z1 + 1e-9; z += 0.02) out.push([x, y, z, ...rgb]);
  return out;
}
const FILTERS = { green: { hue: [90, 160], saturation: [0.35, 1], lightness: [0.12, 0.85] },
                  blue: { hue: [200, 260], saturation: [0.35, 1], lightness: [0.12, 0.85] } };

test('WorldMemory keeps what was seen off the floor, labels it by colour, and forgets it after its ttl', () => {
  const m = new WorldMemory({ ttl: 120 });
  const cube = block([1, 0, 0.02], [1.04, 0.04, 0.04], [34, 170, 68]);
  const table = block([0.2, 1, 0.02], [0.6, 1.3, 0.12], [34, 68, 204]);
  const floor = block([0, -1, 0], [2, 1, 0], [140, 140, 133]);
  m.add(cloudOf([...cube, ...floor], 0), 0);
  assert.ok(m.size > 0 && m.size < 20, `the cube's voxels only, not the floor's: ${m.size}`);
  // Seen later looking elsewhere: the cube is still remembered, beside the table.
  m.add(cloudOf(table, 30), 30);
  const labels = m.clusters(FILTERS, 30);
  assert.deepEqual(labels.map((c) => c.name).sort(), ['blue', 'green']);
  const green = labels.find((c) => c.name === 'green');
  assert.ok(Math.hypot(green.centroid[0] - 1.02, green.centroid[1] - 0.02) < 0.03, JSON.stringify(green));
  assert.equal(Math.round(green.age), 30);
  // Drawn faded with its age: the cube (30 s old) darker than the table (just seen).
  const { pos, col, count } = m.points(30);
  assert.equal(count, m.size);
  for (let n = 0; n < count; n += 1) {
    if (pos[3 * n] > 0.9) assert.ok(col[3 * n + 1] < 0.9 * 170 / 255, `the cube fades: ${col[3 * n + 1]}`);
    else assert.ok(Math.abs(col[3 * n + 2] - 204 / 255) < 1e-6, `the table as seen: ${col[3 * n + 2]}`);
  }
  // 121 s after the cube was last seen it is gone; the table, seen at 30 s, stays.
  m.add(cloudOf([], 121), 121);
  assert.deepEqual(m.clusters(FILTERS, 121).map((c) => c.name), ['blue']);
  m.add(cloudOf([], 151), 151);
  assert.equal(m.size, 0);
});

test('WorldMemory separates two things of one colour that do not touch, and caps its size, oldest first', () => {
  const m = new WorldMemory({ cap: 40 });
  m.add(cloudOf([...block([1, 0, 0.02], [1.04, 0.04, 0.04], [34, 170, 68]),
                 ...block([1.5, 0, 0.02], [1.54, 0.04, 0.04], [34, 170, 68])], 0), 0);
  assert.equal(m.clusters(FILTERS, 0).filter((c) => c.name === 'green').length, 2);
  m.add(cloudOf(block([0, 2, 0.02], [0.3, 2.3, 0.1], [34, 68, 204]), 5), 5);
  assert.equal(m.size, 40);
  assert.deepEqual(m.clusters(FILTERS, 5).map((c) => c.name), ['blue'], 'the older green voxels went first');
});
