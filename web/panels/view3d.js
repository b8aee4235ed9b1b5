// 3-D view: live point cloud (YBC1 frames), the youBot from its state, floor grid, the current
// task's clusters (cloud points passing its colour filters), its grasp candidates, chosen grasp
// and placing pose as gripper outlines, the stand poses, the obstacle perceptions and planned
// base path of the stream's `plan` messages, and the travelled base path; orbit/zoom;
// follow-robot toggle. The remembered map (WorldMemory: what the clouds showed, fading with age)
// with a label per calibrated colour seen in it; a click on a grasp candidate says what it is.
import * as THREE from 'three';
import { OrbitControls } from 'three/addons/OrbitControls.js';
import { YouBotModel } from '../robot_model.js';
import { filterSwatch, hslPasses, rgbToHsl } from '../colour.js';
import { WorldMemory } from './world_memory.js';

THREE.ColorManagement.enabled = false;  // cloud colours are sRGB bytes: show them unchanged

function gripperOutline(color) {
  // Palm bar and two fingers in the gripper frame: x approach, y closing; tcp at the origin.
  const pts = [
    [-0.06, 0, 0], [-0.03, 0, 0], [-0.03, -0.03, 0], [-0.03, 0.03, 0],
    [-0.03, -0.03, 0], [0.015, -0.03, 0], [-0.03, 0.03, 0], [0.015, 0.03, 0],
  ].map((p) => new THREE.Vector3(...p));
  const g = new THREE.BufferGeometry().setFromPoints(pts);
  const line = new THREE.LineSegments(g, new THREE.LineBasicMaterial({ color }));
  line.visible = false;
  return line;
}

function clearGroup(group) {
  for (const child of [...group.children]) {
    group.remove(child);
    child.traverse?.((o) => { o.geometry?.dispose(); o.material?.map?.dispose(); o.material?.dispose?.(); });
  }
}

/// A text label that keeps its size on screen (a sprite of a canvas), its colour swatch first.
function textSprite(text, swatch) {
  const canvas = document.createElement('canvas');
  const ctx = canvas.getContext('2d');
  const font = '600 28px system-ui, sans-serif';
  ctx.font = font;
  const w = Math.ceil(ctx.measureText(text).width) + 56, h = 40;
  canvas.width = w; canvas.height = h;
  ctx.font = font;
  ctx.fillStyle = 'rgba(13, 17, 23, 0.78)';
  ctx.fillRect(0, 0, w, h);
  ctx.fillStyle = swatch;
  ctx.fillRect(8, 8, 24, 24);
  ctx.fillStyle = '#f0f6fc';
  ctx.textBaseline = 'middle';
  ctx.fillText(text, 42, h / 2 + 1);
  const texture = new THREE.CanvasTexture(canvas);
  const sprite = new THREE.Sprite(new THREE.SpriteMaterial({ map: texture, depthTest: false, sizeAttenuation: false }));
  sprite.scale.set(0.045 * w / h, 0.045, 1);
  sprite.center.set(0.5, 0);
  sprite.renderOrder = 3;
  return sprite;
}

/// A base stand pose: a ring the size of the chassis and an arrow along its heading.
function addStand(group, base, color) {
  const ring = new THREE.Mesh(new THREE.RingGeometry(0.30, 0.336, 40),
                              new THREE.MeshBasicMaterial({ color, side: THREE.DoubleSide, transparent: true, opacity: 0.6 }));
  ring.position.set(base.x, base.y, 0.004);
  const arrow = new THREE.ArrowHelper(new THREE.Vector3(Math.cos(base.yaw), Math.sin(base.yaw), 0),
                                      new THREE.Vector3(base.x, base.y, 0.006), 0.4, color);
  group.add(ring, arrow);
}

function setPoints(points, pos, col) {
  const g = new THREE.BufferGeometry();
  g.setAttribute('position', new THREE.Float32BufferAttribute(pos, 3));
  if (col) g.setAttribute('color', new THREE.Float32BufferAttribute(col, 3));
  points.geometry.dispose();
  points.geometry = g;
  points.visible = pos.length > 0;
}

