// Plain-language text for a task's steps and failures (what the robot does, what went wrong,
// where, what to try). Pure (no DOM), tested in Node. Step and error names are the server's wire
// names (GET /api/v1/tasks: steps; error.code).

const STEPS = {
  start: 'Getting ready',
  find_object: 'Looking for the {object} object',
  approach_object: 'Driving to the {object} object',
  circle_object: 'Looking at the {object} object from around it',
  grasp_synthesis: 'Working out how to grip the {object} object',
  plan_grasp: 'Planning the arm\'s motion to grip it',
  grasp: 'Gripping the {object} object',
  find_release_surface: 'Looking for the {release} surface',
  approach_release_surface: 'Driving to the {release} surface',
  circle_release_surface: 'Looking at the {release} surface from around it',
  placing: 'Working out where on the {release} surface to put it',
  plan_place: 'Planning the arm\'s motion to put it down',
  place: 'Putting the {object} object on the {release} surface',
};

// What happened and what to try, by error code.
const FAILURES = {
  object_not_found: ['It could not find a {object} object', 'Check that one is in the room and that the colour "{object}" is calibrated (Colours panel: click the object in the camera image).'],
  release_surface_not_found: ['It could not find a {release} surface to put it on', 'Check that a {release} table or box is in the room and the colour "{release}" is calibrated.'],
  no_grasp: ['It found no way to grip the {object} object', 'The object may be too big or too small for the gripper (21–42 mm), or too close to something: move it into the open and try again.'],
  grasp_failed: ['The gripper closed but the {object} object was not in it', 'Try again; if it keeps failing, move the object away from walls and other objects.'],
  no_path: ['It found no way to drive there', 'Something blocks the way: clear a path or move the robot by hand (Drive panel) and try again.'],
  unreachable: ['The arm cannot reach that pose from where the base stands', 'Try again: the robot chooses another stand. Move obstacles around the object away.'],
  joint_limit: ['The arm would have had to pass a joint limit', 'Try again from another start; move the object to a more open place.'],
  hardware_fault: ['The robot reported a fault', 'Look at the robot; the event log has the details. Restart the server if it persists.'],
  estop: ['The emergency stop ended it', 'Release the e-stop when it is safe, then submit the task again.'],
  cancelled: ['It was cancelled', 'Submit it again when you want it.'],
  timeout: ['A step took too long', 'Try again; if the robot is stuck, drive it free first.'],
  internal: ['The server hit an internal error', 'The server log has the details; try again.'],
};

const fill = (s, t) => s.replace(/\{object\}/g, t.object_colour ?? 'chosen').replace(/\{release\}/g, t.release_colour ?? 'chosen');

/// "Driving to the green object" for a task object (step_name, object_colour, release_colour).
export function stepText(t) {
  const s = STEPS[t.step_name];
  return s ? fill(s, t) : String(t.step_name || '').replace(/_/g, ' ');
}

/// The failure of an ended task in plain words: {what, hint}; the server's own message is kept
/// for the details.
export function failureText(t) {
  const code = t.error?.code || (t.status === 'cancelled' ? 'cancelled' : 'internal');
  const msg = t.error?.message || '';
  const key = /did not complete in time|timed out|took longer/.test(msg) && !FAILURES[code]?.[0].includes('emergency') ? 'timeout' : code;
  const [what, hint] = FAILURES[key] || FAILURES[code] || [`It failed (${code})`, 'The event log has the details.'];
  return { what: `${fill(what, t)} while ${stepText(t).charAt(0).toLowerCase() + stepText(t).slice(1)}.`, hint: fill(hint, t) };
}

/// Step n of the chart as "step 3 of 12" (steps 0–12; 0 is the start).
export const stepCount = (t, total = 12) => `step ${t.step} of ${total}`;
