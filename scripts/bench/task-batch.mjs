// The pick-and-place success rate over a seeded batch of random scenes (issue: "at least 95 %
// over a seeded random batch of 50 scenes"). Each scene: the robot at the origin, a green object
// (a cube of 2.5–3.5 cm, a 3 × 3 × 6 cm block on its end or lying, or an upright can) somewhere in
// front of or beside it, a blue box-shaped release table of random size and height (6–20 cm)
// elsewhere, and two or three distractors of other colours. For every scene a youbot-server
// runs on the simulation at --speed 0 with that scene and seed, the task green → blue goes
// through the public API (POST /api/v1/tasks, poll), and the outcome is judged on the
// simulation's ground truth (GET /api/v1/sim/scene): the object's centre inside the table's
// top outline, its lowest point on the top within 6 mm, and what stood upright (a can, a
// standing block) still upright within 0.2 rad — not on what the robot believes.
//
//   node scripts/bench/task-batch.mjs [scenes=50] [first_seed=1] [--keep DIR] [--wide] [--jobs N]
//
// --wide: the scenes of wide-scenes.mjs (any shape, shelves, benches, pedestals, U-traps, round
// tables, random colours, light and start yaw; judged with its judge, upright kept where it
// stood upright), with a table of outcomes by shape and by support. Its seeds 1000–1099 are the
// held-out range. --jobs N runs N servers at a time (default 1).
//
// Prints one line per scene and a summary (success rate, failure reasons by step, simulated and
// wall time); exit 0 always (a benchmark, not a test). YOUBOT_SERVER_BIN picks the binary.
import { mkdirSync, writeFileSync } from 'node:fs';
import { join } from 'node:path';
import { tmpdir } from 'node:os';
import { startServer, call } from '../../tests/api/harness.mjs';
// rng: mulberry32, a small seeded generator, so scene k is the same on every machine.
import { makeWideScene, judge, rng, rot, apply } from './wide-scenes.mjs';

const args = process.argv.slice(2);
const keepAt = args.indexOf('--keep');
const keepDir = keepAt >= 0 ? args.splice(keepAt, 2)[1] : null;
const wideAt = args.indexOf('--wide');
const wide = wideAt >= 0 && args.splice(wideAt, 1).length > 0;
const jobsAt = args.indexOf('--jobs');
const jobs = jobsAt >= 0 ? Number(args.splice(jobsAt, 2)[1]) : 1;
const [count = 50, firstSeed = 1] = args.map(Number);

// Footprint radius of an object on the floor [m], for keeping things apart.
const footprint = (o) => o.shape === 'box' ? Math.hypot(o.size[0], o.size[1]) / 2
  : (o.radius ?? 0.05);

export function makeScene(seed) {
  const r = rng(seed * 7919 + 13);
  const u = (lo, hi) => lo + (hi - lo) * r();
  const placed = [{ x: 0, y: 0, radius: 0.45 }];  // the robot and some room around it
  const free = (x, y, radius) => placed.every((p) => Math.hypot(p.x - x, p.y - y) > p.radius + radius + 0.25);
  const put = (radius, dmin, dmax, bearing) => {
    for (let i = 0; i < 500; i++) {
      const d = u(dmin, dmax), b = bearing();
      const x = d * Math.cos(b), y = d * Math.sin(b);
      if (free(x, y, radius)) { placed.push({ x, y, radius }); return [x, y]; }
    }
    throw new Error(`scene ${seed}: no room`);
  };
  // The object: somewhere the robot can see after turning (any bearing), 0.8–1.6 m away, and
  // narrow enough for the gripper somewhere (opening 20–43 mm with the 20 mm finger offset,
  // youbot-reference.md): a cube of 2.5–3.5 cm, a 3 × 3 × 6 cm block standing or lying, or an
  // upright can of 2.4–3.4 cm diameter.
  const kind = Math.floor(r() * 3);
  let object;
  if (kind === 0) {
    const s = u(0.025, 0.035);
    object = { shape: 'box', size: [s, s, s] };
  } else if (kind === 1) {
    object = r() < 0.5 ? { shape: 'box', size: [0.03, 0.03, 0.06] } : { shape: 'box', size: [0.06, 0.03, 0.03] };
  } else {
    object = { shape: 'cylinder', radius: u(0.012, 0.017), length: u(0.05, 0.08) };
  }
  const [ox, oy] = put(footprint(object), 0.8, 1.6, () => u(-Math.PI, Math.PI));
  const height = object.shape === 'box' ? object.size[2] : object.length;
  Object.assign(object, { id: 'object', position: [ox, oy, height / 2], rpy: [0, 0, u(-Math.PI, Math.PI)],
                          colour: '#22aa44', mass: 0.05 });
  // The release table: 0.3–0.6 × 0.3–0.5 m, 6–20 cm high, its centre 0.9–1.5 m from the object
  // (within what the tilted camera sees from there while turning, step 7: its upper rays meet
  // the floor about 2 m ahead) and 1.0–2.2 m from the robot's start.
  const table = { id: 'table', shape: 'box', size: [u(0.3, 0.6), u(0.3, 0.5), u(0.06, 0.2)],
                  colour: '#2244cc', fixed: true };
  let tx, ty;
  for (let i = 0; ; i++) {
    if (i === 500) throw new Error(`scene ${seed}: no room for the table`);
    const d = u(0.9, 1.5), b = u(-Math.PI, Math.PI);
    tx = ox + d * Math.cos(b); ty = oy + d * Math.sin(b);
    const fromStart = Math.hypot(tx, ty);
    if (fromStart >= 1.0 && fromStart <= 2.2 && free(tx, ty, footprint(table))) break;
  }
  placed.push({ x: tx, y: ty, radius: footprint(table) });
  table.position = [tx, ty, table.size[2] / 2];
  table.rpy = [0, 0, u(-Math.PI, Math.PI)];
  // Distractors: a red ball, a yellow can, an orange block (not every one in every scene).
  const distractors = [
    { id: 'ball', shape: 'sphere', radius: 0.03, colour: '#dd3322' },
    { id: 'can', shape: 'cylinder', radius: 0.02, length: 0.08, colour: '#ddcc22' },
    { id: 'block', shape: 'box', size: [0.06, 0.04, 0.05], colour: '#ee7711' },
  ].filter(() => r() < 0.8);
  for (const d of distractors) {
    const [x, y] = put(footprint(d), 0.8, 2.2, () => u(-Math.PI, Math.PI));
    const h = d.shape === 'sphere' ? d.radius : d.shape === 'cylinder' ? d.length / 2 : d.size[2] / 2;
    d.position = [x, y, h];
  }
  return {
    name: `random-${seed}`,
    robot: { x: 0, y: 0, yaw: 0, gripper_offset: 0.02 },
    objects: [object, table, ...distractors],
    lighting: { ambient: 0.35, sun: { direction: [-0.3, -0.2, -1.0], intensity: 0.75 } },
    floor: { colour: '#8c8c85' },
  };
}