export class View3d {
  constructor(container, { followCheckbox } = {}) {
    this.container = container;
    this.renderer = new THREE.WebGLRenderer({ antialias: false, preserveDrawingBuffer: false });
    this.renderer.outputColorSpace = THREE.LinearSRGBColorSpace;
    this.renderer.setPixelRatio(Math.min(window.devicePixelRatio || 1, 2));
    this.renderer.setClearColor(0x1b1f24);
    this.renderer.domElement.setAttribute('aria-label', '3-D view of the robot and its point cloud');
    this.renderer.domElement.setAttribute('role', 'img');
    container.appendChild(this.renderer.domElement);

    this.scene = new THREE.Scene();
    // Layers the user can hide (the legend's checkboxes): each a group in the scene.
    this.layers = {};
    for (const name of ['cloud', 'memory', 'grasps', 'plan', 'obstacles', 'travel']) {
      this.layers[name] = new THREE.Group();
      this.layers[name].name = 'layer-' + name;
      this.scene.add(this.layers[name]);
    }
    this.camera = new THREE.PerspectiveCamera(55, 1, 0.02, 100);
    this.camera.up.set(0, 0, 1);
    this.camera.position.set(-1.6, -2.2, 2.0);
    this.controls = new OrbitControls(this.camera, this.renderer.domElement);
    this.controls.target.set(0.6, 0, 0);
    this.controls.enableDamping = true;
    this.controls.update();

    this.scene.add(new THREE.AmbientLight(0xffffff, 0.6));
    const sun = new THREE.DirectionalLight(0xffffff, 0.9);
    sun.position.set(2, -3, 5);
    this.scene.add(sun);
    const grid = new THREE.GridHelper(10, 20, 0x566070, 0x2e343c);
    grid.rotation.x = Math.PI / 2;  // z up
    this.scene.add(grid);
    this.scene.add(new THREE.AxesHelper(0.3));

    this.robot = new YouBotModel();
    this.scene.add(this.robot.root);

    // Cloud: int16 positions with the frame's scale and origin as the object's transform.
    this.capacity = 0;
    this.points = null;
    this.pointsMaterial = new THREE.PointsMaterial({ size: 3, sizeAttenuation: false, vertexColors: true });
    this.clusterMaterial = new THREE.PointsMaterial({ size: 5, sizeAttenuation: false, vertexColors: true });
    this.cluster = new THREE.Points(new THREE.BufferGeometry(), this.clusterMaterial);
    this.layers.cloud.add(this.cluster);
    this.cloudCount = 0;
    this.cloudFrames = 0;
    // The remembered map and its labels (rebuilt at most once a second of robot time).
    this.memory = new WorldMemory();
    this.memoryPoints = new THREE.Points(new THREE.BufferGeometry(),
                                         new THREE.PointsMaterial({ size: 3, sizeAttenuation: false, vertexColors: true }));
    this.memoryPoints.name = 'memory';
    this.memoryPoints.frustumCulled = false;
    this.labels = new THREE.Group();
    this.labels.name = 'labels';
    this.layers.memory.add(this.memoryPoints, this.labels);
    this.labelData = [];   // [{text, name, position}] as drawn (tests, diagnostics)
    this.labelsAt = -1e9;
    this.colours = {};     // the calibrated filters by name (the labels' colours)

    this.grasp = gripperOutline(0x39d353);
    this.grasp.renderOrder = 1;  // over the candidate it was chosen from
    this.place = gripperOutline(0x58a6ff);
    this.layers.grasps.add(this.grasp, this.place);
    this.goals = new THREE.Group();
    this.layers.grasps.add(this.goals);
    this.pathPoints = [];
    this.path = new THREE.Line(new THREE.BufferGeometry(), new THREE.LineBasicMaterial({ color: 0xe3b341 }));
    this.layers.travel.add(this.path);

    // Grasp candidates (result.grasp_candidates): amber when feasible, grey when not.
    this.candidates = new THREE.Group();
    this.candidates.name = 'grasp-candidates';
    this.layers.grasps.add(this.candidates);
    // The `plan` message: planned base path (dashed cyan), base goal (ring + arrow), the
    // navigator's obstacle points (red, fading with age) and the grasp obstacle cloud (orange).
    this.plannedPath = new THREE.Line(new THREE.BufferGeometry(),
                                      new THREE.LineDashedMaterial({ color: 0x56d4dd, dashSize: 0.06, gapSize: 0.04 }));
    this.plannedPath.name = 'planned-path';
    this.plannedPath.visible = false;
    this.baseGoal = new THREE.Group();
    this.search = new THREE.Group();  // where the search turned, its vantage points, its memory
    this.layers.plan.add(this.search);
    this.obstacles = new THREE.Points(new THREE.BufferGeometry(),
                                      new THREE.PointsMaterial({ size: 6, sizeAttenuation: false, vertexColors: true }));
    this.obstacles.name = 'obstacles';
    this.obstacles.visible = false;
    this.graspObstacles = new THREE.Points(new THREE.BufferGeometry(),
                                           new THREE.PointsMaterial({ size: 3, sizeAttenuation: false, color: 0xf0883e }));
    this.graspObstacles.name = 'grasp-obstacles';
    this.graspObstacles.visible = false;
    this.layers.plan.add(this.plannedPath, this.baseGoal);
    this.layers.obstacles.add(this.obstacles, this.graspObstacles);
    this.plan = null;

    // A click (not a drag) near a grasp outline: what that grasp is, in a box over the view.
    this.info = document.createElement('div');
    this.info.className = 'grasp-info';
    this.info.id = 'grasp-info';
    this.info.hidden = true;
    this.info.setAttribute('role', 'status');
    container.appendChild(this.info);
    this.selected = null;
    let down = null;
    this.renderer.domElement.addEventListener('pointerdown', (ev) => { down = [ev.clientX, ev.clientY]; });
    this.renderer.domElement.addEventListener('pointerup', (ev) => {
      if (down && Math.hypot(ev.clientX - down[0], ev.clientY - down[1]) < 6) this.pick(ev.clientX, ev.clientY);
      down = null;
    });

    // Follow the robot by default (the view turns and zooms around it); untick to look elsewhere.
    this.follow = followCheckbox ? followCheckbox.checked : true;
    if (followCheckbox) followCheckbox.addEventListener('change', () => { this.follow = followCheckbox.checked; this.dirty = true; });
    this.filters = null;  // {object: filter, release: filter} of the current task
    this.lastPose = null;

    new ResizeObserver(() => this.resize()).observe(container);
    this.resize();
    // Draw on demand, within a budget: a frame only when something changed (a state, a cloud,
    // a plan, the user moving the view), and at most one every max(50 ms, 4 × what the last frame
    // cost the page), measured from its start to the next animation frame so that the wait on
    // software WebGL counts; at least one a second. On a slow machine (SwiftShader, a throttled
    // phone) drawing then takes about a quarter of the main thread: drive commands and the stream
    // come first (a frame cost ~100 ms here and left gaps of 0.5 s between drive commands).
    this.dirty = true;
    this.lastFrameAt = -1e9;
    this.frameCost = 16;
    let measuring = false;
    this.controls.addEventListener('change', () => { this.dirty = true; });
    this.renderer.setAnimationLoop((now) => {
      if (measuring) { this.frameCost = 0.6 * this.frameCost + 0.4 * (now - this.lastFrameAt); measuring = false; }
      if (!this.dirty || now - this.lastFrameAt < Math.min(1000, Math.max(50, 4 * this.frameCost))) return;
      this.render();
      this.lastFrameAt = now;
      measuring = true;
    });
  }

