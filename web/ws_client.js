// The WebSocket stream /api/v1/stream: JSON state/task messages and binary YBC1 cloud frames.
// Reconnects by itself with exponential backoff (0.5 s doubling to 8 s, with jitter) and sends its
// subscription once per connection.

/// Decodes one YBC1 frame (little-endian; see api/openapi.yaml, "WebSocket stream").
/// @returns {count, time [s], scale [m/step], origin [m, world], positions: Int16Array(3N) in steps,
///           colours: Uint8Array(3N)}; null if the frame is not YBC1 or is truncated.
export function decodeCloud(buffer) {
  if (!(buffer instanceof ArrayBuffer) || buffer.byteLength < 36) return null;
  const view = new DataView(buffer);
  if (view.getUint32(0, false) !== 0x59424331) return null;  // "YBC1"
  const count = view.getUint32(4, true);
  if (buffer.byteLength < 36 + 9 * count) return null;
  return {
    count,
    time: view.getFloat64(8, true),
    scale: view.getFloat32(16, true),
    origin: [view.getFloat32(20, true), view.getFloat32(24, true), view.getFloat32(28, true)],
    flags: view.getUint32(32, true),
    positions: new Int16Array(buffer, 36, 3 * count),
    colours: new Uint8Array(buffer, 36 + 6 * count, 3 * count),
  };
}

export class StreamClient extends EventTarget {
  /// @param token the session token; @param subscription e.g. {subscribe: ['state','tasks','cloud'], cloud_hz: 5}
  /// @param client the tab's client id (the control lease's owner for drive commands on the stream)
  constructor(token, subscription, win = window, client = '') {
    super();
    this.token = token;
    this.client = client;
    this.subscription = subscription;
    this.win = win;
    this.ws = null;
    this.delay = 500;
    this.timer = null;
    this.closed = false;
    this.status = 'connecting';
    this.attempt = 0;
    this.nextRetryAt = 0;
  }

  /// The token goes in a subprotocol ("bearer.TOKEN"), not in the URL: a WebSocket that fails to
  /// connect has its URL printed in the console. A token with characters a subprotocol cannot
  /// carry falls back to ?token=.
  tokenInProtocol() { return /^[0-9A-Za-z!#$%&'*+.^_`|~-]+$/.test(this.token || ''); }

  url() {
    const proto = this.win.location.protocol === 'https:' ? 'wss:' : 'ws:';
    const query = new URLSearchParams();
    if (!this.tokenInProtocol()) query.set('token', this.token);
    if (this.client) query.set('client', this.client);
    const q = query.toString();
    return `${proto}//${this.win.location.host}/api/v1/stream${q ? '?' + q : ''}`;
  }

  setStatus(status, detail = {}) {
    this.status = status;
    this.dispatchEvent(new CustomEvent('status', { detail: { status, ...detail } }));
  }

  connect() {
    if (this.closed) return;
    clearTimeout(this.timer);
    this.attempt += 1;
    this.setStatus(this.attempt === 1 ? 'connecting' : 'reconnecting', { attempt: this.attempt });
    let ws;
    try {
      ws = this.tokenInProtocol() ? new WebSocket(this.url(), ['youbot.v1', 'bearer.' + this.token])
                                  : new WebSocket(this.url());
    } catch {
      this.scheduleReconnect();
      return;
    }
    ws.binaryType = 'arraybuffer';
    this.ws = ws;
    ws.onopen = () => {
      this.delay = 500;
      this.attempt = 0;
      ws.send(JSON.stringify(this.subscription));
      this.setStatus('online');
      this.dispatchEvent(new CustomEvent('open'));
    };
    ws.onmessage = (ev) => {
      if (typeof ev.data === 'string') {
        let msg;
        try { msg = JSON.parse(ev.data); } catch { return; }
        this.dispatchEvent(new CustomEvent(msg.type || 'message', { detail: msg }));
      } else {
        const cloud = decodeCloud(ev.data);
        if (cloud) this.dispatchEvent(new CustomEvent('cloud', { detail: cloud }));
      }
    };
    ws.onclose = (ev) => {
      if (this.ws !== ws) return;
      this.ws = null;
      if (ev.code === 1008 && /token|auth/i.test(ev.reason || '')) {
        this.setStatus('unauthorized');
        return;
      }
      this.scheduleReconnect();
    };
    ws.onerror = () => { /* onclose follows */ };
  }

  scheduleReconnect() {
    if (this.closed) return;
    const wait = this.delay * (0.8 + 0.4 * Math.random());
    this.delay = Math.min(this.delay * 2, 8000);
    this.nextRetryAt = Date.now() + wait;
    this.setStatus('offline', { retryIn: wait });
    this.timer = setTimeout(() => this.connect(), wait);
  }

  /// Connect now instead of waiting for the backoff (e.g. the tab became visible).
  retryNow() {
    if (!this.ws && !this.closed) {
      this.delay = 500;
      this.connect();
    }
  }

  /// True while connected (a message sent now goes out).
  isOpen() { return !!this.ws && this.ws.readyState === WebSocket.OPEN; }

  /// Sends a client message; @returns false when not connected (nothing sent).
  send(msg) {
    if (!this.isOpen()) return false;
    this.ws.send(JSON.stringify(msg));
    return true;
  }

  close() {
    this.closed = true;
    clearTimeout(this.timer);
    if (this.ws) this.ws.close();
  }
}
