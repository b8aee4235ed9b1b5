// A wider scene generator than task-batch.mjs's own (issue 23), and a ground-truth judge for
// any shape on any table. Seeded: scene k is the same on every machine.
//
// Every scene: the robot at the origin with a random yaw; one object of a random colour (red,
// green or orange) and shape — cube, standing or lying block, upright or lying can, ball,
// triangular prism, L-shaped compound — within the gripper's 2–4.3 cm somewhere across it, up to
// 3.5 m away at any bearing, on the floor, on a pedestal, on a shelf under an upper board or
// under a bench; a release surface (yellow or blue, box or round table, 4–30 cm high) up to
// 3 m from the object; 2–6 distractors of the other colours; sometimes a U-trap of three
// touching grey boxes round the robot; random ambient light (0.3–0.7), sun direction and
// intensity. `scene.task` names the colours; `scene.meta` says what was drawn (for the tables
// of failures).
//
// Seeds 1000–1099 are the held-out range: not run while the code is being worked on, only at
// the end (docs/autonomy.md).
//
//   import { makeWideScene, judge } from './wide-scenes.mjs';

export function rng(seed) {
  let a = seed >>> 0;
  return () => {
    a = (a + 0x6d2b79f5) >>> 0;
    let t = a;
    t = Math.imul(t ^ (t >>> 15), t | 1);
    t ^= t + Math.imul(t ^ (t >>> 7), t | 61);
    return ((t ^ (t >>> 14)) >>> 0) / 4294967296;
  };
}

export const COLOURS = { red: '#dd3322', green: '#22aa44', orange: '#ee7711', yellow: '#ddcc22', blue: '#2244cc' };
const GREY = '#7a7a7a';

// Height of a shape's centre above what it stands on, for the poses drawn here.
function halfHeight(o) {
  if (o.shape === 'sphere') return o.radius;
  if (o.shape === 'cylinder') return o.lying ? o.radius : o.length / 2;
  if (o.shape === 'compound') return o.half_height;
  return o.size[2] / 2;
}

function makeObject(r, u) {
  const kinds = ['cube', 'block_standing', 'block_lying', 'can_upright', 'can_lying', 'ball', 'prism', 'l_shape'];
  const kind = kinds[Math.floor(r() * kinds.length)];
  switch (kind) {
    case 'cube': { const s = u(0.024, 0.04); return { kind, shape: 'box', size: [s, s, s] }; }
    case 'block_standing': return { kind, shape: 'box', size: [u(0.025, 0.04), u(0.025, 0.04), u(0.05, 0.09)] };
    case 'block_lying': return { kind, shape: 'box', size: [u(0.05, 0.09), u(0.025, 0.04), u(0.025, 0.04)] };
    case 'can_upright': return { kind, shape: 'cylinder', radius: u(0.011, 0.019), length: u(0.05, 0.09) };
    case 'can_lying': return { kind, shape: 'cylinder', radius: u(0.012, 0.019), length: u(0.05, 0.08), lying: true };
    case 'ball': return { kind, shape: 'sphere', radius: u(0.012, 0.02) };
    case 'prism': return { kind, shape: 'prism', size: [u(0.03, 0.06), u(0.024, 0.04), u(0.03, 0.05)] };
    default: {
      // An L of two boxes, 2.5–3.5 cm thick, arms 5–8 cm: concave, graspable across an arm.
      const t = u(0.025, 0.035), a = u(0.05, 0.08), b = u(0.05, 0.08), h = u(0.025, 0.04);
      return { kind, shape: 'compound', half_height: h / 2, parts: [
        { shape: 'box', size: [a, t, h], position: [a / 2 - t / 2, 0, 0] },
        { shape: 'box', size: [t, b, h], position: [0, b / 2 - t / 2, 0] }] };
    }
  }
}