  resize() {
    const w = Math.max(this.container.clientWidth, 10), h = Math.max(this.container.clientHeight, 10);
    this.renderer.setSize(w, h, false);
    this.renderer.domElement.style.width = '100%';
    this.renderer.domElement.style.height = '100%';
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
    this.dirty = true;
  }

  render() {
    if (this.follow && this.lastPose) {
      const t = this.controls.target;
      const d = new THREE.Vector3(this.lastPose.x - t.x, this.lastPose.y - t.y, 0);
      t.add(d);
      this.camera.position.add(d);
    }
    this.dirty = false;
    this.controls.update();  // may set dirty again (damping still moving)
    this.renderer.render(this.scene, this.camera);
    // What the canvas shows now, for the browser tests: the number of cloud frames and the robot
    // time [s] of the state drawn so far (attributes set only once a frame with them was drawn).
    const d = this.container.dataset;
    if (this.cloudFrames > 0 && d.drawnCloudFrames !== String(this.cloudFrames)) d.drawnCloudFrames = this.cloudFrames;
    if (this.lastTime !== undefined && d.drawnTime !== String(this.lastTime)) d.drawnTime = this.lastTime;
  }

  /// A robot state message (Robot schema).
  setState(s) {
    if (!s || !s.base) return;
    this.dirty = true;
    const pose = s.base.pose;
    if (this.lastTime !== undefined && s.time < this.lastTime) {  // restart / reset: a new world
      this.pathPoints = [];
      this.memory.reset();
      this.drawMemory(s.time);
    }
    this.lastTime = s.time;
    this.robot.setBasePose(pose);
    this.robot.setJoints(s.arm.joints);
    this.robot.setGripper(s.gripper.opening);
    this.lastPose = pose;
    const last = this.pathPoints[this.pathPoints.length - 1];
    if (!last || Math.hypot(last.x - pose.x, last.y - pose.y) > 0.02) {
      this.pathPoints.push(new THREE.Vector3(pose.x, pose.y, 0.005));
      if (this.pathPoints.length > 2000) this.pathPoints.shift();
      this.path.geometry.dispose();
      this.path.geometry = new THREE.BufferGeometry().setFromPoints(this.pathPoints);
    }
  }

