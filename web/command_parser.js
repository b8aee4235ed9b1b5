// The text command box: "pick the green object and put it on the blue one" → a task request.
// Pure (no DOM), so phone speech-to-text output can be parsed and tested in Node.

const NUMBER_WORDS = { zero: '0', one: '1', two: '2', three: '3', four: '4', five: '5' };

/// @param text free text, e.g. from speech-to-text
/// @param colours the calibrated colour names (GET /api/v1/colours)
/// @returns {ok: true, object_colour, release_colour} or {ok: false, message} saying what is missing.
export function parseCommand(text, colours) {
  const names = [...colours].sort((a, b) => b.length - a.length);
  const words = String(text || '').toLowerCase().replace(/[^a-z0-9_\- ]+/g, ' ')
    .split(/\s+/).filter(Boolean).map((w) => NUMBER_WORDS[w] ?? w);
  if (words.length === 0) return { ok: false, message: 'Type or say a command, e.g. "pick the green object and put it on the blue one".' };
  const joined = ' ' + words.join(' ') + ' ';
  // Every colour mention with its position; names may contain '-' or '_' and spaces for those.
  const mentions = [];
  for (const name of names) {
    const spoken = name.replace(/[-_]/g, ' ');
    for (const form of new Set([name, spoken])) {
      let from = 0;
      for (;;) {
        const i = joined.indexOf(' ' + form + ' ', from);
        if (i < 0) break;
        if (!mentions.some((m) => i + 1 < m.end && m.start < i + 1 + form.length)) {
          mentions.push({ name, start: i + 1, end: i + 1 + form.length });
        }
        from = i + 1;
      }
    }
  }
  mentions.sort((a, b) => a.start - b.start);
  const verb = /\b(pick|grab|take|get|fetch|bring|move|put|place|carry|lift)\b/.test(joined);
  if (mentions.length === 0) {
    return { ok: false, message: `No known colour in "${text.trim()}". Known colours: ${[...colours].join(', ') || 'none (calibrate one first)'}.` };
  }
  // "put the red one on the blue" / "on the blue one put the red" — the release colour follows
  // on/onto/to/in/into/at/over/next to; otherwise the first mention is the object.
  const releaseWord = /\b(on|onto|to|into|in|at|over|upon|atop|toward|towards)\s+(the\s+|a\s+|an\s+|top\s+of\s+(the\s+)?)?$/;
  let release = null;
  for (const m of mentions) {
    if (releaseWord.test(joined.slice(0, m.start))) { release = m; break; }
  }
  let object = mentions.find((m) => m !== release && m.name !== release?.name) || null;
  if (!release && mentions.length >= 2) {
    object = mentions[0];
    release = mentions.find((m) => m.name !== object.name) || null;
  }
  if (!object || !release) {
    const only = (object || release || mentions[0]).name;
    return { ok: false, message: `Heard only one colour (${only}). Say both: which object to pick and where to put it, e.g. "pick the ${only} object and put it on the blue one".` };
  }
  if (!verb) {
    return { ok: false, message: `Did you mean "pick the ${object.name} object and put it on the ${release.name} one"? Start with pick, take or put.` };
  }
  return { ok: true, object_colour: object.name, release_colour: release.name };
}
