// Headless API suite: the routes no other file tested by their effect (issue 22) — the gripper,
// the camera's model, depth, mask and clouds, restoring the default colours, loading a scene and
// moving an object. Each test checks what a user would see change, not only the status.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { inflateSync } from 'node:zlib';
import { startServer, call, until } from './harness.mjs';

let server;
before(async () => { server = await startServer(); });
after(async () => { await server?.stop(); });

async function binary(path) {
  const res = await fetch(server.url + path, { headers: { authorization: `Bearer ${server.token}` } });
  return { status: res.status, type: res.headers.get('content-type'), bytes: Buffer.from(await res.arrayBuffer()) };
}

// A PNG decoded with Node's zlib: greyscale, 8 or 16 bits, the five row filters.
function decodePng(bytes) {
  assert.deepEqual([...bytes.subarray(0, 8)], [137, 80, 78, 71, 13, 10, 26, 10], 'PNG signature');
  let at = 8, header, idat = [];
  while (at < bytes.length) {
    const length = bytes.readUInt32BE(at), type = bytes.toString('latin1', at + 4, at + 8);
    const data = bytes.subarray(at + 8, at + 8 + length);
    if (type === 'IHDR') {
      header = { width: data.readUInt32BE(0), height: data.readUInt32BE(4), depth: data[8], colour: data[9] };
    } else if (type === 'IDAT') idat.push(data);
    at += 12 + length;
  }
  assert.equal(header.colour, 0, 'greyscale');
  const bpp = header.depth / 8, stride = header.width * bpp;
  const raw = inflateSync(Buffer.concat(idat));
  const out = Buffer.alloc(stride * header.height);
  for (let y = 0; y < header.height; y++) {
    const f = raw[y * (stride + 1)], row = raw.subarray(y * (stride + 1) + 1, (y + 1) * (stride + 1));
    for (let x = 0; x < stride; x++) {
      const a = x >= bpp ? out[y * stride + x - bpp] : 0, b = y > 0 ? out[(y - 1) * stride + x] : 0;
      const c = x >= bpp && y > 0 ? out[(y - 1) * stride + x - bpp] : 0;
      const p = a + b - c, pa = Math.abs(p - a), pb = Math.abs(p - b), pc = Math.abs(p - c);
      const pred = [0, a, b, (a + b) >> 1, pa <= pb && pa <= pc ? a : pb <= pc ? b : c][f];
      out[y * stride + x] = (row[x] + pred) & 255;
    }
  }
  const value = (x, y) => (bpp === 2 ? out.readUInt16BE(y * stride + 2 * x) : out[y * stride + x]);
  return { ...header, value };
}

test('PUT /robot/gripper moves the fingers to the opening asked, and open / closed to the range ends', async () => {
  const range = (await call(server, 'GET', '/api/v1/robot')).json.gripper.range;
  const opening = async () => (await call(server, 'GET', '/api/v1/robot')).json.gripper.opening;
  const mid = (range[0] + range[1]) / 2;
  assert.equal((await call(server, 'PUT', '/api/v1/robot/gripper', { body: { opening: mid } })).status, 200);
  await until(`opening ${mid}`, async () => Math.abs(await opening() - mid) < 0.002, { timeoutMs: 60000 });
  assert.equal((await call(server, 'PUT', '/api/v1/robot/gripper', { body: { state: 'open' } })).status, 200);
  await until('open', async () => Math.abs(await opening() - range[1]) < 0.002, { timeoutMs: 60000 });
  const wide = await call(server, 'PUT', '/api/v1/robot/gripper', { body: { opening: range[1] + 0.01 } });
  assert.equal(wide.status, 422, wide.text);
  assert.equal(wide.json.error.details.field, 'opening', wide.text);
  assert.ok(Math.abs(await opening() - range[1]) < 0.002, 'a refused opening moves nothing');
});