  /// Shows or hides a layer: 'cloud', 'memory', 'grasps', 'plan', 'obstacles', 'travel'.
  setLayer(name, visible) {
    if (!this.layers[name]) return;
    this.layers[name].visible = visible;
    this.dirty = true;
  }

  /// The cloud's decimation (every stride-th pixel): sparser clouds are drawn with larger points.
  setCloudStride(stride) {
    this.pointsMaterial.size = Math.min(8, Math.max(2, 1.5 * stride));
    this.dirty = true;
  }

  /// A decoded YBC1 frame (ws_client.decodeCloud).
  setCloud(c) {
    this.dirty = true;
    if (!this.points || c.count > this.capacity) {
      this.capacity = Math.max(c.count, 1024, Math.ceil(this.capacity * 1.5));
      const g = new THREE.BufferGeometry();
      g.setAttribute('position', new THREE.BufferAttribute(new Int16Array(3 * this.capacity), 3));
      g.setAttribute('color', new THREE.BufferAttribute(new Uint8Array(3 * this.capacity), 3, true));
      if (this.points) { this.layers.cloud.remove(this.points); this.points.geometry.dispose(); }
      this.points = new THREE.Points(g, this.pointsMaterial);
      this.points.frustumCulled = false;
      this.points.name = 'cloud';
      this.layers.cloud.add(this.points);
    }
    const g = this.points.geometry;
    g.attributes.position.array.set(c.positions);
    g.attributes.color.array.set(c.colours);
    g.attributes.position.clearUpdateRanges();
    g.attributes.position.addUpdateRange(0, 3 * c.count);
    g.attributes.color.clearUpdateRanges();
    g.attributes.color.addUpdateRange(0, 3 * c.count);
    g.attributes.position.needsUpdate = true;
    g.attributes.color.needsUpdate = true;
    g.setDrawRange(0, c.count);
    this.points.position.set(...c.origin);
    this.points.scale.setScalar(c.scale);
    this.cloudCount = c.count;
    this.cloudFrames += 1;
    this.updateClusters(c);
    this.memory.add(c, c.time);
    this.drawMemory(c.time);
  }

  /// The calibrated colours ({name: filter}): what the remembered map's labels are made of.
  setColours(colours) {
    this.colours = colours || {};
    this.labelsAt = -1e9;
    this.dirty = true;
  }

