// Pure modules of the dashboard in Node: text command parser, YBC1 decoding, robot model vs the
// reference kinematics.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { parseCommand } from '../../web/command_parser.js';
import { decodeCloud } from '../../web/ws_client.js';
import { rgbToHsl, hslPasses } from '../../web/colour.js';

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

test('decodeCloud reads a YBC1 frame', () => {
  const n = 2;
  const buf = new ArrayBuffer(36 + 9 * n);
  const v = new DataView(buf);
  [0x59, 0x42, 0x43, 0x31].forEach((b, i) => v.setUint8(i, b));
  v.setUint32(4, n, true);
  v.setFloat64(8, 12.5, true);
  v.setFloat32(16, 0.001, true);
  v.setFloat32(20, 1, true); v.setFloat32(24, -2, true); v.setFloat32(28, 0.5, true);
  [100, -200, 300, -1, 0, 1].forEach((q, i) => v.setInt16(36 + 2 * i, q, true));
  [255, 0, 0, 0, 128, 255].forEach((c, i) => v.setUint8(36 + 6 * n + i, c));
  const c = decodeCloud(buf);
  assert.equal(c.count, 2);
  assert.equal(c.time, 12.5);
  assert.ok(Math.abs(c.scale - 0.001) < 1e-9);
  assert.deepEqual(c.origin, [1, -2, 0.5]);
  assert.deepEqual([...c.positions], [100, -200, 300, -1, 0, 1]);
  assert.deepEqual([...c.colours], [255, 0, 0, 0, 128, 255]);
  assert.equal(decodeCloud(new ArrayBuffer(10)), null);
  assert.equal(decodeCloud(buf.slice(0, 40)), null, 'truncated');
});

test('HSL filters match the server convention (hue in degrees, wrapping)', () => {
  const red = { hue: [340, 20], saturation: [0.35, 1], lightness: [0.12, 0.85] };
  assert.ok(hslPasses(red, rgbToHsl(220, 30, 30)));
  assert.ok(!hslPasses(red, rgbToHsl(30, 200, 60)));
  const [h, s, l] = rgbToHsl(0, 0, 255);
  assert.equal(h, 240); assert.equal(s, 1); assert.equal(l, 0.5);
});

test('the drawn youBot puts its tcp where the server FK does (URDF chain)', async () => {
  const { YouBotModel } = await import('../../web/robot_model.js');
  const m = new YouBotModel();
  m.setJoints([0, 0, 0, 0, 0]);
  const p = m.tcpWorld();
  // POST /api/v1/kinematics/fk {"joints":[0,0,0,0,0]} (and GET /robot at rest) give this tcp.
  for (const [a, b] of [[p.x, 0.2108597], [p.y, -0.0077337], [p.z, 0.5048796]]) assert.ok(Math.abs(a - b) < 1e-5, `${a} vs ${b}`);
  m.setJoints([2.96706, 1.13446, -2.54818, 1.78896, 2.92343]);  // candle: straight up
  const c = m.tcpWorld();
  assert.ok(Math.abs(c.y) < 1e-4 && c.z > 0.72 && c.z < 0.73, JSON.stringify(c));
});
