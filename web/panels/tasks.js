// Tasks: pick the object and release colours from the calibrated list, submit, the queue, the
// 12 steps with the current one highlighted and the time spent in each, result or failure
// reason, cancel; history (persisted by the server). Also the text command box.
import { parseCommand } from '../command_parser.js';

const label = (name) => name.replace(/_/g, ' ');
const ended = (t) => ['succeeded', 'failed', 'cancelled'].includes(t.status);

export function setupTasks({ api, notify, store, onTask, onResume }) {
  const objectSel = document.getElementById('task-object');
  const releaseSel = document.getElementById('task-release');
  const title = document.getElementById('task-title');
  const status = document.getElementById('task-status');
  const cancel = document.getElementById('task-cancel');
  const steps = document.getElementById('task-steps');
  const outcome = document.getElementById('task-outcome');
  const history = document.getElementById('task-history');
  const feedback = document.getElementById('command-feedback');
  const tasks = new Map();
  let shown = null;  // id of the task shown in detail
  let pinned = false;  // the user clicked a history entry
  let queue = 'running';  // 'paused' after an e-stop release, until someone resumes it
  const resume = document.getElementById('task-resume');
  const box = document.getElementById('task-current');
  resume.addEventListener('click', async () => {
    resume.disabled = true;
    try { await onResume(); } finally { resume.disabled = false; }
  });

  status.hidden = true;
  // The chart's steps as the server declares them (GET /api/v1/tasks: steps).
  let stepNames = [];
  function setSteps(list) {
    if (!Array.isArray(list) || list.map((s) => s.name).join() === stepNames.join()) return;
    stepNames = list.map((s) => s.name);
    steps.replaceChildren(...list.map((s) => {
      const li = document.createElement('li');
      li.dataset.step = s.step;
      li.title = s.summary || '';
      const name = document.createElement('span');
      name.textContent = `${s.step}. ${label(s.name)}`;
      const dur = document.createElement('span');
      dur.className = 'dur';
      li.append(name, dur);
      return li;
    }));
  }

  store.onColours = () => {
    const names = Object.keys(store.colours).sort();
    for (const [sel, def] of [[objectSel, 'green'], [releaseSel, 'blue']]) {
      const keep = sel.value || def;
      sel.replaceChildren(...names.map((n) => new Option(n, n)));
      sel.value = names.includes(keep) ? keep : names[0] || '';
    }
  };

  function current() {
    const all = [...tasks.values()];
    return all.find((t) => t.status === 'running') || all.find((t) => t.status === 'queued') || all[all.length - 1] || null;
  }

  function render() {
    const byId = [...tasks.values()].sort((a, b) => Number(b.id) - Number(a.id));
    history.replaceChildren(...byId.slice(0, 50).map((t) => {
      const li = document.createElement('li');
      li.dataset.id = t.id;
      const paused = t.status === 'queued' && queue === 'paused';
      li.innerHTML = `<span>#${t.id}</span><span>${t.object_colour} → ${t.release_colour}</span>` +
        `<span class="st-${paused ? 'paused' : t.status}">${paused ? 'paused' : t.status}</span>`;
      li.dataset.status = paused ? 'paused' : t.status;
      li.tabIndex = 0;
      li.addEventListener('click', () => { pinned = true; shown = t.id; render(); });
      return li;
    }));
    if (!pinned || !tasks.has(shown)) shown = current()?.id ?? null;
    const t = tasks.get(shown);
    onTask(t && !ended(t) ? t : current());
    const waiting = [...tasks.values()].filter((o) => o.status === 'queued').length;
    box.dataset.queue = queue;
    resume.hidden = !(queue === 'paused' && waiting > 0);
    if (!t) return;
    title.textContent = `#${t.id}: pick ${t.object_colour}, put on ${t.release_colour}`;
    status.hidden = false;
    const paused = t.status === 'queued' && queue === 'paused';
    status.textContent = paused ? 'queued · paused' : t.status;
    status.className = 'badge st-' + (paused ? 'paused' : t.status);
    status.dataset.status = t.status;
    cancel.hidden = ended(t);
    steps.dataset.step = t.step;
    const durations = (t.result && t.result.step_durations) || {};
    for (const li of steps.children) {
      const i = Number(li.dataset.step);
      li.className = '';
      if (i < t.step || (i === t.step && t.status === 'succeeded')) li.classList.add('done');
      if (i === t.step && (t.status === 'running' || t.status === 'queued')) li.classList.add('current');
      if (i === t.step && (t.status === 'failed' || t.status === 'cancelled')) li.classList.add('failed');
      if (i === t.step) li.setAttribute('aria-current', 'step'); else li.removeAttribute('aria-current');
      const d = durations[stepNames[i]];
      li.querySelector('.dur').textContent = d ? d.toFixed(1) + ' s' : '';
    }
    outcome.className = 'outcome ' + t.status;
    const r = t.result || {};
    if (t.status === 'succeeded') {
      outcome.textContent = `Succeeded in ${(r.duration ?? 0).toFixed(1)} s (simulated), base travel ${(r.base_travel ?? 0).toFixed(2)} m` +
        (r.admissible_grasps !== undefined ? `, ${r.admissible_grasps} admissible grasps.` : '.');
    } else if (t.status === 'failed' || t.status === 'cancelled') {
      outcome.textContent = `${t.status === 'failed' ? 'Failed' : 'Cancelled'} at step ${t.step} (${label(t.step_name)})` +
        (t.error ? `: ${t.error.message}` : '.');
    } else if (t.status === 'queued' && queue === 'paused') {
      outcome.textContent = 'Paused: after the emergency stop the queue waits for you. ' +
        (waiting === 1 ? 'This task starts' : `These ${waiting} tasks run one after another`) + ' once you press "Resume".';
    } else if (t.status === 'queued') {
      const ahead = [...tasks.values()].filter((o) => !ended(o) && Number(o.id) < Number(t.id)).length;
      outcome.textContent = `Queued${ahead ? `, ${ahead} ahead` : ''}.`;
    } else {
      const last = t.events && t.events[t.events.length - 1];
      // While searching: where it has looked so far, against the exploration's bounds.
      const sr = r.search;
      const looking = (t.step === 1 || t.step === 7) && sr && (sr.looked_from?.length || sr.vantages?.length);
      const where = looking ? ` (looked from ${sr.looked_from.length} place${sr.looked_from.length === 1 ? '' : 's'}, ` +
        `${sr.vantages.length} of at most ${sr.bounds.vantages} vantage points, ${sr.explore_distance.toFixed(1)} m explored)` : '';
      outcome.textContent = t.cancel_requested ? 'Cancelling…' : last ? last.message + where : 'Running…';
    }
  }

  // A task only moves forward: queued, running, then ended, its events growing. Answers cross on
  // the wire (a poll sent before the stream's final message can arrive after it), so an update
  // older than what is shown is dropped instead of taking the view back to a running step.
  const rank = (t) => (ended(t) ? 2 : t.status === 'running' ? 1 : 0);
  const older = (n, o) => !!o && (rank(n) < rank(o) ||
    (rank(n) === rank(o) && (n.events?.length ?? 0) < (o.events?.length ?? 0)));

  function update(t) {
    if (!t || t.id === undefined || older(t, tasks.get(t.id))) return;
    tasks.set(t.id, t);
    render();
  }

  async function reload() {
    try {
      const list = await api.tasks();
      setSteps(list.steps);
      const known = new Map(tasks);
      tasks.clear();
      for (const t of list.tasks) {
        const o = known.get(t.id);
        tasks.set(t.id, older(t, o) ? o : t);
      }
      render();
    } catch (e) {
      if (e.status !== 0) notify('Tasks: ' + e.message);
    }
  }

  async function submit(object, release) {
    try {
      const t = await api.createTask(object, release);
      pinned = false;
      update(t);
      return t;
    } catch (e) {
      notify('Task refused: ' + e.message);
      return null;
    }
  }

  document.getElementById('task-form').addEventListener('submit', (ev) => {
    ev.preventDefault();
    if (!objectSel.value || !releaseSel.value) { notify('Calibrate two colours first.'); return; }
    submit(objectSel.value, releaseSel.value);
  });
  cancel.addEventListener('click', async () => {
    if (shown === null) return;
    try { update(await api.cancelTask(shown)); } catch (e) { notify('Cancel: ' + e.message); }
  });
  document.getElementById('command-form').addEventListener('submit', async (ev) => {
    ev.preventDefault();
    const text = document.getElementById('command').value;
    const parsed = parseCommand(text, Object.keys(store.colours));
    feedback.className = 'feedback ' + (parsed.ok ? 'ok' : 'error');
    if (!parsed.ok) { feedback.textContent = parsed.message; return; }
    feedback.textContent = `Understood: pick the ${parsed.object_colour} object, put it on the ${parsed.release_colour} one.`;
    const t = await submit(parsed.object_colour, parsed.release_colour);
    if (t) feedback.textContent += ` Task #${t.id} queued.`;
    else feedback.className = 'feedback error';
  });

  // Tasks that have not ended are also polled, so the view advances even if the stream's task
  // topic is late or missing.
  let polling = false;
  setInterval(async () => {
    if (polling || !store.online) return;
    const open = [...tasks.values()].filter((t) => !ended(t));
    if (open.length === 0) return;
    polling = true;
    try {
      for (const t of open) update(await api.get('/tasks/' + encodeURIComponent(t.id)));
    } catch { /* the stream status shows connection problems */ }
    polling = false;
  }, 500);

  /// The queue's state from a state message or an answer ('running' | 'paused').
  function setQueue(q) {
    const next = q === 'paused' ? 'paused' : 'running';
    if (next === queue) return;
    queue = next;
    render();
  }

  return { update, reload, setQueue };
}