  /// The remembered map as of robot time `now`, and its labels (at most once a second).
  drawMemory(now) {
    const { pos, col, count } = this.memory.points(now);
    const g = new THREE.BufferGeometry();
    g.setAttribute('position', new THREE.BufferAttribute(pos, 3));
    g.setAttribute('color', new THREE.BufferAttribute(col, 3));
    this.memoryPoints.geometry.dispose();
    this.memoryPoints.geometry = g;
    this.memoryPoints.visible = count > 0;
    this.container.dataset.memoryVoxels = count;
    this.dirty = true;
    if (now - this.labelsAt < 1 && now >= this.labelsAt) return;
    this.labelsAt = now;
    clearGroup(this.labels);
    this.labelData = [];
    const task = this.task && this.task.status === 'running' ? this.task : null;
    const prefer = task ? [task.object_colour, task.release_colour] : [];
    for (const c of this.memory.clusters(this.colours, now, 3, prefer).slice(0, 24)) {
      const role = task && c.name === task.object_colour ? ' · object'
                 : task && c.name === task.release_colour ? ' · release surface' : '';
      const text = c.name + role;
      const sprite = textSprite(text, filterSwatch(this.colours[c.name]));
      const at = [c.centroid[0], c.centroid[1], c.top + 0.06];
      sprite.position.set(...at);
      sprite.userData = { text, name: c.name };
      this.labels.add(sprite);
      this.labelData.push({ text, name: c.name, position: at, voxels: c.voxels });
    }
    this.container.dataset.labels = this.labelData.map((l) => l.text).join(',');
  }

  /// Screen position (client px) of a point in W, or null when it is behind the camera.
  toClient(p) {
    const v = new THREE.Vector3(...p).project(this.camera);
    if (v.z > 1) return null;
    const r = this.renderer.domElement.getBoundingClientRect();
    return [r.left + (v.x + 1) / 2 * r.width, r.top + (1 - v.y) / 2 * r.height];
  }

  /// The grasp outline nearest the click (within 14 px of its TCP or of its palm) → the info box.
  pick(x, y) {
    let best = null, bestD = 14;
    const outlines = [...this.candidates.children, this.grasp].filter((o) => o.visible && o.userData.spec);
    if (!this.layers.grasps.visible) outlines.length = 0;
    for (const o of outlines) {
      for (const local of [[0, 0, 0], [-0.045, 0, 0]]) {
        const at = this.toClient(o.localToWorld(new THREE.Vector3(...local)).toArray());
        const d = at ? Math.hypot(at[0] - x, at[1] - y) : Infinity;
        if (d < bestD || (d === bestD && o === this.grasp)) { best = o; bestD = d; }
      }
    }
    if (this.selected && this.selected !== this.grasp) this.selected.material.color.set(this.selected.userData.colour);
    this.selected = best;
    if (!best) { this.info.hidden = true; this.dirty = true; return; }
    if (best !== this.grasp) best.material.color.set(0xffffff);
    const g = best.userData.spec;
    const a = g.approach || [0, 0, -1];
    const down = Math.asin(Math.max(-1, Math.min(1, -a[2] / Math.hypot(...a)))) * 180 / Math.PI;
    const from = down > 60 ? 'from above' : down > 15 ? 'inclined' : 'from the side';
    const title = best === this.grasp ? 'Chosen grasp' : `Grasp candidate ${best.userData.index + 1} of ${this.candidates.children.length}`;
    const rows = [
      ['score', g.score !== undefined ? g.score.toFixed(1) : '—'],
      ['opening', g.opening !== undefined ? `${(100 * g.opening).toFixed(1)} cm` : '—'],
      ['approach', `${from}, ${down.toFixed(0)}° below horizontal`],
      ['feasible', g.feasible === undefined ? 'yes (chosen)' : g.feasible ? 'yes' : 'no: the robot cannot reach it'],
      ['at', g.position.map((v) => v.toFixed(3)).join(', ') + ' m'],
    ];
    this.info.replaceChildren();
    const h = document.createElement('strong');
    h.textContent = title;
    const close = document.createElement('button');
    close.type = 'button'; close.textContent = '×';
    close.setAttribute('aria-label', 'Close');
    close.addEventListener('click', () => this.pick(-1e6, -1e6));
    const dl = document.createElement('dl');
    for (const [k, v] of rows) {
      const dt = document.createElement('dt'); dt.textContent = k;
      const dd = document.createElement('dd'); dd.textContent = v; dd.dataset.key = k;
      dl.append(dt, dd);
    }
    this.info.append(h, close, dl);
    this.info.dataset.score = g.score ?? '';
    this.info.dataset.opening = g.opening ?? '';
    this.info.dataset.index = best === this.grasp ? 'chosen' : best.userData.index;
    this.info.hidden = false;
    this.dirty = true;
  }

