// Tasks: pick the object and release colours from the calibrated list, submit, the queue, the
// 12 steps with the current one highlighted and the time spent in each, result or failure
// reason, cancel; history (persisted by the server). Also the text command box.
import { parseCommand } from '../command_parser.js';
import { stepText, failureText, stepCount } from '../status_text.js';

const ended = (t) => ['succeeded', 'failed', 'cancelled'].includes(t.status);

export function setupTasks({ api, notify, store, onTask, onResume, log = () => {} }) {
  const objectSel = document.getElementById('task-object');
  const releaseSel = document.getElementById('task-release');
  const title = document.getElementById('task-title');
  const status = document.getElementById('task-status');
  const cancel = document.getElementById('task-cancel');
  const steps = document.getElementById('task-steps');
  const outcome = document.getElementById('task-outcome');
  const history = document.getElementById('task-history');
  const feedback = document.getElementById('command-feedback');
  const yes = document.getElementById('command-yes');
  const topStep = document.getElementById('topbar-step');
  const detail = document.getElementById('task-detail');
  const logged = new Map();  // id → "status step" last written to the event log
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
      name.className = 'name';
      name.textContent = `${s.step}. ${stepText({ step_name: s.name, object_colour: 'chosen', release_colour: 'chosen' })}`;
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
    showTop(current());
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
    const thinking = (t.result && t.result.step_think_seconds) || {};
    for (const li of steps.children) {
      const i = Number(li.dataset.step);
      li.className = '';
      if (i < t.step || (i === t.step && t.status === 'succeeded')) li.classList.add('done');
      if (i === t.step && (t.status === 'running' || t.status === 'queued')) li.classList.add('current');
      if (i === t.step && (t.status === 'failed' || t.status === 'cancelled')) li.classList.add('failed');
      if (i === t.step) li.setAttribute('aria-current', 'step'); else li.removeAttribute('aria-current');
      // Robot time in the step and, of it, the time the robot stood thinking (perception and
      // planning answers) — "12.4 s · 9.8 s thinking".
      const d = durations[stepNames[i]];
      const th = thinking[stepNames[i]];
      const dur = li.querySelector('.dur');
      dur.textContent = d ? d.toFixed(1) + ' s' + (th >= 0.05 ? ` · ${th.toFixed(1)} s thinking` : '') : '';
      dur.title = d ? `${d.toFixed(2)} s of robot time in this step` +
        (th >= 0.05 ? `, of which ${th.toFixed(2)} s waiting for perception and planning` : '') : '';
      if (th >= 0.05) dur.dataset.think = th.toFixed(2); else delete dur.dataset.think;
      li.querySelector('.name').textContent = `${i}. ${stepText({ ...t, step_name: stepNames[i] })}`;
    }
    outcome.className = 'outcome ' + t.status;
    const r = t.result || {};
    if (t.status === 'succeeded') {
      outcome.textContent = `Succeeded in ${(r.duration ?? 0).toFixed(1)} s (simulated), base travel ${(r.base_travel ?? 0).toFixed(2)} m` +
        (r.admissible_grasps !== undefined ? `, ${r.admissible_grasps} admissible grasps.` : '.');
    } else if (t.status === 'failed' || t.status === 'cancelled') {
      const f = failureText(t);
      outcome.textContent = `${t.status === 'failed' ? 'Failed' : 'Cancelled'} at step ${t.step}: ${f.what} ${f.hint}`;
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
      outcome.textContent = t.cancel_requested ? 'Cancelling…' : `${stepText(t)}${where} (${stepCount(t)}).`;
      if (last) detail.dataset.last = last.message;
    }
    // The server's own words, for whoever wants the details.
    const dev = t.error ? `${t.error.code}: ${t.error.message}` : '';
    detail.hidden = !dev;
    detail.textContent = dev;
  }

  // A task only moves forward: queued, running, then ended, its events growing. Answers cross on
  // the wire (a poll sent before the stream's final message can arrive after it), so an update
  // older than what is shown is dropped instead of taking the view back to a running step.
  const rank = (t) => (ended(t) ? 2 : t.status === 'running' ? 1 : 0);
  const older = (n, o) => !!o && (rank(n) < rank(o) ||
    (rank(n) === rank(o) && (n.events?.length ?? 0) < (o.events?.length ?? 0)));

  // The current task in the top bar (also on the phone): what it does now, or how it ended.
  function showTop(t) {
    if (!t) { topStep.hidden = true; return; }
    const paused = t.status === 'queued' && queue === 'paused';
    topStep.hidden = false;
    topStep.className = 'badge step-badge st-' + (paused ? 'paused' : t.status);
    topStep.dataset.status = t.status;
    topStep.dataset.step = t.step;
    topStep.textContent = t.status === 'running' ? `#${t.id} ${stepText(t)} · ${stepCount(t)}`
      : paused ? `#${t.id} paused: press Resume`
      : t.status === 'queued' ? `#${t.id} queued`
      : t.status === 'succeeded' ? `#${t.id} done: ${t.object_colour} on ${t.release_colour}`
      : `#${t.id} ${t.status} at step ${t.step}`;
    topStep.title = topStep.textContent;
  }

  // One event-log line per change of a task's status or step.
  function logTask(t) {
    const key = `${t.status} ${t.step}`;
    if (logged.get(t.id) === key) return;
    const first = !logged.has(t.id);
    logged.set(t.id, key);
    if (first && ended(t)) return;  // history loaded at start: already in the log
    if (t.status === 'queued') log(`Task #${t.id} queued: pick the ${t.object_colour} object, put it on the ${t.release_colour} one.`, 'task');
    else if (t.status === 'running') log(`Task #${t.id}, step ${t.step}: ${stepText(t)}.`, 'task');
    else if (t.status === 'succeeded') log(`Task #${t.id} succeeded: the ${t.object_colour} object is on the ${t.release_colour} surface.`, 'task');
    else {
      const f = failureText(t);
      log(`Task #${t.id} ${t.status} at step ${t.step}: ${f.what} ${f.hint}`, 'error');
    }
  }

  function update(t) {
    if (!t || t.id === undefined || older(t, tasks.get(t.id))) return;
    tasks.set(t.id, t);
    logTask(t);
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
        logTask(tasks.get(t.id));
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
    suggestion = parsed.suggestion || null;
    yes.hidden = !suggestion;
    if (suggestion) yes.textContent = `Yes: ${suggestion.text}`;
    if (!parsed.ok) { feedback.textContent = parsed.message; return; }
    await run(parsed);
  });
  let suggestion = null;
  async function run(p) {
    feedback.className = 'feedback ok';
    feedback.textContent = `Understood: pick the ${p.object_colour} object, put it on the ${p.release_colour} one.`;
    const t = await submit(p.object_colour, p.release_colour);
    if (t) feedback.textContent += ` Task #${t.id} queued.`;
    else feedback.className = 'feedback error';
  }
  yes.addEventListener('click', async () => {
    if (!suggestion) return;
    const p = suggestion;
    suggestion = null;
    yes.hidden = true;
    document.getElementById('command').value = p.text;
    await run(p);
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