test('the camera model matches its images: depth in millimetres where the floor is', async () => {
  const info = await call(server, 'GET', '/api/v1/camera/info');
  assert.equal(info.status, 200, info.text);
  const { width, height, fx, fy, cx, cy } = info.json;
  assert.ok(width > 0 && height > 0 && fx > 0 && fy > 0 && cx > 0 && cx < width && cy > 0 && cy < height, info.text);
  // The optical frame's pose: 0.5 m up on the base, pitched down (its z axis points below the
  // horizon), as docs/youbot-reference.md mounts it.
  assert.ok(info.json.pose.position[2] > 0.3 && info.json.pose.position[2] < 0.7, info.text);
  assert.ok(info.json.pose.rotation[2][2] < -0.2, `optical axis ${info.json.pose.rotation.map((r) => r[2])}`);
  const depth = await binary('/api/v1/camera/depth.png');
  assert.equal(depth.status, 200);
  assert.match(depth.type, /image\/png/);
  const png = decodePng(depth.bytes);
  assert.equal(png.width, width);
  assert.equal(png.height, height);
  assert.equal(png.depth, 16);
  // The bottom row's centre looks at the floor just ahead: along the optical axis, farther than
  // the camera is high and nearer than 3 m.
  const z = png.value(Math.round(cx), height - 1) / 1000;
  const along = info.json.pose.position[2] / -info.json.pose.rotation[2][2];
  assert.ok(z > 0.2 && z < 3 && z < along, `bottom-centre depth ${z} m (optical axis meets the floor at ${along} m)`);
});

test('mask.png shows the pixels mask.json counts, and an unknown colour is 404', async () => {
  const stats = await call(server, 'GET', '/api/v1/camera/mask.json?colour=green');
  assert.equal(stats.status, 200, stats.text);
  const mask = await binary('/api/v1/camera/mask.png?colour=green');
  assert.equal(mask.status, 200);
  const png = decodePng(mask.bytes);
  let on = 0;
  for (let y = 0; y < png.height; y++) for (let x = 0; x < png.width; x++) if (png.value(x, y) === 255) on++;
  assert.ok(on > 0, 'the demo cube is in view');
  // Two frames of a camera at rest: the same pixels within a few.
  assert.ok(Math.abs(on - stats.json.pixels) <= Math.max(5, 0.05 * on), `mask ${on} vs mask.json ${stats.json.pixels}`);
  assert.equal((await binary('/api/v1/camera/mask.png?colour=no-such-colour')).status, 404);
});

test('cloud.pcd and cloud.ply are the same cloud in world metres, on or above the floor', async () => {
  const pcd = await binary('/api/v1/camera/cloud.pcd');
  assert.equal(pcd.status, 200);
  const end = pcd.bytes.indexOf('DATA binary\n');
  assert.ok(end > 0, 'a binary PCD');
  const header = Object.fromEntries(pcd.bytes.toString('latin1', 0, end).trim().split('\n')
    .filter((l) => !l.startsWith('#')).map((l) => { const [k, ...v] = l.split(' '); return [k, v.join(' ')]; }));
  assert.equal(header.FIELDS, 'x y z rgb');
  const n = Number(header.POINTS);
  assert.ok(n > 1000, `${n} points`);
  assert.equal(Number(header.WIDTH) * Number(header.HEIGHT), n);
  const data = pcd.bytes.subarray(end + 'DATA binary\n'.length);
  assert.equal(data.length, 16 * n);
  let below = 0, far = 0;
  for (let i = 0; i < n; i++) {
    const x = data.readFloatLE(16 * i), y = data.readFloatLE(16 * i + 4), zz = data.readFloatLE(16 * i + 8);
    assert.ok(Number.isFinite(x) && Number.isFinite(y) && Number.isFinite(zz));
    if (zz < -0.02) below++;
    if (Math.hypot(x, y) > 8) far++;
  }
  assert.ok(below <= 0.01 * n, `${below} of ${n} points below the floor`);
  assert.ok(far <= 0.01 * n, `${far} of ${n} points beyond 8 m`);
  const ply = await binary('/api/v1/camera/cloud.ply');
  assert.equal(ply.status, 200);
  const head = ply.bytes.toString('latin1', 0, ply.bytes.indexOf('end_header\n'));
  assert.match(head, /^ply\nformat binary_little_endian 1\.0\n/);
  const vertices = Number(/element vertex (\d+)/.exec(head)[1]);
  assert.ok(Math.abs(vertices - n) <= 0.05 * n, `PLY ${vertices} vs PCD ${n} points`);
});

