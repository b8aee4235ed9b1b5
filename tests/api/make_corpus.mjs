// Generates tests/api/malformed_corpus.json: requests every endpoint must answer with 4xx and
// the error shape. Run `node tests/api/make_corpus.mjs` after changing it; the JSON is committed.
import { writeFileSync } from 'node:fs';
import { join, dirname } from 'node:path';
import { fileURLToPath } from 'node:url';

const here = dirname(fileURLToPath(import.meta.url));
// [method, path, a valid body, keys that are optional (leaving one out is valid), optional
// object keys whose members all have defaults (so {} is valid), array keys that may be empty]
const targets = [
  ['POST', '/api/v1/kinematics/fk', { joints: [1, 1, -1, 1, 1], base: { x: 0, y: 0, yaw: 0 } }, ['base'], ['base']],
  ['POST', '/api/v1/kinematics/ik', { pose: { position: [1, 0, 0.1], rpy: [0, 3.14, 0] }, redundancy: { rho2: 0.2 } }, ['redundancy'], ['redundancy']],
  ['POST', '/api/v1/robot/base/velocity', { vx: 0.1, vy: 0, wz: 0 }, ['vx', 'vy', 'wz'], []],
  ['PUT', '/api/v1/robot/arm', { joints: [2.9, 1.1, -2.5, 1.7, 2.9] }, [], []],
  ['PUT', '/api/v1/robot/gripper', { opening: 0.03 }, [], []],
  ['PUT', '/api/v1/colours/corpus', { hue: [90, 150], saturation: [0.3, 1], lightness: [0.1, 0.9] }, [], []],
  ['POST', '/api/v1/colours/corpus/sample', { u: 10, v: 10, radius: 2 }, ['radius'], []],
  ['POST', '/api/v1/tasks', { object_colour: 'green', release_colour: 'blue' }, [], []],
  ['PUT', '/api/v1/sim/scene', { objects: [{ id: 'c', shape: 'box', size: [0.03, 0.03, 0.03], position: [1, 0, 0.015] }] }, ['objects'], [], ['objects']],
  ['PUT', '/api/v1/sim/objects/cube/pose', { pose: { position: [1, 0, 0.02], rpy: [0, 0, 0] } }, [], []],
];

const cases = [];
const add = (method, path, body, why, encoding = 'utf8') => cases.push({ method, path, body, why, encoding });