  /// Points of the current task's object (green) and release surface (blue), from its filters.
  updateClusters(c) {
    if (!this.filters) { this.cluster.visible = false; return; }
    const pos = [], col = [];
    const hsl = [0, 0, 0];
    for (let i = 0; i < c.count; i += 1) {
      rgbToHsl(c.colours[3 * i], c.colours[3 * i + 1], c.colours[3 * i + 2], hsl);
      let k = -1;
      if (this.filters.object && hslPasses(this.filters.object, hsl)) k = 0;
      else if (this.filters.release && hslPasses(this.filters.release, hsl)) k = 1;
      if (k < 0) continue;
      pos.push(c.origin[0] + c.scale * c.positions[3 * i], c.origin[1] + c.scale * c.positions[3 * i + 1],
               c.origin[2] + c.scale * c.positions[3 * i + 2]);
      col.push(...(k === 0 ? [0.3, 1, 0.4] : [0.35, 0.65, 1]));
    }
    const g = new THREE.BufferGeometry();
    g.setAttribute('position', new THREE.Float32BufferAttribute(pos, 3));
    g.setAttribute('color', new THREE.Float32BufferAttribute(col, 3));
    this.cluster.geometry.dispose();
    this.cluster.geometry = g;
    this.cluster.visible = pos.length > 0;
  }

  /// The current task (Task schema) and the filters of its colours, or null.
  setTask(task, filters) {
    this.dirty = true;
    this.task = task;
    // A task that is not running has no plan: whatever was drawn of it goes (the stream's
    // inactive plan may be lost in a restart).
    if (!task || task.status !== 'running') this.setPlan(null);
    this.filters = task && task.status === 'running' ? filters : null;
    const r = (task && task.result) || {};
    this.placeOutline(this.grasp, r.chosen_grasp && r.chosen_grasp.position, r.chosen_grasp);
    this.grasp.userData.spec = r.chosen_grasp && r.chosen_grasp.position ? r.chosen_grasp : null;
    const tcp = r.placing_pose && r.placing_pose.tcp;
    this.placeOutline(this.place, tcp && tcp.position, tcp);
    clearGroup(this.goals);
    for (const [base, color] of [[r.chosen_grasp && r.chosen_grasp.base, 0x39d353], [r.place_base, 0x58a6ff]]) {
      if (base && base.x !== undefined) addStand(this.goals, base, color);
    }
    // The candidates (the chosen one is drawn over them in green), once per new list.
    const list = (task && task.status === 'running' && r.grasp_candidates) || [];
    const key = JSON.stringify(list.map((g) => g.position));
    if (key !== this.candidatesKey) {
      this.candidatesKey = key;
      clearGroup(this.candidates);
      if (this.selected && this.selected !== this.grasp) { this.selected = null; this.info.hidden = true; }
      list.forEach((g, index) => {
        const colour = g.feasible ? 0xd29922 : 0x6e7681;
        const line = gripperOutline(colour);
        this.placeOutline(line, g.position, g);
        line.userData = { spec: g, index, colour };
        this.candidates.add(line);
      });
    }
  }

