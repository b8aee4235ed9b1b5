// Camera view (live RGB, the mask over it while calibrating) and colour calibration: HSL range
// sliders with the mask updating live; a click on an object fits a filter to the region grown
// from that pixel (server-side, robust statistics) and shows it as a preview — mask and pixel
// count, a tolerance control — until Save or Cancel; Undo puts back what the last save replaced
// (the server keeps it). Delete, defaults. Edits survive a reconnect.
import { filterParams } from '../api_client.js';
import { filterSwatch } from '../colour.js';

const RANGES = [
  { key: 'hue', label: 'hue', max: 360, step: 1, unit: '°', scale: 1 },
  { key: 'saturation', label: 'saturation', max: 1, step: 0.01, unit: '%', scale: 100 },
  { key: 'lightness', label: 'lightness', max: 1, step: 0.01, unit: '%', scale: 100 },
];

export function setupColours({ api, notify, store }) {
  const rgb = document.getElementById('camera-rgb');
  const mask = document.getElementById('camera-mask');
  const showMask = document.getElementById('show-mask');
  const select = document.getElementById('colour-select');
  const nameInput = document.getElementById('colour-name');
  const swatch = document.getElementById('colour-swatch');
  const pixels = document.getElementById('mask-pixels');
  const sliders = document.getElementById('sliders');
  const inputs = {};
  let filter = { hue: [90, 160], saturation: [0.35, 1], lightness: [0.12, 0.85] };
  let maskDirty = true;
  let edited = false;      // the sliders hold something not stored (a preview or a drag)
  let preview = null;      // {name, u, v, fit} while a fit waits for Save / Cancel
  const undoable = new Set();  // names saved from this page (the server keeps what they replaced)
  const box = document.getElementById('calib-preview');
  const summary = document.getElementById('calib-summary');
  const tolerance = document.getElementById('calib-tolerance');
  const toleranceValue = document.getElementById('calib-tolerance-value');
  const undo = document.getElementById('colour-undo');

  for (const r of RANGES) {
    for (const end of [0, 1]) {
      const label = document.createElement('label');
      label.textContent = `${r.label} ${end ? 'max' : 'min'}`;
      const input = document.createElement('input');
      Object.assign(input, { type: 'range', min: 0, max: r.max, step: r.step });
      input.setAttribute('aria-label', `${r.label} ${end ? 'maximum' : 'minimum'}`);
      input.id = `slider-${r.key}-${end}`;
      label.htmlFor = input.id;
      const out = document.createElement('output');
      out.htmlFor = input.id;
      input.addEventListener('input', () => {
        filter[r.key][end] = Number(input.value);
        edited = true;
        showValues();
        maskDirty = true;
        refreshMask();
      });
      sliders.append(label, input, out);
      inputs[r.key + end] = { input, out, r };
    }
  }

  function showValues() {
    for (const { input, out, r } of Object.values(inputs)) {
      const end = Number(input.id.slice(-1));
      input.value = filter[r.key][end];
      out.textContent = (filter[r.key][end] * r.scale).toFixed(0) + r.unit;
    }
    swatch.style.background = filterSwatch(filter);
  }

  function load(name) {
    const f = store.colours[name];
    if (!f) return;
    edited = false;
    undo.disabled = !undoable.has(name);
    filter = { hue: [...f.hue], saturation: [...f.saturation], lightness: [...f.lightness] };
    nameInput.value = name;
    select.value = name;
    showValues();
    maskDirty = true;
    refreshMask();
  }

  /// Refreshes the list; `keep` selects and loads that name. Without it (e.g. after a reconnect)
  /// the selection stays, and unsaved edits or a preview are left as they are.
  async function reloadColours(keep) {
    try {
      store.colours = (await api.colours()).colours;
    } catch (e) {
      notify('Colours: ' + e.message);
      return;
    }
    const names = Object.keys(store.colours).sort();
    const current = select.value;
    select.replaceChildren(...names.map((n) => new Option(n, n)));
    store.onColours();
    if (!keep && (edited || preview)) {  // the user's work in progress wins
      if (names.includes(current)) select.value = current;
      return;
    }
    const pick = names.includes(keep) ? keep : names.includes(current) ? current : names[0];
    if (pick) load(pick);
  }
  select.addEventListener('change', () => { endPreview(); load(select.value); });

  const validName = () => {
    const n = nameInput.value.trim().toLowerCase();
    if (!/^[a-z0-9_-]{1,32}$/.test(n)) {
      notify('A colour name is 1–32 characters of a–z, 0–9, _ or -.');
      return null;
    }
    return n;
  };
  async function save() {
    const n = preview ? preview.name : validName();
    if (!n) return;
    try {
      await api.putColour(n, filter);
      undoable.add(n);
      endPreview();
      notify(`Saved colour "${n}". "Undo last save" puts the previous one back.`, 'info', 3000);
      await reloadColours(n);
    } catch (e) { notify('Save: ' + e.message); }
  }
  document.getElementById('colour-save').addEventListener('click', save);
  document.getElementById('calib-save').addEventListener('click', save);
  document.getElementById('calib-cancel').addEventListener('click', () => {
    const n = preview?.name;
    endPreview();
    edited = false;
    if (n && store.colours[n]) load(n);
    else if (store.colours[select.value]) load(select.value);
    notify('Fit discarded; the stored colour is unchanged.', 'info', 2500);
  });
  undo.addEventListener('click', async () => {
    const n = select.value;
    try {
      const r = await api.undoColour(n);
      undoable.delete(n);
      notify(r.deleted ? `Undone: "${n}" did not exist before, removed.` : `Undone: "${n}" is back to what it was.`, 'info', 3000);
      await reloadColours(r.deleted ? undefined : n);
      if (r.deleted) load(select.value);
    } catch (e) { notify('Undo: ' + e.message); }
  });
  document.getElementById('colour-delete').addEventListener('click', async () => {
    const n = select.value;
    if (!n) return;
    try {
      await api.deleteColour(n);
      undoable.add(n);
      endPreview();
      edited = false;
      notify(`Deleted colour "${n}".`, 'info', 2500);
      await reloadColours();
    } catch (e) { notify('Delete: ' + e.message); }
  });
  document.getElementById('colour-defaults').addEventListener('click', async () => {
    try {
      await api.restoreColours();
      notify('Default colours restored.', 'info', 2500);
      await reloadColours(select.value);
    } catch (e) { notify('Defaults: ' + e.message); }
  });

  // Zoom (1×–8×) of the camera image, the camera's full resolution shown pixel for pixel when
  // enlarged: the buttons keep the middle of what is shown, Ctrl + wheel zooms at the pointer;
  // the box scrolls (drag the scroll bars, or swipe on a phone). Clicks still pick the pixel under
  // the pointer.
  const camBox = document.getElementById('camera-box');
  const zoomBox = document.getElementById('camera-zoom');
  const zoomLevel = document.getElementById('camera-zoom-level');
  const ZOOMS = [1, 2, 4, 8];
  let zoom = 1;
  function setZoom(z, at = null) {
    z = Math.min(8, Math.max(1, z));
    if (z === zoom) return;
    const r = camBox.getBoundingClientRect();
    const ax = at ? at[0] - r.left : camBox.clientWidth / 2, ay = at ? at[1] - r.top : camBox.clientHeight / 2;
    const fx = (camBox.scrollLeft + ax) / zoomBox.offsetWidth, fy = (camBox.scrollTop + ay) / zoomBox.offsetHeight;
    zoom = z;
    zoomBox.style.width = `${100 * z}%`;
    camBox.classList.toggle('zoomed', z > 1);
    camBox.dataset.zoom = z;
    zoomLevel.textContent = `${z}×`;
    camBox.scrollLeft = fx * zoomBox.offsetWidth - ax;
    camBox.scrollTop = fy * zoomBox.offsetHeight - ay;
  }
  document.getElementById('camera-zoom-in').addEventListener('click', () => setZoom(ZOOMS.find((z) => z > zoom) ?? 8));
  document.getElementById('camera-zoom-out').addEventListener('click', () => setZoom([...ZOOMS].reverse().find((z) => z < zoom) ?? 1));
  camBox.addEventListener('wheel', (ev) => {
    if (!ev.ctrlKey && !ev.metaKey) return;  // a plain wheel scrolls the page
    ev.preventDefault();
    setZoom(ev.deltaY < 0 ? zoom * 2 : zoom / 2, [ev.clientX, ev.clientY]);
  }, { passive: false });

  // Click on the camera image: pixel (u, v) of the image under the pointer (object-fit: contain).
  // The size of the last frame that loaded: while the next one loads (a slow server) the
  // element may report none, and the click must still count.
  let frame = { w: 0, h: 0 };
  rgb.addEventListener('load', () => { if (rgb.naturalWidth) frame = { w: rgb.naturalWidth, h: rgb.naturalHeight }; });
  rgb.addEventListener('click', async (ev) => {
    const w = rgb.naturalWidth || frame.w, h = rgb.naturalHeight || frame.h;
    if (!w || !h) { notify('Calibrate: no camera image yet; click again once it shows.', 'info', 2500); return; }
    const r = rgb.getBoundingClientRect();
    const s = Math.min(r.width / w, r.height / h);
    const ox = (r.width - w * s) / 2, oy = (r.height - h * s) / 2;
    const u = (ev.clientX - r.left - ox) / s, v = (ev.clientY - r.top - oy) / s;
    if (u < 0 || v < 0 || u >= w || v >= h) return;
    const n = validName();
    if (!n) return;
    await runPreview(n, Math.round(u), Math.round(v));
  });

  // The preview: the fit from the region grown at (u, v), shown and counted, stored only by Save.
  let previewBusy = false, previewAgain = false;
  async function runPreview(name, u, v) {
    if (previewBusy) { previewAgain = true; preview = { ...(preview || {}), name, u, v }; return; }
    previewBusy = true;
    try {
      const fit = await api.previewColourRegion(name, u, v, Number(tolerance.value));
      preview = { name, u, v, fit };
      filter = { hue: [...fit.hue], saturation: [...fit.saturation], lightness: [...fit.lightness] };
      edited = true;
      showValues();
      showMask.checked = true;
      mask.hidden = false;
      mask.classList.add('preview');
      maskDirty = true;
      refreshMask();
      const pct = (fit.fraction * 100).toFixed(fit.fraction < 0.01 ? 2 : 1);
      const bad = fit.fraction > 0.05;
      box.classList.toggle('bad', bad);
      box.dataset.pixels = fit.pixels;
      box.dataset.regionPixels = fit.region_pixels;
      box.dataset.fraction = fit.fraction;
      box.dataset.params = JSON.stringify(filterParams(filter));  // the mask.png query of this preview
      summary.textContent = `Preview of "${name}": ${fit.pixels} pixels match (${pct} % of the image); ` +
        `the region you clicked has ${fit.region_pixels} pixels. ` +
        (bad ? 'That is more than one object: lower the tolerance, click the middle of the object, or Cancel.'
             : 'Save stores it; Cancel keeps the stored colour.');
      box.hidden = false;
    } catch (e) {
      notify('Calibrate: ' + e.message);
    } finally {
      previewBusy = false;
      if (previewAgain && preview) { previewAgain = false; runPreview(preview.name, preview.u, preview.v); }
    }
  }
  function endPreview() {
    preview = null;
    box.hidden = true;
    mask.classList.remove('preview');
  }
  tolerance.addEventListener('input', () => {
    toleranceValue.textContent = tolerance.value;
    if (preview) runPreview(preview.name, preview.u, preview.v);
  });
  showMask.addEventListener('change', () => { mask.hidden = !showMask.checked; maskDirty = true; refreshMask(); });

  // Live images: one request at a time each; object URLs revoked when replaced.
  function swap(img, url) {
    const old = img.dataset.url;
    if (img.tagName === 'IMG') img.src = url;
    else { img.style.maskImage = `url(${url})`; img.style.webkitMaskImage = `url(${url})`; }
    img.dataset.url = url;
    if (old) setTimeout(() => URL.revokeObjectURL(old), 1000);
  }
  let maskBusy = false;
  async function refreshMask() {
    if (maskBusy || !showMask.checked) return;
    maskBusy = true;
    maskDirty = false;
    const params = filterParams(filter);
    try {
      swap(mask, await api.image('/camera/mask.png', params));
      mask.dataset.params = JSON.stringify(params);
      const stats = await api.maskStats(params);
      pixels.textContent = `${stats.pixels} px (${(stats.fraction * 100).toFixed(1)} %)`;
      pixels.dataset.pixels = stats.pixels;
    } catch (e) {
      if (e.status !== 0) pixels.textContent = 'mask: ' + e.message;
    } finally {
      maskBusy = false;
      if (maskDirty) refreshMask();
    }
  }
  let camBusy = false;
  async function refreshCamera() {
    if (camBusy || document.hidden || !store.online) return;
    camBusy = true;
    try {
      swap(rgb, await api.image('/camera/rgb.jpg'));
    } catch (e) {
      if (e.status === 503) document.getElementById('camera-info').textContent = 'Camera: ' + e.message;
    } finally {
      camBusy = false;
    }
  }
  setInterval(refreshCamera, 500);  // 2 Hz: about 20 kB/s of JPEG
  setInterval(() => { if (store.online && !document.hidden) refreshMask(); }, 700);
  showValues();
  return { reloadColours, current: () => filter, editing: () => edited || !!preview };
}