// Ground truth: the object's centre inside the table's top outline (in the table's frame) and
// its lowest point on the top within 6 mm.
function lowestZ(o) {
  const R = rot(o.rpy ?? [0, 0, 0]);
  if (o.shape === 'sphere') return o.position[2] - o.radius;
  const pts = [];
  if (o.shape === 'box') {
    for (let i = 0; i < 8; i++) pts.push([(i & 1 ? 1 : -1) * o.size[0] / 2, (i & 2 ? 1 : -1) * o.size[1] / 2, (i & 4 ? 1 : -1) * o.size[2] / 2]);
  } else {
    for (let k = 0; k < 16; k++) {
      const t = (2 * Math.PI * k) / 16;
      for (const z of [-o.length / 2, o.length / 2]) pts.push([o.radius * Math.cos(t), o.radius * Math.sin(t), z]);
    }
  }
  return Math.min(...pts.map((v) => apply(R, o.position, v)[2]));
}
export function restsOn(scene, objectId, tableId, start = null) {
  const o = scene.objects.find((x) => x.id === objectId);
  const t = scene.objects.find((x) => x.id === tableId);
  const R = rot(t.rpy ?? [0, 0, 0]);
  const d = [0, 1, 2].map((i) => o.position[i] - t.position[i]);
  const local = [0, 1, 2].map((j) => R[0][j] * d[0] + R[1][j] * d[1] + R[2][j] * d[2]);
  const top = t.position[2] + t.size[2] / 2;
  const inside = Math.abs(local[0]) <= t.size[0] / 2 && Math.abs(local[1]) <= t.size[1] / 2;
  const bottom = lowestZ(o);
  // What stood upright at the start (an upright can, a standing block) must stand so still:
  // its start's up axis within 0.2 rad of up.
  let tilt = 0, upright = true;
  const o0 = start?.objects.find((x) => x.id === objectId);
  if (o0 && (o0.shape === 'cylinder' || (o0.shape === 'box' && o0.size[2] > 1.15 * Math.max(o0.size[0], o0.size[1])))) {
    const R0 = rot(o0.rpy ?? [0, 0, 0]), R1 = rot(o.rpy ?? [0, 0, 0]);
    const z = R1[2][0] * R0[2][0] + R1[2][1] * R0[2][1] + R1[2][2] * R0[2][2];
    tilt = Math.acos(Math.max(-1, Math.min(1, z)));
    upright = tilt <= 0.2;
  }
  return { ok: inside && Math.abs(bottom - top) <= 0.006 && upright, inside, gap: bottom - top, tilt, upright };
}