  /// A `plan` stream message (what the running task plans and perceives), or inactive.
  setPlan(p) {
    this.dirty = true;
    this.plan = p && p.active ? p : null;
    clearGroup(this.baseGoal);
    clearGroup(this.search);
    if (!this.plan) {
      this.plannedPath.visible = this.obstacles.visible = this.graspObstacles.visible = false;
      return;
    }
    const path = (p.base_path || []).map(([x, y]) => new THREE.Vector3(x, y, 0.012));
    this.plannedPath.geometry.dispose();
    this.plannedPath.geometry = new THREE.BufferGeometry().setFromPoints(path);
    this.plannedPath.computeLineDistances();
    this.plannedPath.visible = path.length >= 2;
    if (p.base_goal) addStand(this.baseGoal, p.base_goal, 0x56d4dd);
    // The search: a dashed ring of the floor each full turn looked over (0.6–2.2 m), a dot at
    // each vantage point (a ring where one was given up), and a marker per remembered sighting (its opacity the confidence).
    for (const [x, y] of p.looked_from || []) {
      const ring = new THREE.Mesh(new THREE.RingGeometry(2.18, 2.2, 64),
                                  new THREE.MeshBasicMaterial({ color: 0x8b949e, side: THREE.DoubleSide, transparent: true, opacity: 0.5 }));
      ring.position.set(x, y, 0.003);
      this.search.add(ring);
    }
    for (const [x, y] of p.vantages || []) {
      const dot = new THREE.Mesh(new THREE.CircleGeometry(0.05, 16), new THREE.MeshBasicMaterial({ color: 0xd29922 }));
      dot.position.set(x, y, 0.005);
      this.search.add(dot);
    }
    for (const [x, y] of p.given_up || []) {  // chosen and given up on: a hollow ring
      const ring = new THREE.Mesh(new THREE.RingGeometry(0.035, 0.05, 16),
                                  new THREE.MeshBasicMaterial({ color: 0xd29922, side: THREE.DoubleSide, transparent: true, opacity: 0.6 }));
      ring.position.set(x, y, 0.005);
      this.search.add(ring);
    }
    for (const m of p.memory || []) {
      const marker = new THREE.Mesh(new THREE.OctahedronGeometry(m.what === 'object' ? 0.04 : 0.08),
                                    new THREE.MeshBasicMaterial({ color: m.what === 'object' ? 0x39d353 : 0x58a6ff,
                                                                  transparent: true, opacity: Math.max(0.15, m.confidence) }));
      marker.position.set(m.position[0], m.position[1], m.position[2] + 0.1);
      this.search.add(marker);
    }
    const pos = [], col = [];
    for (const [x, y, age] of p.obstacles || []) {
      const f = Math.max(0.25, 1 - age / 30);  // remembered for 30 s (map_ttl)
      pos.push(x, y, 0.02);
      col.push(f, 0.2 * f, 0.2 * f);
    }
    setPoints(this.obstacles, pos, col);
    setPoints(this.graspObstacles, (p.grasp_obstacles || []).flat(), null);
  }

  placeOutline(line, position, spec) {
    if (!position) { line.visible = false; return; }
    line.position.set(...position);
    const m = new THREE.Matrix4();
    if (spec.approach && spec.closing) {
      const x = new THREE.Vector3(...spec.approach).normalize();
      const y = new THREE.Vector3(...spec.closing).normalize();
      const z = new THREE.Vector3().crossVectors(x, y).normalize();
      m.makeBasis(x, y, z);
    } else if (spec.rotation) {
      const R = spec.rotation;  // rows; the gripper approach is its z axis, closing its y axis
      const zAxis = new THREE.Vector3(R[0][2], R[1][2], R[2][2]);
      const yAxis = new THREE.Vector3(R[0][1], R[1][1], R[2][1]);
      m.makeBasis(zAxis, yAxis, new THREE.Vector3().crossVectors(zAxis, yAxis));
    }
    line.quaternion.setFromRotationMatrix(m);
    line.visible = true;
  }

  /// Fraction of canvas pixels that are not background (tests, diagnostics).
  nonBackgroundPixels() {
    return this.cloudCount;
  }
}
