// Dashboard entry point: token from the start URL, REST client, stream, and the panels.
import { ApiClient, takeToken, clientId } from './api_client.js';
import { StreamClient } from './ws_client.js';
import { createMessages, createEventLog, setupStatus, setupEstop } from './panels/status.js';
import { setupTeleop, showJoints } from './panels/teleop.js';
import { setupColours } from './panels/colours.js';
import { setupTasks } from './panels/tasks.js';

const log = createEventLog(document.getElementById('event-log'));
document.getElementById('log-clear').addEventListener('click', () => log.clear());
const notify = createMessages(document.getElementById('messages'), log);
const token = takeToken();
const api = new ApiClient(token, clientId());
const store = { colours: {}, online: false, state: null, onColours: () => {} };

if (!token) {
  notify('No token: open the start URL the server printed (http://HOST:PORT/?token=…).', 'error', 600000);
}

let view = null;
const viewBox = document.getElementById('view3d');
const cloudInfo = document.getElementById('cloud-info');
try {
  const { View3d } = await import('./panels/view3d.js');
  view = new View3d(viewBox, { followCheckbox: document.getElementById('follow') });
} catch (e) {
  viewBox.textContent = '3-D view unavailable in this browser (WebGL): ' + e.message;
}

// The cloud's rate and density (server-side decimation for this page): 2 Hz, every 4th pixel by
// default (about 130 kB/s for an idle dashboard, web/README.md); the choice is kept per browser.
const cloudRate = document.getElementById('cloud-rate');
const cloudDensity = document.getElementById('cloud-density');
for (const [sel, key] of [[cloudRate, 'youbot.cloud_hz'], [cloudDensity, 'youbot.cloud_stride']]) {
  const kept = localStorage.getItem(key);
  if (kept && [...sel.options].some((o) => o.value === kept)) sel.value = kept;
}
const cloudChoice = () => ({ cloud_hz: Number(cloudRate.value), cloud_stride: Number(cloudDensity.value) });
const stream = new StreamClient(token, { subscribe: ['state', 'tasks', 'cloud'], ...cloudChoice() }, window, clientId());
for (const [sel, key] of [[cloudRate, 'youbot.cloud_hz'], [cloudDensity, 'youbot.cloud_stride']]) {
  sel.addEventListener('change', () => {
    localStorage.setItem(key, sel.value);
    Object.assign(stream.subscription, cloudChoice());
    stream.send(cloudChoice());
    view?.setCloudStride(Number(cloudDensity.value));
  });
}
view?.setCloudStride(Number(cloudDensity.value));
const estop = setupEstop({ api, notify, onQueue: (q) => tasks.setQueue(q) });  // called only after setup
const teleop = setupTeleop({ api, notify, store, stream });
const colours = setupColours({ api, notify, store });
const tasks = setupTasks({
  api, notify, store, log,
  onResume: async () => {
    try {
      const r = await api.resumeTasks();
      estop.showQueue(r.queue, false);
      tasks.setQueue(r.queue);
    } catch (e) { notify('Could not resume the task queue: ' + e.message); }
  },
  onTask: (t) => view?.setTask(t, t ? { object: store.colours[t.object_colour], release: store.colours[t.release_colour] } : null),
});

// The remembered map's labels are the calibrated colours.
const tasksOnColours = store.onColours;
store.onColours = () => { tasksOnColours(); view?.setColours(store.colours); };

setupStatus({ stream, notify });

const modeBadge = document.getElementById('mode');
const timeBadge = document.getElementById('robot-time');
let lastStateAt = 0;
let lastEstop = null, lastFault = null;
function onState(s) {
  if (lastEstop !== null && s.estop !== lastEstop) {
    log(s.estop ? 'Emergency stop engaged: all motion stopped.' : 'Emergency stop released; nothing moves until you drive or resume tasks.', 'safety');
  }
  lastEstop = s.estop;
  const fault = s.fault ? s.fault.message : null;
  if (fault !== lastFault && fault) log('Robot fault: ' + fault, 'error');
  lastFault = fault;
  store.state = s;
  modeBadge.textContent = 'mode: ' + s.mode;
  modeBadge.dataset.mode = s.mode;
  timeBadge.textContent = `t = ${s.time.toFixed(1)} s`;
  estop.show(s.estop, true);
  estop.showQueue(s.queue, s.estop);
  tasks.setQueue(s.queue);
  if (s.fault) notify('Robot fault: ' + s.fault.message);
  const now = performance.now();
  if (now - lastStateAt > 200) { showJoints(s); teleop.showState(s); lastStateAt = now; }
  view?.setState(s);
}

let frames = 0, frameWindow = performance.now();
stream.addEventListener('state', (ev) => onState(ev.detail));
stream.addEventListener('task', (ev) => tasks.update(ev.detail.task));
stream.addEventListener('plan', (ev) => view?.setPlan(ev.detail));
stream.addEventListener('cloud', (ev) => {
  view?.setCloud(ev.detail);
  frames += 1;
  const now = performance.now();
  if (now - frameWindow > 1000) {
    cloudInfo.textContent = `${ev.detail.count} points, ${(frames * 1000 / (now - frameWindow)).toFixed(1)} frames/s`;
    frames = 0; frameWindow = now;
  }
});
stream.addEventListener('error', (ev) => {
  if (String(ev.detail?.id ?? '').startsWith('drive-')) return;  // the drive panel says why
  notify('Stream: ' + (ev.detail?.error?.message || 'error'));
});
stream.addEventListener('open', () => {
  store.online = true;
  view?.setPlan(null);  // a plan drawn before the drop may be over (a restart sends no end)
  // Resynchronise what may have changed while disconnected (e.g. the server restarted).
  colours.reloadColours();
  tasks.reload();
});
// A short drop (a reconnect within 3 s) leaves the page as it is; a longer one dims it, so that
// nobody trusts stale numbers.
let staleTimer = null;
stream.addEventListener('status', (ev) => {
  store.online = ev.detail.status === 'online';
  document.body.dataset.conn = ev.detail.status;
  if (!store.online) teleop.releaseAll();
  if (store.online) {
    clearTimeout(staleTimer);
    staleTimer = null;
    document.body.dataset.stale = 'false';
  } else if (!staleTimer && document.body.dataset.stale !== 'true') {
    staleTimer = setTimeout(() => { document.body.dataset.stale = 'true'; }, 3000);
  }
});
document.addEventListener('visibilitychange', () => { if (!document.hidden) stream.retryNow(); });
if (token) stream.connect();

// The 3-D view's layers (legend checkboxes), kept per browser.
for (const box of document.querySelectorAll('.legend input[data-layer]')) {
  const key = 'youbot.layer.' + box.dataset.layer;
  if (localStorage.getItem(key) === 'off') box.checked = false;
  view?.setLayer(box.dataset.layer, box.checked);
  box.addEventListener('change', () => {
    localStorage.setItem(key, box.checked ? 'on' : 'off');
    view?.setLayer(box.dataset.layer, box.checked);
  });
}

// A placeholder that fits a phone's text box.
if (window.matchMedia('(max-width: 600px)').matches) {
  document.getElementById('command').placeholder = 'pick green, put on blue';
}

// For diagnostics and the browser tests.
window.dashboard = { api, stream, store, view };
