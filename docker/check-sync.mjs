// The light CI check of docker/ (ctest docker_files_in_sync): the Dockerfiles and the compose file
// stay in sync with the setup scripts, the server's options and the API suite's harness, without
// building an image. Run from anywhere: node docker/check-sync.mjs [path/to/youbot-server]
// With the server binary, also checks that scripts/deps.sh --runtime covers its shared libraries.
import { readFileSync, existsSync, statSync, realpathSync } from 'node:fs';
import { execFileSync, spawnSync } from 'node:child_process';
import { join, dirname } from 'node:path';
import { fileURLToPath } from 'node:url';
import { parse as parseYaml } from 'yaml';

const root = join(dirname(fileURLToPath(import.meta.url)), '..');
const read = (p) => readFileSync(join(root, p), 'utf8');
const failures = [];
const check = (ok, what) => { if (!ok) failures.push(what); };

// --- Dockerfiles: instructions (continuation lines joined, comments dropped), stages -----------
function instructions(path) {
  const out = [];
  let cur = '';
  for (const raw of read(path).split('\n')) {
    const line = raw.trim();
    if (!cur && (line === '' || line.startsWith('#'))) continue;
    cur += (cur ? ' ' : '') + line.replace(/\\$/, '').trim();
    if (!line.endsWith('\\')) {
      const [, cmd, args] = /^(\S+)\s*(.*)$/.exec(cur);
      out.push({ cmd: cmd.toUpperCase(), args });
      cur = '';
    }
  }
  return out;
}
function stages(path) {
  const result = [];
  for (const ins of instructions(path)) {
    if (ins.cmd === 'FROM') {
      const [, image, name] = /^(\S+)(?:\s+AS\s+(\S+))?/i.exec(ins.args);
      result.push({ image, name, ins: [] });
    } else result.at(-1).ins.push(ins);
  }
  return result;
}