async function runScene(seed, dir) {
  const scene = wide ? makeWideScene(seed) : makeScene(seed);
  const { task: colours = { object_colour: 'green', release_colour: 'blue' }, meta, ...sceneFile } = scene;
  const file = join(dir, `scene-${seed}.json`);
  writeFileSync(file, JSON.stringify(sceneFile, null, 1));
  const t0 = Date.now();
  const server = await startServer(['--scene', file, '--seed', String(seed)]);
  try {
    const post = await call(server, 'POST', '/api/v1/tasks', { body: colours });
    if (post.status !== 201 && post.status !== 202 && post.status !== 200) throw new Error(`POST /tasks: ${post.status} ${post.text}`);
    let task = post.json;
    const deadline = Date.now() + 10 * 60 * 1000;
    while (!['succeeded', 'failed', 'cancelled'].includes(task.status)) {
      if (Date.now() > deadline) throw new Error('task did not end within 10 min');
      await new Promise((r) => setTimeout(r, 250));
      task = (await call(server, 'GET', `/api/v1/tasks/${task.id}`)).json;
    }
    const truth = (await call(server, 'GET', '/api/v1/sim/scene')).json;
    const rest = wide ? judge(scene, truth) : restsOn(truth, 'object', 'table', scene);
    return { seed, scene, task, rest, wall: (Date.now() - t0) / 1000 };
  } finally {
    await server.stop();
  }
}

if (import.meta.url === `file://${process.argv[1]}`) {
  const dir = keepDir ?? join(tmpdir(), `youbot-task-batch-${process.pid}`);
  mkdirSync(dir, { recursive: true });
  const results = [];
  let next = firstSeed;
  const report = (res) => {
    const { seed } = res;
    const o = res.scene?.objects.find((x) => x.id === 'object');
    const what = !o ? '' : wide ? `${res.scene.meta.shape} on ${res.scene.meta.support} at ${res.scene.meta.object_distance} m`
      : o.shape === 'box' ? `box ${o.size.map((v) => (v * 100).toFixed(1)).join('×')} cm` : `can r ${(o.radius * 100).toFixed(1)} cm`;
    const tableH = res.scene ? (wide ? res.scene.meta.table : `${(res.scene.objects[1].size[2] * 100).toFixed(0)} cm`) : '';
    if (res.error) {
      console.log(`scene ${seed}: ERROR ${res.error}`);
    } else {
      const t = res.task;
      const ok = t.status === 'succeeded' && res.rest.ok;
      res.ok = ok;
      console.log(`scene ${seed}: ${ok ? 'ok  ' : 'FAIL'} ${t.status}${t.error ? ` ${t.error.code} (step ${t.error.step}: ${t.error.message})` : ''}` +
                  ` | truth: ${res.rest.ok ? 'on the table' : `not on it (inside ${res.rest.inside}, gap ${res.rest.gap.toFixed(3)} m${res.rest.upright === false ? `, tilted ${res.rest.tilt.toFixed(2)} rad` : ''})`}` +
                  ` | ${what}, table ${tableH} | sim ${(t.result?.duration ?? 0).toFixed(0)} s, wall ${res.wall.toFixed(0)} s`);
    }
  };
  const worker = async () => {
    while (next < firstSeed + count) {
      const seed = next++;
      let res;
      try {
        res = await runScene(seed, dir);
      } catch (e) {
        res = { seed, error: String(e.message ?? e) };
      }
      results.push(res);
      report(res);
    }
  };
  await Promise.all([...Array(Math.max(1, jobs))].map(worker));
  results.sort((a, b) => a.seed - b.seed);
  const done = results.filter((r) => !r.error);
  const ok = done.filter((r) => r.ok).length;
  const reasons = {};
  for (const r of done.filter((x) => !x.ok)) {
    const k = r.task.error ? `${r.task.error.code} @ step ${r.task.error.step}` : 'succeeded but not on the table';
    reasons[k] = (reasons[k] ?? 0) + 1;
  }
  const mean = (xs) => xs.reduce((a, b) => a + b, 0) / Math.max(1, xs.length);
  console.log(`\nsucceeded on the ground truth: ${ok} / ${results.length} (${(100 * ok / results.length).toFixed(1)} %)`);
  console.log(`errors (no outcome): ${results.length - done.length}`);
  // The task's own verdict against the ground truth: a false success (succeeded, not on the
  // table) is the worst outcome a user can get; a false failure (failed, yet on the table) is
  // an honest but wrong report.
  const falseSuccess = done.filter((r) => r.task.status === 'succeeded' && !r.rest.ok).map((r) => r.seed);
  const falseFailure = done.filter((r) => r.task.status !== 'succeeded' && r.rest.ok).map((r) => r.seed);
  console.log(`status vs ground truth: ${falseSuccess.length} false successes ${JSON.stringify(falseSuccess)}, ` +
              `${falseFailure.length} false failures ${JSON.stringify(falseFailure)}`);
  console.log(`failures: ${JSON.stringify(reasons)}`);
  if (wide) {
    for (const key of ['shape', 'support']) {
      const by = {};
      for (const r of done) {
        const k = r.scene.meta[key];
        by[k] ??= [0, 0];
        by[k][0] += r.ok ? 1 : 0;
        by[k][1] += 1;
      }
      console.log(`by ${key}: ` + Object.entries(by).map(([k, [a, b]]) => `${k} ${a}/${b}`).join(', '));
    }
  }
  console.log(`mean simulated time ${mean(done.map((r) => r.task.result?.duration ?? 0)).toFixed(1)} s, mean wall ${mean(done.map((r) => r.wall)).toFixed(1)} s per scene`);
  console.log(`scenes: ${dir}`);
}