export function makeWideScene(seed) {
  const r = rng(seed * 104729 + 7);
  const u = (lo, hi) => lo + (hi - lo) * r();
  const pick = (xs) => xs[Math.floor(r() * xs.length)];
  const objects = [];
  const placed = [{ x: 0, y: 0, radius: 0.45 }];  // the robot and some room round it
  const free = (x, y, radius, gap = 0.2) => placed.every((p) => Math.hypot(p.x - x, p.y - y) > p.radius + radius + gap);
  const put = (radius, dmin, dmax, near = [0, 0], gap = 0.2) => {
    for (let i = 0; i < 2000; i++) {
      const d = u(dmin, dmax), b = u(-Math.PI, Math.PI);
      const x = near[0] + d * Math.cos(b), y = near[1] + d * Math.sin(b);
      if (Math.hypot(x, y) <= 3.6 && free(x, y, radius, gap)) { placed.push({ x, y, radius }); return [x, y]; }
    }
    return null;
  };
  const meta = { seed };

  // A U-trap round the robot (three touching walls, 0.3 m high), its opening at a random
  // bearing: the robot must leave through the opening.
  if (r() < 0.15) {
    const open = u(-Math.PI, Math.PI), half = 0.6, len = 1.3, t = 0.05;
    const c = Math.cos(open), s = Math.sin(open);
    const wall = (lx, ly, sx, sy) => ({ shape: 'box', size: [sx, sy, 0.3], position: [c * lx - s * ly, s * lx + c * ly, 0.15],
                                        rpy: [0, 0, open], colour: GREY, fixed: true });
    objects.push({ id: 'trap_back', ...wall(-half, 0, t, 2 * half + t) },
                 { id: 'trap_left', ...wall(-half + len / 2, half, len, t) },
                 { id: 'trap_right', ...wall(-half + len / 2, -half, len, t) });
    for (let k = 0; k <= 8; k++) {
      const f = k / 8;
      for (const [lx, ly] of [[-half, -half + 2 * half * f], [-half + len * f, half], [-half + len * f, -half]]) {
        placed.push({ x: c * lx - s * ly, y: s * lx + c * ly, radius: 0.12 });
      }
    }
    meta.u_trap = true;
  }

  const objectColour = pick(['red', 'green', 'orange']);
  const releaseColour = pick(['yellow', 'blue']);
  const object = makeObject(r, u);
  meta.shape = object.kind;
  // What must stay upright: what stood on its end or its base (a cube or a lying block may land
  // on any face).
  meta.upright = ['block_standing', 'can_upright', 'prism'].includes(object.kind);
  // Where the object stands.
  const support = pick(['floor', 'floor', 'floor', 'pedestal', 'shelf', 'bench']);
  meta.support = support;
  const fp = support === 'floor' ? 0.08 : 0.35;
  let at = null;
  for (let tries = 0; !at && tries < 5; tries++) at = put(fp, support === 'floor' ? 0.7 : 0.9, 3.5);
  if (!at) throw new Error(`scene ${seed}: no room for the object`);
  const [ox, oy] = at;
  const facing = u(-Math.PI, Math.PI);  // of the furniture
  let base = 0;
  if (support === 'pedestal') {
    const h = u(0.05, 0.2), w = u(0.2, 0.3);
    objects.push({ id: 'pedestal', shape: 'box', size: [w, w, h], position: [ox, oy, h / 2], rpy: [0, 0, facing], colour: GREY, fixed: true });
    base = h;
  } else if (support === 'shelf') {
    // Two boards on two side panels; the object on the lower board, under the upper one.
    const low = u(0.1, 0.26), gap = u(0.18, 0.3), w = u(0.4, 0.6), d = u(0.25, 0.32), t = 0.02;
    objects.push({ id: 'shelf', shape: 'compound', position: [ox, oy, 0], rpy: [0, 0, facing], colour: GREY, fixed: true, parts: [
      { shape: 'box', size: [w, d, t], position: [0, 0, low - t / 2] },
      { shape: 'box', size: [w, d, t], position: [0, 0, low + gap + t / 2] },
      { shape: 'box', size: [t, d, low + gap + t], position: [-w / 2 - t / 2, 0, (low + gap + t) / 2] },
      { shape: 'box', size: [t, d, low + gap + t], position: [w / 2 + t / 2, 0, (low + gap + t) / 2] }] });
    base = low;
    meta.upper_board = +(low + gap).toFixed(3);
  } else if (support === 'bench') {
    // A board on two legs; the object on the floor under it.
    const h = u(0.35, 0.45), w = u(0.5, 0.7), d = u(0.3, 0.4), t = 0.02;
    objects.push({ id: 'bench', shape: 'compound', position: [ox, oy, 0], rpy: [0, 0, facing], colour: GREY, fixed: true, parts: [
      { shape: 'box', size: [w, d, t], position: [0, 0, h - t / 2] },
      { shape: 'box', size: [t, d, h - t], position: [-w / 2 + t / 2, 0, (h - t) / 2] },
      { shape: 'box', size: [t, d, h - t], position: [w / 2 - t / 2, 0, (h - t) / 2] }] });
    meta.board = +h.toFixed(3);
  }
  const lift = object.lying ? [Math.PI / 2, 0, 0] : [0, 0, 0];
  const yaw = u(-Math.PI, Math.PI);
  const o = { id: 'object', ...object, position: [ox + u(-0.03, 0.03), oy + u(-0.03, 0.03), base + halfHeight(object)],
              rpy: [lift[0], 0, yaw], colour: COLOURS[objectColour], mass: 0.05 };
  delete o.kind; delete o.lying; delete o.half_height;
  objects.push(o);

  // The release surface: a box or a round table, 4–30 cm high, 0.8–3 m from the object.
  const h = u(0.04, 0.3);
  const round = r() < 0.35;
  const table = round
    ? { id: 'table', shape: 'cylinder', radius: u(0.15, 0.3), length: h }
    : { id: 'table', shape: 'box', size: [u(0.25, 0.6), u(0.25, 0.5), h] };
  const tr = round ? table.radius : Math.hypot(table.size[0], table.size[1]) / 2;
  let tat = null;
  for (let tries = 0; !tat && tries < 5; tries++) tat = put(tr, 0.8 + tr, 3.0, [ox, oy]);
  if (!tat) throw new Error(`scene ${seed}: no room for the table`);
  Object.assign(table, { position: [tat[0], tat[1], h / 2], rpy: [0, 0, u(-Math.PI, Math.PI)], colour: COLOURS[releaseColour], fixed: true });
  objects.push(table);
  meta.table = `${round ? 'round' : 'box'} ${(h * 100).toFixed(0)} cm`;
  meta.object_distance = +Math.hypot(ox, oy).toFixed(2);

  // 2–6 distractors in the colours nobody asked for.
  const others = Object.keys(COLOURS).filter((c) => c !== objectColour && c !== releaseColour);
  const n = 2 + Math.floor(r() * 5);
  for (let k = 0; k < n; k++) {
    const shape = pick(['box', 'sphere', 'cylinder']);
    const d = shape === 'box' ? { shape, size: [u(0.03, 0.12), u(0.03, 0.12), u(0.03, 0.15)] }
      : shape === 'sphere' ? { shape, radius: u(0.02, 0.05) } : { shape, radius: u(0.015, 0.05), length: u(0.05, 0.15) };
    const fr = shape === 'box' ? Math.hypot(d.size[0], d.size[1]) / 2 : d.radius;
    const p = put(fr, 0.7, 3.5);
    if (!p) continue;
    objects.push({ id: `distractor_${k}`, ...d, position: [p[0], p[1], halfHeight(d)], rpy: [0, 0, u(-Math.PI, Math.PI)],
                   colour: COLOURS[pick(others)], fixed: r() < 0.5, mass: 0.2 });
  }
  const sunYaw = u(-Math.PI, Math.PI), sunDown = u(0.4, 1.2);
  return {
    name: `wide-${seed}`,
    robot: { x: 0, y: 0, yaw: u(-Math.PI, Math.PI), gripper_offset: 0.02 },
    objects,
    lighting: { ambient: +u(0.3, 0.7).toFixed(2),
                sun: { direction: [Math.cos(sunYaw), Math.sin(sunYaw), -Math.tan(sunDown)], intensity: +u(0.4, 0.9).toFixed(2) } },
    floor: { colour: '#8c8c85' },
    task: { object_colour: objectColour, release_colour: releaseColour },
    meta,
  };
}

