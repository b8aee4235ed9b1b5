// REST client of the dashboard: every call goes through here (api/openapi.yaml is the contract).
// The token is sent as a Bearer header, never put into the DOM; images come back as object URLs.

const TOKEN_KEY = 'youbot.token';
const CLIENT_KEY = 'youbot.client';

/// Takes ?token= from the start URL into sessionStorage and strips it from the address bar.
/// @returns the session's token, or null.
export function takeToken(win = window) {
  const url = new URL(win.location.href);
  const fromUrl = url.searchParams.get('token');
  if (fromUrl) {
    win.sessionStorage.setItem(TOKEN_KEY, fromUrl);
    url.searchParams.delete('token');
    win.history.replaceState(null, '', url.pathname + url.search + url.hash);
  }
  return win.sessionStorage.getItem(TOKEN_KEY);
}

/// A per-tab client id (header X-Client-Id), so this tab keeps its own control lease.
export function clientId(win = window) {
  let id = win.sessionStorage.getItem(CLIENT_KEY);
  if (!id) {
    id = 'web-' + Math.random().toString(36).slice(2, 10);
    win.sessionStorage.setItem(CLIENT_KEY, id);
  }
  return id;
}

/// An API failure with the server's error shape {code, message, details} and the HTTP status.
export class ApiError extends Error {
  constructor(status, code, message, details = {}) {
    super(message);
    this.status = status;
    this.code = code;
    this.details = details;
  }
}

export class ApiClient {
  constructor(token, client) {
    this.token = token;
    this.client = client;
    this.base = '/api/v1';
  }

  headers(extra = {}) {
    const h = { ...extra };
    if (this.token) h.authorization = `Bearer ${this.token}`;
    if (this.client) h['x-client-id'] = this.client;
    return h;
  }

  async request(method, path, body) {
    const init = { method, headers: this.headers(), cache: 'no-store' };
    if (body !== undefined) {
      init.headers['content-type'] = 'application/json';
      init.body = JSON.stringify(body);
    }
    let res;
    try {
      res = await fetch(this.base + path, init);
    } catch (e) {
      throw new ApiError(0, 'network', 'server unreachable');
    }
    const text = await res.text();
    let json = null;
    try { json = text ? JSON.parse(text) : null; } catch { json = null; }
    if (!res.ok) {
      const err = (json && json.error) || {};
      throw new ApiError(res.status, err.code || 'http_' + res.status,
                         err.message || res.statusText, err.details || {});
    }
    return json;
  }

  get(path) { return this.request('GET', path); }
  post(path, body) { return this.request('POST', path, body); }
  put(path, body) { return this.request('PUT', path, body); }
  del(path) { return this.request('DELETE', path); }

  /// GET of an image; @returns an object URL (the caller revokes it) and the response.
  async image(path, params = {}) {
    const q = new URLSearchParams(params).toString();
    let res;
    try {
      res = await fetch(this.base + path + (q ? '?' + q : ''), { headers: this.headers(), cache: 'no-store' });
    } catch {
      throw new ApiError(0, 'network', 'server unreachable');
    }
    if (!res.ok) {
      let err = {};
      try { err = (await res.json()).error || {}; } catch { /* not JSON */ }
      throw new ApiError(res.status, err.code || 'http_' + res.status, err.message || res.statusText);
    }
    return URL.createObjectURL(await res.blob());
  }

  // The operations the dashboard uses, by their names in the spec.
  robot() { return this.get('/robot'); }
  teleop(vx, vy, wz, ttl) { return this.post('/robot/base/velocity', ttl ? { vx, vy, wz, ttl } : { vx, vy, wz }); }
  armNamed(named) { return this.put('/robot/arm', { named }); }
  gripper(state) { return this.put('/robot/gripper', { state }); }
  engageEstop() { return this.post('/robot/estop'); }
  releaseEstop() { return this.del('/robot/estop'); }
  resumeTasks() { return this.post('/tasks/resume'); }
  cameraInfo() { return this.get('/camera/info'); }
  colours() { return this.get('/colours'); }
  putColour(name, filter) { return this.put('/colours/' + encodeURIComponent(name), filter); }
  deleteColour(name) { return this.del('/colours/' + encodeURIComponent(name)); }
  sampleColour(name, u, v, radius = 3) {
    return this.post('/colours/' + encodeURIComponent(name) + '/sample', { u, v, radius });
  }
  /// Fit from the region grown at pixel (u, v) with a tolerance, not stored (Save stores it).
  previewColourRegion(name, u, v, tolerance) {
    return this.post('/colours/' + encodeURIComponent(name) + '/sample', { u, v, region: true, tolerance, preview: true });
  }
  undoColour(name) { return this.post('/colours/' + encodeURIComponent(name) + '/undo'); }
  restoreColours() { return this.post('/colours/defaults'); }
  maskStats(params) { return this.get('/camera/mask.json?' + new URLSearchParams(params)); }
  tasks() { return this.get('/tasks'); }
  createTask(object_colour, release_colour) { return this.post('/tasks', { object_colour, release_colour }); }
  cancelTask(id) { return this.post('/tasks/' + encodeURIComponent(id) + '/cancel'); }
  scene() { return this.get('/sim/scene'); }
}

/// Query parameters of mask.png / mask.json for a filter (hue [deg], others 0–1).
export function filterParams(f) {
  return { hue_lo: f.hue[0], hue_hi: f.hue[1], sat_lo: f.saturation[0], sat_hi: f.saturation[1],
           light_lo: f.lightness[0], light_hi: f.lightness[1] };
}