test('POST /colours/defaults restores a changed default filter and keeps the user\'s own', async () => {
  const original = (await call(server, 'GET', '/api/v1/colours/green')).json;
  const changed = { hue: [10, 20], saturation: [0.1, 0.2], lightness: [0.1, 0.2] };
  assert.equal((await call(server, 'PUT', '/api/v1/colours/green', { body: changed })).status, 200);
  assert.equal((await call(server, 'PUT', '/api/v1/colours/teal-route-test', { body: changed })).status, 200);
  assert.deepEqual((await call(server, 'GET', '/api/v1/colours/green')).json.hue, [10, 20]);
  const restored = await call(server, 'POST', '/api/v1/colours/defaults');
  assert.equal(restored.status, 200, restored.text);
  assert.deepEqual((await call(server, 'GET', '/api/v1/colours/green')).json, original);
  assert.deepEqual((await call(server, 'GET', '/api/v1/colours/teal-route-test')).json.hue, [10, 20], 'the user\'s own is kept');
  await call(server, 'DELETE', '/api/v1/colours/teal-route-test');
});

test('PUT /sim/scene loads the scene sent and PUT /sim/objects/{id}/pose moves a free object', async () => {
  const before = (await call(server, 'GET', '/api/v1/sim/scene')).json;
  try {
    const scene = {
      name: 'routes-test',
      objects: [
        { id: 'box', shape: 'box', size: [0.03, 0.03, 0.03], position: [1.2, 0.3, 0.015], colour: '#22aa44' },
        { id: 'post', shape: 'cylinder', radius: 0.05, length: 0.3, position: [1.5, -0.6, 0.15], colour: '#3355cc', fixed: true },
      ],
    };
    const put = await call(server, 'PUT', '/api/v1/sim/scene', { body: scene });
    assert.equal(put.status, 200, put.text);
    assert.equal(put.json.objects, 2);
    const now = (await call(server, 'GET', '/api/v1/sim/scene')).json;
    assert.equal(now.name, 'routes-test');
    assert.deepEqual(now.objects.map((o) => o.id).sort(), ['box', 'post']);
    const box = now.objects.find((o) => o.id === 'box');
    assert.ok(Math.hypot(box.position[0] - 1.2, box.position[1] - 0.3) < 0.005, JSON.stringify(box.position));

    const moved = await call(server, 'PUT', '/api/v1/sim/objects/box/pose', { body: { pose: { position: [0.9, -0.4, 0.1], rpy: [0, 0, 0] } } });
    assert.equal(moved.status, 200, moved.text);
    // It falls from 0.1 m and comes to rest on the floor where it was put.
    await until('the box resting on the floor at (0.9, -0.4)', async () => {
      const b = (await call(server, 'GET', '/api/v1/sim/scene')).json.objects.find((o) => o.id === 'box');
      return Math.hypot(b.position[0] - 0.9, b.position[1] + 0.4) < 0.01 && Math.abs(b.position[2] - 0.015) < 0.003;
    }, { timeoutMs: 60000 });
    const fixed = await call(server, 'PUT', '/api/v1/sim/objects/post/pose', { body: { pose: { position: [1, 1, 0.15], rpy: [0, 0, 0] } } });
    assert.equal(fixed.status, 422, fixed.text);
    assert.equal((await call(server, 'PUT', '/api/v1/sim/objects/nothing/pose', { body: { pose: { position: [1, 1, 0.1], rpy: [0, 0, 0] } } })).status, 404);
  } finally {
    // Put the scene back for the files that share this server.
    const { time, ...scene } = before;
    const back = await call(server, 'PUT', '/api/v1/sim/scene', { body: scene });
    assert.equal(back.status, 200, back.text);
  }
});