// ---- ground truth ----
export function rot(rpy) {
  const [a, b, c] = rpy;  // roll, pitch, yaw: R = Rz(c) Ry(b) Rx(a)
  const ca = Math.cos(a), sa = Math.sin(a), cb = Math.cos(b), sb = Math.sin(b), cc = Math.cos(c), sc = Math.sin(c);
  return [[cc * cb, cc * sb * sa - sc * ca, cc * sb * ca + sc * sa],
          [sc * cb, sc * sb * sa + cc * ca, sc * sb * ca - cc * sa],
          [-sb, cb * sa, cb * ca]];
}
const mul = (A, B) => A.map((row) => [0, 1, 2].map((j) => row[0] * B[0][j] + row[1] * B[1][j] + row[2] * B[2][j]));
export const apply = (R, p, v) => [0, 1, 2].map((i) => p[i] + R[i][0] * v[0] + R[i][1] * v[1] + R[i][2] * v[2]);

// The shape's points in its own frame whose lowest is its lowest point.
function hullPoints(o) {
  if (o.shape === 'box') {
    return [...Array(8).keys()].map((i) => [(i & 1 ? 1 : -1) * o.size[0] / 2, (i & 2 ? 1 : -1) * o.size[1] / 2, (i & 4 ? 1 : -1) * o.size[2] / 2]);
  }
  if (o.shape === 'prism') {
    const [w, l, h] = o.size;
    return [-1, 1].flatMap((s) => [[-w / 2, s * l / 2, -h / 2], [w / 2, s * l / 2, -h / 2], [0, s * l / 2, h / 2]]);
  }
  if (o.shape === 'cylinder') {
    const pts = [];
    for (let k = 0; k < 32; k++) {
      const t = (2 * Math.PI * k) / 32;
      for (const z of [-o.length / 2, o.length / 2]) pts.push([o.radius * Math.cos(t), o.radius * Math.sin(t), z]);
    }
    return pts;
  }
  if (o.shape === 'compound') {
    return o.parts.flatMap((p) => hullPoints(p).map((v) => apply(rot(p.rpy ?? [0, 0, 0]), p.position, v)));
  }
  return [];
}
export function lowestZ(o) {
  if (o.shape === 'sphere') return o.position[2] - o.radius;
  const R = rot(o.rpy ?? [0, 0, 0]);
  return Math.min(...hullPoints(o).map((v) => apply(R, o.position, v)[2]));
}
function topOf(t) {
  if (t.shape === 'compound') return Math.max(...t.parts.map((p) => t.position[2] + p.position[2] + p.size[2] / 2));
  return t.position[2] + (t.shape === 'cylinder' ? t.length : t.size[2]) / 2;
}
function insideTop(t, p) {
  const R = rot(t.rpy ?? [0, 0, 0]);
  const d = [0, 1, 2].map((i) => p[i] - t.position[i]);
  const local = [0, 1, 2].map((j) => R[0][j] * d[0] + R[1][j] * d[1] + R[2][j] * d[2]);
  if (t.shape === 'cylinder') return Math.hypot(local[0], local[1]) <= t.radius;
  return Math.abs(local[0]) <= t.size[0] / 2 && Math.abs(local[1]) <= t.size[1] / 2;
}
// The body axis that pointed up at the start, where it points now: the angle to vertical [rad].
function tiltFrom(start, end) {
  const R0 = rot(start.rpy ?? [0, 0, 0]), R1 = rot(end.rpy ?? [0, 0, 0]);
  const up = [R0[2][0], R0[2][1], R0[2][2]];  // world z in the body's frame at the start
  const z = R1[2][0] * up[0] + R1[2][1] * up[1] + R1[2][2] * up[2];
  return Math.acos(Math.max(-1, Math.min(1, z)));
}
// Rest on the table: the centre inside the top outline, the lowest point on the top within
// 6 mm, and for what stood upright (meta.upright: a standing block, an upright can, a prism on
// its base) the axis that was up at the start still within 0.2 rad of up.
export function judge(startScene, truth, objectId = 'object', tableId = 'table') {
  const keepUp = startScene.meta?.upright ?? true;
  const o = truth.objects.find((x) => x.id === objectId);
  const t = truth.objects.find((x) => x.id === tableId);
  const o0 = startScene.objects.find((x) => x.id === objectId);
  const inside = insideTop(t, o.position);
  const gap = lowestZ(o) - topOf(t);
  const tilt = o.shape === 'sphere' ? 0 : tiltFrom(o0, o);
  const upright = !keepUp || tilt <= 0.2;
  return { ok: inside && Math.abs(gap) <= 0.006 && upright, inside, gap, tilt, upright };
}
export { mul };
