// Camera view (live RGB, the mask over it while calibrating) and colour calibration: HSL range
// sliders with the mask updating live, click a pixel to fit a filter, save, delete, defaults.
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
    filter = { hue: [...f.hue], saturation: [...f.saturation], lightness: [...f.lightness] };
    nameInput.value = name;
    select.value = name;
    showValues();
    maskDirty = true;
    refreshMask();
  }

  async function reloadColours(keep) {
    try {
      store.colours = (await api.colours()).colours;
    } catch (e) {
      notify('Colours: ' + e.message);
      return;
    }
    const names = Object.keys(store.colours).sort();
    select.replaceChildren(...names.map((n) => new Option(n, n)));
    store.onColours();
    const pick = names.includes(keep) ? keep : names.includes(select.value) ? select.value : names[0];
    if (pick) load(pick);
  }
  select.addEventListener('change', () => load(select.value));

  const validName = () => {
    const n = nameInput.value.trim().toLowerCase();
    if (!/^[a-z0-9_-]{1,32}$/.test(n)) {
      notify('A colour name is 1–32 characters of a–z, 0–9, _ or -.');
      return null;
    }
    return n;
  };
  document.getElementById('colour-save').addEventListener('click', async () => {
    const n = validName();
    if (!n) return;
    try {
      await api.putColour(n, filter);
      notify(`Saved colour "${n}".`, 'info', 2500);
      await reloadColours(n);
    } catch (e) { notify('Save: ' + e.message); }
  });
  document.getElementById('colour-delete').addEventListener('click', async () => {
    const n = select.value;
    if (!n) return;
    try {
      await api.deleteColour(n);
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
    try {
      const fitted = await api.sampleColour(n, Math.round(u), Math.round(v), 4);
      notify(`Fitted "${n}" around pixel (${Math.round(u)}, ${Math.round(v)}).`, 'info', 2500);
      showMask.checked = true;
      mask.hidden = false;
      await reloadColours(n);
      if (!store.colours[n]) store.colours[n] = fitted;
    } catch (e) { notify('Calibrate: ' + e.message); }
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
  setInterval(refreshCamera, 300);
  setInterval(() => { if (store.online && !document.hidden) refreshMask(); }, 700);
  showValues();
  return { reloadColours, current: () => filter };
}