test('rgb.jpg is a JPEG of the size the camera model gives', async () => {
  const { width, height } = (await call(server, 'GET', '/api/v1/camera/info')).json;
  const jpg = await binary('/api/v1/camera/rgb.jpg');
  assert.equal(jpg.status, 200);
  assert.match(jpg.type, /image\/jpeg/);
  assert.deepEqual([...jpg.bytes.subarray(0, 2)], [0xff, 0xd8], 'JPEG start of image');
  // The frame header (SOF0/SOF2) holds the height and width.
  let at = 2, size;
  while (at < jpg.bytes.length && !size) {
    const marker = jpg.bytes.readUInt16BE(at), length = jpg.bytes.readUInt16BE(at + 2);
    if (marker === 0xffc0 || marker === 0xffc2) size = { height: jpg.bytes.readUInt16BE(at + 5), width: jpg.bytes.readUInt16BE(at + 7) };
    at += 2 + length;
  }
  assert.deepEqual(size, { width, height });
});

test('sampling a colour at the cube\'s centre stores a filter that finds the cube, not the scene', async () => {
  const green = (await call(server, 'GET', '/api/v1/camera/mask.json?colour=green')).json;
  assert.ok(green.pixels > 0 && green.centroid, 'the demo cube is in view');
  const sampled = await call(server, 'POST', '/api/v1/colours/cube-sample/sample',
                             { body: { u: Math.round(green.centroid.u), v: Math.round(green.centroid.v), radius: 1 } });
  assert.equal(sampled.status, 200, sampled.text);
  assert.equal(sampled.json.name, 'cube-sample');
  const found = (await call(server, 'GET', '/api/v1/camera/mask.json?colour=cube-sample')).json;
  assert.ok(found.pixels > 0, 'the sampled filter finds something');
  assert.ok(Math.hypot(found.centroid.u - green.centroid.u, found.centroid.v - green.centroid.v) < 10,
            `centroid ${JSON.stringify(found.centroid)} vs the cube's ${JSON.stringify(green.centroid)}`);
  assert.ok(found.fraction < 0.05, `the sampled filter matches ${(100 * found.fraction).toFixed(1)} % of the image`);
  await call(server, 'DELETE', '/api/v1/colours/cube-sample');
});

test('a region fit previews without storing; a save is undone by POST /colours/{name}/undo, once', async () => {
  const green = (await call(server, 'GET', '/api/v1/camera/mask.json?colour=green')).json;
  assert.ok(green.centroid, 'the demo cube is in view');
  const at = { u: Math.round(green.centroid.u), v: Math.round(green.centroid.v) };
  const preview = await call(server, 'POST', '/api/v1/colours/undo-test/sample', { body: { ...at, region: true, preview: true } });
  assert.equal(preview.status, 200, preview.text);
  assert.equal(preview.json.stored, false);
  assert.ok(preview.json.region_pixels > 20 && preview.json.fraction < 0.01, preview.text);
  assert.equal((await call(server, 'GET', '/api/v1/colours/undo-test')).status, 404, 'a preview stores nothing');
  const bad = await call(server, 'POST', '/api/v1/colours/undo-test/sample', { body: { ...at, radius: 2, tolerance: 5 } });
  assert.equal(bad.status, 422, 'tolerance only with region');
  const filter = { hue: preview.json.hue, saturation: preview.json.saturation, lightness: preview.json.lightness };
  assert.equal((await call(server, 'PUT', '/api/v1/colours/undo-test', { body: filter })).status, 200);
  assert.equal((await call(server, 'PUT', '/api/v1/colours/undo-test', { body: { hue: [0, 360], saturation: [0, 1], lightness: [0, 1] } })).status, 200);
  const undone = await call(server, 'POST', '/api/v1/colours/undo-test/undo');
  assert.equal(undone.status, 200, undone.text);
  assert.deepEqual((await call(server, 'GET', '/api/v1/colours/undo-test')).json.hue, filter.hue, 'the good fit is back');
  const again = await call(server, 'POST', '/api/v1/colours/undo-test/undo');
  assert.equal(again.status, 404);
  assert.equal(again.json.error.details.condition, 'nothing_to_undo');
  await call(server, 'DELETE', '/api/v1/colours/undo-test');
});

