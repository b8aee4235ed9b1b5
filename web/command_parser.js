// The text command box: "pick the green object and put it on the blue one" → a task request.
// Pure (no DOM), so phone speech-to-text output can be parsed and tested in Node.

const NUMBER_WORDS = { zero: '0', one: '1', two: '2', three: '3', four: '4', five: '5' };
// Colour words a user may say that need no calibration to be recognised as colours.
const COLOUR_WORDS = ['red', 'green', 'blue', 'yellow', 'orange', 'purple', 'violet', 'pink', 'white', 'black', 'grey',
                      'gray', 'brown', 'cyan', 'magenta', 'turquoise', 'teal', 'gold', 'silver', 'beige', 'lime', 'navy'];
// Relations the robot cannot do (it puts an object on top of a surface).
const UNSUPPORTED = /\b(next to|beside|besides|near|nearby|close to|behind|in front of|left of|right of|under|underneath|below|beneath|around|away from|inside)\s+(the\s+|a\s+|an\s+)?$/;

/// @param text free text, e.g. from speech-to-text
/// @param colours the calibrated colour names (GET /api/v1/colours)
/// @returns {ok: true, object_colour, release_colour} or {ok: false, message} saying what is missing
///          or unknown; with `suggestion: {object_colour, release_colour, text}` when a one-click
///          "yes" can fix it.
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
  // Colour words that are not calibrated colours (and not part of a known name's mention).
  const unknown = [];
  for (const w of words) {
    if (!COLOUR_WORDS.includes(w) || colours.includes(w) || unknown.includes(w)) continue;
    const at = joined.indexOf(' ' + w + ' ');
    if (!mentions.some((m) => at + 1 >= m.start && at + 1 < m.end)) unknown.push(w);
  }
  const known = [...colours].join(', ') || 'none (calibrate one first)';
  const unknownText = unknown.length
    ? `I don't know the colour${unknown.length > 1 ? 's' : ''} ${unknown.map((w) => `"${w}"`).join(' and ')} yet: calibrate ` +
      `${unknown.length > 1 ? 'them' : 'it'} in the Colours panel (type the name, click the object in the camera image). Known colours: ${known}.`
    : '';
  const verb = /\b(pick|grab|take|get|fetch|bring|move|put|place|carry|lift)\b/.test(joined);
  if (mentions.length === 0) {
    return { ok: false, unknown, message: unknownText || `No known colour in "${text.trim()}". Known colours: ${known}.` };
  }
  // An unsupported relation ("next to the yellow can"): say so, and offer "on" instead.
  let relation = null;
  for (const m of mentions) {
    const r = UNSUPPORTED.exec(joined.slice(0, m.start));
    if (r) { relation = { word: r[1], mention: m }; break; }
  }
  // "put the red one on the blue" / "on the blue one put the red" — the release colour follows
  // on/onto/to/in/into/at/over/next to; otherwise the first mention is the object.
  const releaseWord = /\b(on|onto|to|into|in|at|over|upon|atop|toward|towards)\s+(the\s+|a\s+|an\s+|top\s+of\s+(the\s+)?)?$/;
  let release = relation ? relation.mention : null;
  for (const m of mentions) {
    if (release) break;
    if (releaseWord.test(joined.slice(0, m.start))) { release = m; break; }
  }
  let object = mentions.find((m) => m !== release && m.name !== release?.name) || null;
  if (!release && mentions.length >= 2) {
    object = mentions[0];
    release = mentions.find((m) => m.name !== object.name) || null;
  }
  const suggest = (o, r) => ({ object_colour: o, release_colour: r, text: `pick the ${o} object and put it on the ${r} one` });
  if (!object || !release) {
    const only = (object || release || mentions[0]).name;
    if (unknownText) return { ok: false, unknown, message: `Heard "${only}". ${unknownText}` };
    const other = [...colours].find((c) => c !== only);
    return { ok: false, message: `Heard only one colour (${only}). Say both: which object to pick and where to put it` +
      (other ? `, e.g. "pick the ${only} object and put it on the ${other} one".` : '.') };
  }
  if (unknownText) return { ok: false, unknown, message: unknownText };
  if (relation) {
    return { ok: false, relation: relation.word, suggestion: suggest(object.name, release.name),
             message: `I can only put an object on top of something ("on"), not "${relation.word}" it. ` +
                      `Did you mean "pick the ${object.name} object and put it on the ${release.name} one"?` };
  }
  if (!verb) {
    return { ok: false, suggestion: suggest(object.name, release.name),
             message: `Did you mean "pick the ${object.name} object and put it on the ${release.name} one"? Start with pick, take or put.` };
  }
  return { ok: true, object_colour: object.name, release_colour: release.name };
}
