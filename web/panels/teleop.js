// Teleop: WASD/QE keys and an on-screen joystick with hold-to-move (dead-man) behaviour, gripper,
// arm named poses. While held, the twist goes out at a steady 10 Hz over the stream (REST when the
// stream is down), each command valid TTL_S: a late command or two does not brake the base, and
// the server ramps the base to rest once the last one lapses. A release sends an explicit zero.

const PERIOD_MS = 100;
const TTL_S = 0.5;   // [s] validity of each drive command (the server's bound)
const MAX_WZ = 0.8;  // [rad/s] at full deflection (spec bound 1.0)

export function setupTeleop({ api, notify, store, stream }) {
  const speed = document.getElementById('speed');
  const speedValue = document.getElementById('speed-value');
  const keys = new Set();
  const joy = { x: 0, y: 0, active: false };
  const holds = new Set();
  let timer = null;
  let sending = false;

  speed.addEventListener('input', () => { speedValue.textContent = Number(speed.value).toFixed(2) + ' m/s'; });

  function twist() {
    const v = Number(speed.value);
    let fx = 0, fy = 0, fw = 0;
    if (keys.has('w')) fx += 1;
    if (keys.has('s')) fx -= 1;
    if (keys.has('a')) fy += 1;
    if (keys.has('d')) fy -= 1;
    if (keys.has('q')) fw += 1;
    if (keys.has('e')) fw -= 1;
    for (const h of holds) fw += h;
    if (joy.active) { fx += -joy.y; fy += -joy.x; }
    const n = Math.hypot(fx, fy);
    if (n > 1) { fx /= n; fy /= n; }
    return { vx: fx * v, vy: fy * v, wz: Math.max(-1, Math.min(1, fw)) * MAX_WZ * (v / 0.3) };
  }
  const active = () => keys.size > 0 || joy.active || holds.size > 0;

  // Commanded (what this page sends) and actual (the robot's measured) speed, shown side by side.
  const speeds = document.getElementById('drive-speeds');
  let commanded = { vx: 0, vy: 0, wz: 0 };
  let sent = 0, seq = 0;
  function showCommanded(t) {
    commanded = t;
    speeds.dataset.commanded = Math.hypot(t.vx, t.vy).toFixed(3);
    speeds.dataset.commandedWz = t.wz.toFixed(3);
    render();
  }
  function render() {
    const c = Math.hypot(commanded.vx, commanded.vy), a = Number(speeds.dataset.actual || 0);
    speeds.textContent = `commanded ${c.toFixed(2)} m/s, ${commanded.wz.toFixed(2)} rad/s · actual ${a.toFixed(2)} m/s, ` +
                         `${Number(speeds.dataset.actualWz || 0).toFixed(2)} rad/s`;
  }
  async function send(t) {
    if (document.body.dataset.estop === 'true') {
      if (t.vx || t.vy || t.wz) notify('E-stop latched: release it to drive.');
      showCommanded({ vx: 0, vy: 0, wz: 0 });
      return;
    }
    showCommanded(t);
    sent += 1;
    speeds.dataset.sent = String(sent);
    // The stream first: no request per command, no HTTP queue behind a camera image.
    if (stream && stream.send({ teleop: { ...t, ttl: TTL_S }, id: 'drive-' + (++seq) })) return;
    if (sending) return;
    sending = true;
    try {
      await api.teleop(t.vx, t.vy, t.wz, TTL_S);
    } catch (e) {
      notify('Drive refused: ' + e.message);
    } finally {
      sending = false;
    }
  }
  // A drive command the server refused (on the stream): say why once, stop sending.
  stream?.addEventListener('error', (ev) => {
    if (!String(ev.detail?.id ?? '').startsWith('drive-')) return;
    const err = ev.detail.error || {};
    const why = err.details?.condition === 'estop' ? 'the e-stop is latched; release it first'
      : err.details?.condition === 'task_running' ? 'a task is running; cancel it to drive'
      : err.details?.condition === 'lease_held' ? 'another client is driving'
      : ev.detail.status === 403 ? 'this token is read-only (viewer)' : err.message;
    notify('Drive refused: ' + why);
  });
  function update() {
    if (active()) {
      if (!timer) {
        send(twist());
        timer = setInterval(() => send(twist()), PERIOD_MS);
      }
    } else if (timer) {
      clearInterval(timer);
      timer = null;
      sending = false;
      send({ vx: 0, vy: 0, wz: 0 });
    }
  }
  /// The measured base velocity of a state message (B in B).
  function showState(s) {
    const v = s.base.velocity;
    speeds.dataset.actual = Math.hypot(v.vx, v.vy).toFixed(3);
    speeds.dataset.actualWz = v.wz.toFixed(3);
    render();
  }
  function releaseAll() {
    keys.clear(); holds.clear(); joy.active = false;
    document.querySelectorAll('.hold.active').forEach((b) => b.classList.remove('active'));
    resetKnob();
    update();
  }

  const typing = (el) => el && (el.tagName === 'INPUT' && el.type === 'text' || el.tagName === 'SELECT' || el.tagName === 'TEXTAREA');
  window.addEventListener('keydown', (ev) => {
    const k = ev.key.toLowerCase();
    if (!'wasdqe'.includes(k) || k.length !== 1 || typing(document.activeElement) || ev.ctrlKey || ev.metaKey || ev.altKey) return;
    ev.preventDefault();
    keys.add(k);
    update();
  });
  window.addEventListener('keyup', (ev) => { keys.delete(ev.key.toLowerCase()); update(); });
  window.addEventListener('blur', releaseAll);
  document.addEventListener('visibilitychange', () => { if (document.hidden) releaseAll(); });

  // Joystick: hold and drag; letting go (or losing the pointer) stops.
  const pad = document.getElementById('joystick');
  const knob = pad.querySelector('.knob');
  function resetKnob() { knob.style.transform = ''; pad.classList.remove('active'); }
  function move(ev) {
    const r = pad.getBoundingClientRect();
    const rad = r.width / 2;
    let dx = (ev.clientX - r.left - rad) / rad, dy = (ev.clientY - r.top - rad) / rad;
    const n = Math.hypot(dx, dy);
    if (n > 1) { dx /= n; dy /= n; }
    joy.x = Math.abs(dx) < 0.12 ? 0 : dx;
    joy.y = Math.abs(dy) < 0.12 ? 0 : dy;
    knob.style.transform = `translate(${dx * rad * 0.7}px, ${dy * rad * 0.7}px)`;
  }
  pad.addEventListener('pointerdown', (ev) => {
    pad.setPointerCapture(ev.pointerId);
    joy.active = true;
    pad.classList.add('active');
    move(ev);
    update();
  });
  pad.addEventListener('pointermove', (ev) => { if (joy.active) move(ev); });
  for (const type of ['pointerup', 'pointercancel', 'lostpointercapture']) {
    pad.addEventListener(type, () => { if (joy.active) { joy.active = false; resetKnob(); update(); } });
  }
  for (const b of document.querySelectorAll('.hold')) {
    const dir = Number(b.dataset.wz);
    b.addEventListener('pointerdown', (ev) => { b.setPointerCapture(ev.pointerId); holds.add(dir); b.classList.add('active'); update(); });
    for (const type of ['pointerup', 'pointercancel', 'lostpointercapture']) {
      b.addEventListener(type, () => { holds.delete(dir); b.classList.remove('active'); update(); });
    }
  }

  for (const b of document.querySelectorAll('[data-gripper]')) {
    b.addEventListener('click', async () => {
      try { await api.gripper(b.dataset.gripper); } catch (e) { notify('Gripper: ' + e.message); }
    });
  }
  for (const b of document.querySelectorAll('[data-arm]')) {
    b.addEventListener('click', async () => {
      try { await api.armNamed(b.dataset.arm); } catch (e) { notify('Arm: ' + e.message); }
    });
  }
  return { releaseAll, showState };
}

/// Joint and gripper readout (degrees only here, in display code).
export function showJoints(state) {
  const deg = (r) => (r * 180 / Math.PI).toFixed(1) + '°';
  document.getElementById('joints').textContent = 'joints ' + state.arm.joints.map(deg).join('  ');
  const g = state.gripper;
  document.getElementById('gripper-info').textContent =
    `opening ${(g.opening * 1000).toFixed(1)} mm${g.holding ? ', holding' : ''}`;
}