test('POST /robot/base/velocity takes a validity up to 0.5 s and refuses a longer one (422 naming ttl)', async () => {
  const ok = await call(server, 'POST', '/api/v1/robot/base/velocity', { body: { vx: 0, vy: 0, wz: 0, ttl: 0.5 } });
  assert.equal(ok.status, 200, ok.text);
  assert.equal(ok.json.expires_in, 0.5);
  const dflt = await call(server, 'POST', '/api/v1/robot/base/velocity', { body: { vx: 0 } });
  assert.equal(dflt.json.expires_in, 0.15);
  const long = await call(server, 'POST', '/api/v1/robot/base/velocity', { body: { vx: 0.1, ttl: 0.6 } });
  assert.equal(long.status, 422, long.text);
  assert.equal(long.json.error.details.field, 'ttl');
});

test('POST /robot/base/velocity drives the base while commands come and it stops when they end', async () => {
  assert.equal((await call(server, 'POST', '/api/v1/sim/reset')).status, 200);
  const pose = async () => (await call(server, 'GET', '/api/v1/robot')).json.base.pose;
  const start = await pose();
  // Commands until the base has moved 5 cm (each one is good for the teleop expiry).
  await until('the base 5 cm on', async () => {
    const r = await call(server, 'POST', '/api/v1/robot/base/velocity', { body: { vx: 0.1, vy: 0, wz: 0 } });
    assert.equal(r.status, 200, r.text);
    const p = await pose();
    return Math.hypot(p.x - start.x, p.y - start.y) > 0.05;
  }, { timeoutMs: 60000, intervalMs: 20 });
  const p = await pose();
  const heading = Math.atan2(p.y - start.y, p.x - start.x);
  assert.ok(Math.abs(Math.atan2(Math.sin(heading - start.yaw), Math.cos(heading - start.yaw))) < 0.2, 'forward along its heading');
  // No more commands: it comes to rest by itself.
  await until('the base at rest', async () => {
    const v = (await call(server, 'GET', '/api/v1/robot')).json.base.velocity;
    return Math.hypot(v.vx, v.vy) < 0.005;
  }, { timeoutMs: 60000 });
});

test('GET /robot: an ETag, 304 to If-None-Match while it holds, and an e-stop seen at once', async () => {
  const first = await call(server, 'GET', '/api/v1/robot');
  assert.equal(first.status, 200, first.text);
  const tag = first.headers.get('etag');
  assert.match(tag, /^"[0-9]+-[0-9]+"$/);
  // The robot's state changes every cycle (50 Hz) while the simulation runs: polled back to
  // back, some poll falls in the same cycle and answers 304 without a body; every other
  // answer is a whole document under a new tag.
  let current = tag, notModified;
  await until('a 304', async () => {
    const r = await call(server, 'GET', '/api/v1/robot', { headers: { 'if-none-match': current } });
    if (r.status === 304) { notModified = r; return true; }
    assert.equal(r.status, 200, r.text);
    assert.notEqual(r.headers.get('etag'), current, 'a changed document has a new tag');
    assert.ok(typeof r.json.time === 'number' && r.json.arm.joints.length === 5);
    current = r.headers.get('etag');
    return false;
  }, { intervalMs: 0 });
  assert.equal(notModified.text, '');
  assert.equal(notModified.headers.get('etag'), current);
  // A tag from elsewhere, weak or in a list, never matches; "*" always does.
  assert.equal((await call(server, 'GET', '/api/v1/robot', { headers: { 'if-none-match': '"1-1", W/"2-2"' } })).status, 200);
  let star;
  await until('a 304 to *', async () => {
    star = await call(server, 'GET', '/api/v1/robot', { headers: { 'if-none-match': '*' } });
    return star.status === 304;
  }, { intervalMs: 0 });
  // An e-stop changes the document at once, between two cycles of the loop, not up to a cycle later.
  assert.equal((await call(server, 'POST', '/api/v1/robot/estop')).status, 200);
  try {
    const after = await call(server, 'GET', '/api/v1/robot', { headers: { 'if-none-match': current } });
    assert.equal(after.status, 200);
    assert.equal(after.json.estop, true);
  } finally {
    assert.equal((await call(server, 'DELETE', '/api/v1/robot/estop')).status, 200);
  }
  assert.equal((await call(server, 'GET', '/api/v1/robot')).json.estop, false);
});
