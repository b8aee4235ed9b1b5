// Status bar (connection, robot mode, time), messages where the user looks, and the e-stop.

const LOG_KEY = 'youbot.events';
const LOG_MAX = 200;

/// The event log: what happened, newest first, kept in localStorage (it survives a reload and a
/// reconnect; the last LOG_MAX entries). @returns log(text, kind = 'info'|'error'|'task'|'safety').
export function createEventLog(list, storage = window.localStorage) {
  let entries = [];
  try { entries = JSON.parse(storage.getItem(LOG_KEY) || '[]'); } catch { entries = []; }
  const item = (e) => {
    const li = document.createElement('li');
    li.className = 'ev-' + e.kind;
    const t = document.createElement('time');
    t.dateTime = new Date(e.at).toISOString();
    t.textContent = new Date(e.at).toLocaleTimeString([], { hour: '2-digit', minute: '2-digit', second: '2-digit' });
    li.append(t, document.createTextNode(' ' + e.text));
    return li;
  };
  list.replaceChildren(...entries.slice().reverse().map(item));
  const log = (text, kind = 'info') => {
    const last = entries[entries.length - 1];
    if (last && last.text === text && Date.now() - last.at < 3000) return;  // no repeats
    const e = { at: Date.now(), text, kind };
    entries.push(e);
    if (entries.length > LOG_MAX) entries = entries.slice(-LOG_MAX);
    try { storage.setItem(LOG_KEY, JSON.stringify(entries)); } catch { /* full or private: the page still shows it */ }
    list.prepend(item(e));
    while (list.children.length > LOG_MAX) list.lastChild.remove();
  };
  log.clear = () => { entries = []; storage.removeItem(LOG_KEY); list.replaceChildren(); };
  return log;
}

export function createMessages(box, log = () => {}) {
  const recent = new Map();
  return function notify(text, kind = 'error', ms = 6000) {
    const now = Date.now();
    if (recent.get(text) > now - 3000) return;  // the same message at most every 3 s
    recent.set(text, now);
    log(text, kind === 'error' ? 'error' : 'info');
    const div = document.createElement('div');
    div.className = 'msg ' + kind;
    div.textContent = text;
    box.appendChild(div);
    while (box.children.length > 4) box.firstChild.remove();
    setTimeout(() => div.remove(), ms);
  };
}

export function setupStatus({ stream, notify }) {
  const conn = document.getElementById('conn');
  const labels = { connecting: 'connecting…', online: 'online', reconnecting: 'reconnecting…',
                   offline: 'offline', unauthorized: 'token refused' };
  let wasOnline = false;
  let countdown = null;
  stream.addEventListener('status', (ev) => {
    const { status, retryIn } = ev.detail;
    clearInterval(countdown);
    conn.className = 'badge conn-' + status;
    conn.dataset.state = status;
    conn.textContent = labels[status] || status;
    if (status === 'offline' && retryIn !== undefined) {
      const until = Date.now() + retryIn;
      const tick = () => { conn.textContent = `offline, retry in ${Math.max(0, (until - Date.now()) / 1000).toFixed(0)} s`; };
      tick();
      countdown = setInterval(tick, 500);
      if (wasOnline) notify('Connection to the server lost; reconnecting by itself.', 'info');
      wasOnline = false;
    }
    if (status === 'online') {
      if (conn.dataset.everOnline) notify('Reconnected.', 'info', 2500);
      conn.dataset.everOnline = '1';
      wasOnline = true;
    }
    if (status === 'unauthorized') notify('The server refused the token: open the start URL the server printed.');
  });
}

export function setupEstop({ api, notify, onQueue = () => {} }) {
  const button = document.getElementById('estop');
  const release = document.getElementById('estop-release');
  const banner = document.getElementById('estop-banner');
  let engagedAt = 0;  // a click engages at once; stale state messages must not undo that
  const show = (latched, fromState = false) => {
    if (fromState && !latched && Date.now() - engagedAt < 3000) return;
    if (fromState && latched) engagedAt = 0;
    button.classList.toggle('latched', latched);
    button.textContent = latched ? 'STOPPED' : 'STOP';
    button.setAttribute('aria-pressed', String(latched));
    release.hidden = !latched;
    banner.hidden = !latched;
    document.body.dataset.estop = String(latched);
  };
  button.addEventListener('click', async () => {
    engagedAt = Date.now();
    show(true);  // engage first, ask later: the click must stop the robot
    try {
      const r = await api.engageEstop();
      show(r.estop);
    } catch (e) {
      notify('E-stop request failed: ' + e.message + '. Use the robot\'s hardware stop!');
    }
  });
  // After a release the queue stays paused until the operator resumes it (a release never
  // starts motion by itself).
  const resume = document.getElementById('queue-resume');
  const queueBanner = document.getElementById('queue-banner');
  const showQueue = (queue, latched) => {
    const paused = queue === 'paused';
    resume.hidden = !paused || latched;
    queueBanner.hidden = !paused || latched;
    document.body.dataset.queue = paused ? 'paused' : 'running';
    onQueue(paused ? 'paused' : 'running');
  };
  release.addEventListener('click', async () => {
    try {
      const r = await api.releaseEstop();
      engagedAt = 0;
      show(r.estop);
      showQueue(r.queue ?? 'paused', r.estop);
      notify('E-stop released; motion does not resume by itself. Queued tasks wait for "Resume tasks".', 'info', 4000);
    } catch (e) {
      notify('Could not release the e-stop: ' + e.message);
    }
  });
  resume.addEventListener('click', async () => {
    try {
      const r = await api.resumeTasks();
      showQueue(r.queue, false);
    } catch (e) {
      notify('Could not resume the task queue: ' + e.message);
    }
  });
  return { show, showQueue };
}