for (const [method, path, valid, optional, objects, emptyArrays = []] of targets) {
  const text = JSON.stringify(valid);
  // Syntax: truncations at several points, stray characters, non-JSON.
  for (const cut of [1, 2, 5, Math.floor(text.length / 2), text.length - 1]) add(method, path, text.slice(0, cut), `truncated at ${cut}`);
  add(method, path, text + '}', 'trailing brace');
  add(method, path, text.replace(/:/, '::'), 'double colon');
  add(method, path, "{'a': 1}", 'single quotes');
  add(method, path, 'NaN', 'bare NaN');
  if (/\d/.test(text)) {  // bodies with a number in them
    add(method, path, text.replace(/\d+(\.\d+)?/, 'NaN'), 'NaN literal');
    add(method, path, text.replace(/\d+(\.\d+)?/, 'Infinity'), 'Infinity literal');
    add(method, path, text.replace(/\d+(\.\d+)?/, '1e400'), 'overflowing number');
  }
  add(method, path, '['.repeat(5000) + ']'.repeat(5000), 'deep nesting');
  add(method, path, '{"a":'.repeat(100) + '1' + '}'.repeat(100), 'deep objects');
  add(method, path, Buffer.from([0x7b, 0x22, 0x61, 0x22, 0x3a, 0x22, 0xff, 0xfe, 0x22, 0x7d]).toString('base64'), 'invalid UTF-8', 'base64');
  add(method, path, '', 'empty body');
  add(method, path, 'null', 'null body');
  add(method, path, '[1,2,3]', 'array body');
  add(method, path, '"string"', 'string body');
  add(method, path, '42', 'number body');
  // Schema: wrong types, extra fields, huge strings, missing fields.
  const keys = Object.keys(valid);
  for (const k of keys) {
    for (const bad of ['x', true, null, {}, [], -1e300]) {
      if (JSON.stringify(bad) === '{}' && objects.includes(k)) continue;    // valid: all defaults
      if (JSON.stringify(bad) === '[]' && emptyArrays.includes(k)) continue; // valid: empty list
      add(method, path, JSON.stringify({ ...valid, [k]: bad }), `${k} = ${JSON.stringify(bad)}`);
    }
    if (!optional.includes(k)) {
      const { [k]: _, ...rest } = valid;
      add(method, path, JSON.stringify(rest), `missing ${k}`);
    }
  }
  add(method, path, JSON.stringify({ ...valid, unexpected_field: 1 }), 'extra field');
  // 200 kB string: stored as a placeholder that the test expands (keeps the corpus small).
  add(method, path, JSON.stringify({ ...valid, [keys[0]]: '__HUGE__' }), 'huge string', 'huge');
}
// Domain: unknown colours, out-of-range values.
add('POST', '/api/v1/tasks', JSON.stringify({ object_colour: 'chartreuse', release_colour: 'blue' }), 'unknown object colour');
add('POST', '/api/v1/tasks', JSON.stringify({ object_colour: 'green', release_colour: 'ultraviolet' }), 'unknown release colour');
add('POST', '/api/v1/tasks', JSON.stringify({ object_colour: 'green', release_colour: 'green' }), 'one colour for object and surface');
add('GET', '/api/v1/camera/mask.png?colour=chartreuse', undefined, 'unknown mask colour');
add('GET', '/api/v1/camera/mask.json?hue_lo=-5', undefined, 'hue below 0');
add('GET', '/api/v1/camera/mask.json?sat_hi=nan', undefined, 'NaN query');
add('PUT', '/api/v1/colours/UPPER', JSON.stringify({ hue: [1, 2], saturation: [0, 1], lightness: [0, 1] }), 'bad colour name');
add('PUT', '/api/v1/colours/ok', JSON.stringify({ hue: [1, 2], saturation: [0.9, 0.1], lightness: [0, 1] }), 'saturation lo > hi');
add('POST', '/api/v1/robot/base/velocity', JSON.stringify({ vx: 10 }), 'teleop too fast');
add('POST', '/api/v1/robot/base/velocity', JSON.stringify({ wz: -50 }), 'teleop turning too fast');
add('PUT', '/api/v1/robot/arm', JSON.stringify({ joints: [0, 0, 0, 0, 0] }), 'joints outside limits');
add('PUT', '/api/v1/robot/arm', JSON.stringify({ named: 'dance' }), 'unknown named pose');
add('PUT', '/api/v1/robot/arm', JSON.stringify({ joints: [2.9, 1.1, -2.5, 1.7, 2.9], named: 'home' }), 'two targets');
add('PUT', '/api/v1/robot/arm', JSON.stringify({ pose: { position: [3, 0, 0.1], rpy: [0, 3.14, 0] } }), 'arm pose out of reach');
add('PUT', '/api/v1/robot/gripper', JSON.stringify({ opening: 0.5 }), 'gripper too wide');
add('PUT', '/api/v1/robot/gripper', JSON.stringify({ state: 'ajar' }), 'unknown gripper state');
add('POST', '/api/v1/kinematics/ik', JSON.stringify({ pose: { position: [1, 0, 0.1], rotation: [[2, 0, 0], [0, 1, 0], [0, 0, 1]] } }), 'not a rotation');
add('POST', '/api/v1/kinematics/ik', JSON.stringify({ pose: { position: [1, 0, 0.1], rpy: [0, 3, 0] }, redundancy: { rho3: 0 } }), 'rho3 zero');
add('PUT', '/api/v1/sim/scene', JSON.stringify({ objects: [{ shape: 'box', size: [-1, 1, 1], position: [1, 0, 0] }] }), 'negative size');
add('PUT', '/api/v1/sim/scene', JSON.stringify({ objects: [{ shape: 'box', size: [0.3, 0.3, 0.3], position: [0, 0, 0.15] }] }), 'object inside the robot');
add('GET', '/api/v1/tasks/999999', undefined, 'unknown task');
add('POST', '/api/v1/tasks/999999/cancel', undefined, 'cancel unknown task');
add('GET', '/api/v1/colours/never-defined', undefined, 'unknown colour');
add('DELETE', '/api/v1/colours/never-defined', undefined, 'delete unknown colour');
add('PATCH', '/api/v1/robot', '{}', 'unsupported method');
add('GET', '/api/v1/../../etc/passwd', undefined, 'path traversal');

writeFileSync(join(here, 'malformed_corpus.json'), JSON.stringify(cases, null, 1) + '\n');
console.log(`${cases.length} cases`);
