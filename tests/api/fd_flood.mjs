// Helper of security_limits.test.mjs (not a test): opens N idle TCP connections to HOST:PORT and
// holds them, sending nothing. Prints one JSON line {"opened":n,"failed":m} once every connect has
// settled, then {"closed_by_server":k} lines as the server closes them; exits when stdin closes.
// Run it with a raised fd limit: sh -c 'ulimit -n 4096 && exec node fd_flood.mjs HOST PORT N'.
import net from 'node:net';

const [host, port, n] = [process.argv[2], Number(process.argv[3]), Number(process.argv[4])];
const sockets = [];
let opened = 0, failed = 0, settled = 0, closedByServer = 0, reported = false;
const report = () => { if (reported) process.stdout.write(JSON.stringify({ closed_by_server: closedByServer }) + '\n'); };
for (let i = 0; i < n; i++) {
  const s = net.connect({ host, port });
  let connected = false;
  s.on('connect', () => { connected = true; opened++; if (++settled === n) done(); });
  s.on('error', () => {});
  s.on('close', () => {
    if (!connected) { failed++; if (++settled === n) done(); return; }
    closedByServer++;
    report();
  });
  s.on('data', () => {});
  sockets.push(s);
}
function done() {
  reported = true;
  process.stdout.write(JSON.stringify({ opened, failed }) + '\n');
}
process.stdin.on('data', () => {});
process.stdin.on('end', () => { sockets.forEach((s) => s.destroy()); process.exit(0); });
