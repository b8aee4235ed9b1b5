// What the page has seen: the point clouds of the stream accumulated in a world-frame voxel map
// (4 cm), each voxel with the colour and robot time it was last seen, forgotten ttl seconds after
// that (and the oldest first beyond `cap` voxels). The floor is left out (the grid stands for it).
// Clusters of neighbouring voxels that pass a calibrated colour's filter are the labelled
// objects of the 3-D view. No three.js here: the browser tests' unit suite runs it in node.
import { hslPasses, rgbToHsl } from '../colour.js';

const OFFSET = 4096;  // voxel indices ±4096 in x and y (±164 m at 4 cm), 0–1023 in z

export class WorldMemory {
  constructor({ voxel = 0.04, ttl = 120, cap = 30000, floor = 0.012 } = {}) {
    Object.assign(this, { voxel, ttl, cap, floor });
    this.voxels = new Map();  // key → {i, j, k, x, y, z, r, g, b, t}
  }

  key(i, j, k) { return ((i + OFFSET) * 8192 + (j + OFFSET)) * 1024 + k; }

  reset() { this.voxels.clear(); }

  get size() { return this.voxels.size; }

  /// A decoded YBC1 cloud (positions int16 × scale + origin, in W; colours sRGB bytes) seen at
  /// robot time `now` [s].
  add(c, now) {
    const v = this.voxel;
    for (let n = 0; n < c.count; n += 1) {
      const x = c.origin[0] + c.scale * c.positions[3 * n];
      const y = c.origin[1] + c.scale * c.positions[3 * n + 1];
      const z = c.origin[2] + c.scale * c.positions[3 * n + 2];
      if (!(z > this.floor)) continue;
      const i = Math.floor(x / v), j = Math.floor(y / v), k = Math.floor(z / v);
      if (Math.abs(i) >= OFFSET || Math.abs(j) >= OFFSET || k < 0 || k >= 1024) continue;
      const key = this.key(i, j, k);
      let e = this.voxels.get(key);
      if (!e) { e = { i, j, k }; this.voxels.set(key, e); }
      e.x = x; e.y = y; e.z = z;
      e.r = c.colours[3 * n]; e.g = c.colours[3 * n + 1]; e.b = c.colours[3 * n + 2];
      e.t = now;
    }
    this.prune(now);
  }

  /// Forgets what was last seen more than ttl ago, then the oldest beyond cap.
  prune(now) {
    for (const [key, e] of this.voxels) if (now - e.t > this.ttl) this.voxels.delete(key);
    if (this.voxels.size <= this.cap) return;
    const byAge = [...this.voxels.entries()].sort((a, b) => a[1].t - b[1].t);
    for (let n = 0; n < byAge.length - this.cap; n += 1) this.voxels.delete(byAge[n][0]);
  }

  /// Positions and colours (0–1) to draw at robot time `now`: the colour fades towards `bg`
  /// with age, to 30 % of itself at ttl.
  points(now, bg = [0.106, 0.122, 0.141]) {
    const pos = new Float32Array(3 * this.voxels.size), col = new Float32Array(3 * this.voxels.size);
    let n = 0;
    for (const e of this.voxels.values()) {
      const f = 1 - 0.7 * Math.min(1, Math.max(0, (now - e.t) / this.ttl));
      pos[3 * n] = e.x; pos[3 * n + 1] = e.y; pos[3 * n + 2] = e.z;
      col[3 * n] = f * e.r / 255 + (1 - f) * bg[0];
      col[3 * n + 1] = f * e.g / 255 + (1 - f) * bg[1];
      col[3 * n + 2] = f * e.b / 255 + (1 - f) * bg[2];
      n += 1;
    }
    return { pos, col, count: n };
  }

  /// The remembered things by colour: voxels passing one of `filters` ({name: HSL filter}; the
  /// first that passes of the names in `prefer`, then of the others in alphabetical order),
  /// grouped with their 26 neighbours of the same colour.
  /// @returns [{name, voxels, centroid: [x, y, z], top, age}] with at least minVoxels each,
  ///          largest first.
  clusters(filters, now, minVoxels = 3, prefer = []) {
    const all = Object.keys(filters || {}).sort();
    const names = [...prefer.filter((n) => all.includes(n)), ...all.filter((n) => !prefer.includes(n))];
    if (!names.length) return [];
    const hsl = [0, 0, 0];
    const label = new Map();  // key → name
    for (const [key, e] of this.voxels) {
      rgbToHsl(e.r, e.g, e.b, hsl);
      const name = names.find((n) => hslPasses(filters[n], hsl));
      if (name) label.set(key, name);
    }
    const out = [], seen = new Set();
    for (const [start, name] of label) {
      if (seen.has(start)) continue;
      seen.add(start);
      const queue = [start];
      let count = 0, sx = 0, sy = 0, sz = 0, top = -Infinity, newest = -Infinity;
      while (queue.length) {
        const key = queue.pop();
        const e = this.voxels.get(key);
        count += 1; sx += e.x; sy += e.y; sz += e.z;
        top = Math.max(top, e.z); newest = Math.max(newest, e.t);
        for (let di = -1; di <= 1; di += 1) {
          for (let dj = -1; dj <= 1; dj += 1) {
            for (let dk = -1; dk <= 1; dk += 1) {
              const k = e.k + dk;
              if (k < 0 || k >= 1024) continue;
              const nk = this.key(e.i + di, e.j + dj, k);
              if (!seen.has(nk) && label.get(nk) === name) { seen.add(nk); queue.push(nk); }
            }
          }
        }
      }
      if (count >= minVoxels) {
        out.push({ name, voxels: count, centroid: [sx / count, sy / count, sz / count], top, age: now - newest });
      }
    }
    return out.sort((a, b) => b.voxels - a.voxels);
  }
}