// .dockerignore: the top-level patterns (enough for this repository's simple file).
const ignore = read('.dockerignore').split('\n').map((l) => l.trim()).filter((l) => l && !l.startsWith('#'));
const globRe = (p) => new RegExp('^' + p.replace(/^\*\*\//, '(.*/)?').replace(/[.+^${}()|[\]]/g, '\\$&')
  .replace(/\*/g, '[^/]*') + '(/.*)?$');
const ignored = (p) => ignore.some((pat) => globRe(pat).test(p.replace(/\/$/, '')));

// In a git checkout, a COPY source must be tracked: the images are built from fresh clones.
const tracked = existsSync(join(root, '.git')) && ((src) => {
  const r = spawnSync('git', ['ls-files', '--', src], { cwd: root, encoding: 'utf8' });
  return r.status !== 0 || r.stdout.trim() !== '';
});
function checkCopies(path) {
  for (const st of stages(path)) {
    for (const ins of st.ins.filter((i) => i.cmd === 'COPY' || i.cmd === 'ADD')) {
      if (/--from=/.test(ins.args)) continue;
      const words = ins.args.split(/\s+/).filter((w) => !w.startsWith('--'));
      for (const src of words.slice(0, -1)) {
        check(existsSync(join(root, src)), `${path}: COPY source ${src} does not exist`);
        check(!ignored(src), `${path}: COPY source ${src} is excluded by .dockerignore`);
        check(!tracked || tracked(src), `${path}: COPY source ${src} is not in git (a fresh clone lacks it)`);
      }
    }
  }
}

const server = stages('docker/Dockerfile');
const runs = (st) => st.ins.filter((i) => i.cmd === 'RUN').map((i) => i.args).join('\n');
const build = server.find((s) => s.name === 'build');
const runtime = server.at(-1);
check(build, 'docker/Dockerfile: no stage named "build"');
check(server.every((s) => s.image === 'debian:bookworm' || server.some((o) => o.name === s.image)),
      'docker/Dockerfile: every stage starts FROM debian:bookworm (the local debootstrap base)');
if (build) {
  check(/scripts\/deps\.sh(?!\s+--)/.test(runs(build)), 'build stage: RUN scripts/deps.sh (the one package list)');
  check(/scripts\/build\.sh\s+youbot_server/.test(runs(build)), 'build stage: RUN scripts/build.sh youbot_server');
  check(runs(build).includes('-DYOUBOT_BUILD_TESTS=OFF'), 'build stage: builds with -DYOUBOT_BUILD_TESTS=OFF');
  const firstCopy = build.ins.find((i) => i.cmd === 'COPY');
  check(firstCopy && /^scripts\/deps\.sh\s/.test(firstCopy.args),
        'build stage: copies scripts/deps.sh first (the dependency layer caches apart from the sources)');
  // Every directory CMake descends into (tests and benchmarks are off in the image) is copied.
  const copied = build.ins.filter((i) => i.cmd === 'COPY').map((i) => i.args.split(/\s+/)[0].replace(/\/$/, ''));
  const cmake = read('CMakeLists.txt');
  for (const [, dir] of cmake.matchAll(/add_subdirectory\((\w+)\)/g)) {
    if (['tests', 'bench'].includes(dir)) continue;
    check(copied.includes(dir), `build stage: CMakeLists.txt adds ${dir}/ but the Dockerfile does not COPY it`);
  }
  for (const [, dir] of cmake.matchAll(/include\(([\w/]+)\/[\w.]+\.cmake\)/g)) {
    check(copied.includes(dir), `build stage: CMakeLists.txt includes ${dir}/ but the Dockerfile does not COPY it`);
  }
  check(/option\(YOUBOT_BUILD_TESTS/.test(cmake), 'CMakeLists.txt: option YOUBOT_BUILD_TESTS exists');
}
check(/deps\.sh\s+--runtime/.test(runs(runtime)), 'runtime stage: RUN deps.sh --runtime');
check(/ldd\b/.test(runs(runtime)), 'runtime stage: checks the server binary with ldd');
const rt = (cmd) => runtime.ins.filter((i) => i.cmd === cmd).map((i) => i.args);
check(rt('USER').length && !/^(root|0)$/.test(rt('USER').at(-1)), 'runtime stage: USER is not root');
check(/curl\b.*\/api\/v1\/health/.test(rt('HEALTHCHECK').join(' ')), 'runtime stage: HEALTHCHECK curls /api/v1/health');
check(rt('COPY').some((a) => /(^|\/)web\/?\s/.test(a)), 'runtime stage: COPY web/');
// web/vendor/ (three.js) is git-ignored: the stage the runtime takes web/ from must make it.
const webFrom = /--from=(\S+)\s+\S*web\/?\s/.exec(rt('COPY').join('\n'))?.[1];
const webStage = server.find((s) => s.name === webFrom);
check(webStage && /scripts\/web-deps\.sh/.test(runs(webStage)),
      'runtime stage: COPY web/ --from a stage that RUNs scripts/web-deps.sh (three.js into web/vendor/)');
check(rt('COPY').some((a) => /^hw\/models\/?\s/.test(a)), 'runtime stage: COPY hw/models/ (built-in demo scene)');
check(existsSync(join(root, 'hw/models/scenes/demo.json')), 'hw/models/scenes/demo.json exists');
checkCopies('docker/Dockerfile');
checkCopies('docker/api-tests.Dockerfile');

// --- entrypoint: its flags are server options, its env names are the image's ---------------
const entry = read('docker/entrypoint.sh');
const optionsCpp = read('server/src/runtime/options.cpp');
const serverEnv = new Set([...optionsCpp.matchAll(/getenv\("(YOUBOT_\w+)"\)/g)].map((m) => m[1]));
for (const [, flag] of entry.matchAll(/^\s*(?:\$\{\w+:\+)?(--[a-z-]+)\s/gm)) {
  check(optionsCpp.includes(`"${flag}"`), `docker/entrypoint.sh passes ${flag}, which the server does not parse`);
}
const entryCode = entry.split('\n').filter((l) => !l.trim().startsWith('#')).join('\n');
const entryEnv = new Set([...entryCode.matchAll(/\$\{(YOUBOT_\w+)/g)].map((m) => m[1]));
const imageEnv = new Set([...entryEnv, ...serverEnv]);
check(serverEnv.has('YOUBOT_TOKEN') && serverEnv.has('YOUBOT_VIEWER_TOKEN'),
      'the server reads YOUBOT_TOKEN and YOUBOT_VIEWER_TOKEN from the environment (the entrypoint relies on it)');
for (const name of imageEnv) check(entry.includes(`#   ${name}`) || entry.includes(`, ${name}`) || entry.includes(`${name},`),
                                   `docker/entrypoint.sh: document ${name} in its header`);
for (const a of rt('ENV')) {
  for (const [, name] of a.matchAll(/(YOUBOT_\w+)=/g)) {
    check(imageEnv.has(name), `docker/Dockerfile sets ENV ${name}, which neither the entrypoint nor the server reads`);
  }
}
const port = /YOUBOT_PORT=(\d+)/.exec(rt('ENV').join(' '))?.[1];
check(port && rt('EXPOSE').join(' ').split(/\s+/).includes(port), `docker/Dockerfile: EXPOSE ${port} = ENV YOUBOT_PORT`);
check(entry.includes(`\${YOUBOT_PORT:-${port}}`), 'docker/entrypoint.sh: default port = the image\'s');

// --- compose: services, env names, images --------------------------------------------------
const compose = parseYaml(read('docker/compose.yaml'), { merge: true });
const svc = compose.services ?? {};
check(svc.server && svc['api-tests'], 'docker/compose.yaml: services server and api-tests');
const envOf = (s) => Object.keys(s?.environment ?? {});
for (const name of envOf(svc.server)) {
  check(imageEnv.has(name), `compose server: ${name} is read neither by the entrypoint nor by the server`);
}
const harness = read('tests/api/harness.mjs');
const harnessEnv = new Set([...harness.matchAll(/process\.env\.(YOUBOT_\w+)/g)].map((m) => m[1]));
check(harnessEnv.has('YOUBOT_URL'), 'tests/api/harness.mjs reads YOUBOT_URL (external server)');
for (const name of envOf(svc['api-tests'])) {
  check(harnessEnv.has(name), `compose api-tests: ${name} is not read by tests/api/harness.mjs`);
}
for (const name of ['YOUBOT_URL', 'YOUBOT_TOKEN']) {
  check(envOf(svc['api-tests']).includes(name), `compose api-tests: sets ${name}`);
}
check(svc['api-tests']?.depends_on?.server?.condition === 'service_healthy',
      'compose api-tests: depends_on server (condition: service_healthy)');
for (const [name, s] of Object.entries(svc)) {
  const df = s.build?.dockerfile;
  check(df && existsSync(join(root, df)), `compose ${name}: build.dockerfile ${df} exists`);
  check(s.network_mode === 'host', `compose ${name}: network_mode host (no bridge on our engines)`);
}
const sp = String(svc.server?.environment?.YOUBOT_PORT ?? '');
const url = String(svc['api-tests']?.environment?.YOUBOT_URL ?? '');
check(url.endsWith(':' + sp), `compose: api-tests YOUBOT_URL (${url}) uses the server's YOUBOT_PORT (${sp})`);
check(existsSync(join(root, 'docker/api-tests.sh')), 'docker/api-tests.sh exists');
check(read('docker/api-tests.Dockerfile').includes('COPY tests/api/'), 'api-tests image copies tests/api/');

// --- scripts parse; dockerfilelint passes ---------------------------------------------------
for (const [sh, file] of [['sh', 'docker/entrypoint.sh'], ['sh', 'docker/api-tests.sh'],
                          ['bash', 'docker/run-compose-test.sh'], ['bash', 'scripts/deps.sh']]) {
  const r = spawnSync(sh, ['-n', join(root, file)], { encoding: 'utf8' });
  check(r.status === 0, `${sh} -n ${file}: ${r.stderr}`);
  check((statSync(join(root, file)).mode & 0o111) !== 0, `${file} is executable`);
}
const lint = join(root, 'node_modules', '.bin', 'dockerfilelint');
if (!existsSync(lint)) {
  failures.push('node_modules/.bin/dockerfilelint missing: run scripts/web-deps.sh');
} else {
  const r = spawnSync(lint, ['docker/Dockerfile', 'docker/api-tests.Dockerfile'], { cwd: root, encoding: 'utf8' });
  check(r.status === 0, `dockerfilelint:\n${r.stdout}${r.stderr}`);
}

// --- the runtime package list covers the server's shared libraries -----------------------------
const bin = process.argv[2];
if (bin && existsSync(bin)) {
  const deps = read('scripts/deps.sh');
  const block = /RUNTIME_PKGS=\(([\s\S]*?)\n\)/.exec(deps)?.[1] ?? '';
  const runtimePkgs = block.split('\n').map((l) => l.replace(/#.*/, '')).join(' ').split(/\s+/).filter(Boolean);
  // Packages of the minbase image, plus what the runtime packages pull in directly.
  const covered = new Set(['libc6', 'libstdc++6', 'libgcc-s1', ...runtimePkgs]);
  try {
    const out = execFileSync('apt-cache', ['depends', '--no-recommends', '--no-suggests', ...runtimePkgs], { encoding: 'utf8' });
    for (const [, p] of out.matchAll(/^\s+Depends: <?([\w.+-]+)>?/gm)) covered.add(p);
  } catch { /* no apt-cache: only the direct list counts */ }
  const needed = new Set([...execFileSync('readelf', ['-d', bin], { encoding: 'utf8' })
    .matchAll(/\(NEEDED\).*\[(.+)\]/g)].map((m) => m[1]));
  for (const [, lib, path] of execFileSync('ldd', [bin], { encoding: 'utf8' }).matchAll(/^\s*(\S+) => (\S+)/gm)) {
    if (!needed.has(lib)) continue;  // only direct dependencies: the packages pull in the rest
    let pkg = '?';
    for (const p of [path, realpathSync(path)]) {
      try {
        pkg = execFileSync('dpkg', ['-S', p], { encoding: 'utf8', stdio: ['ignore', 'pipe', 'ignore'] })
          .split('\n')[0].split(':')[0];
        break;
      } catch { /* try the resolved path */ }
    }
    check(covered.has(pkg), `${bin} needs ${lib} (Debian package ${pkg}): add it to RUNTIME_PKGS in scripts/deps.sh`);
  }
} else if (bin) {
  console.log(`(no ${bin}: shared-library check skipped)`);
}

if (failures.length) {
  console.error(`docker files out of sync (${failures.length}):\n- ` + failures.join('\n- '));
  process.exit(1);
}
console.log('docker files in sync: Dockerfiles, compose.yaml, entrypoint, deps.sh, dockerfilelint');
