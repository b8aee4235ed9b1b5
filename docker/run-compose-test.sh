#!/usr/bin/env bash
# Builds the two images and runs the headless API suite against the server in docker compose, on a
# Debian 12 machine like ours where no container registry is reachable (only Debian's apt mirror
# and npm). From a fresh clone, as root or a sudoer:
#
#   docker/run-compose-test.sh
#
# What it does, each step only if needed:
#   1. installs Debian's docker.io (dockerd + CLI), docker-compose (Compose 1.29; Debian 12 has no
#      compose plugin) and debootstrap;
#   2. starts a Docker engine if none answers: nice -n 19 dockerd --iptables=false --ip6tables=false
#      --bridge=none (no NAT/bridge in this sandbox, so every build and container uses the host
#      network; the builds inherit the engine's niceness, YOUBOT_DOCKERD_NICE, default 19, not the
#      client's); an engine this script started is stopped again at the end, unless
#      YOUBOT_KEEP_DOCKERD=1 (images and the build cache stay in /var/lib/docker either way);
#   3. builds the base image debian:bookworm with debootstrap --variant=minbase from the machine's
#      own apt mirror, if no such image exists (YOUBOT_REBUILD_BASE=1 forces it);
#   4. builds youbot-server:local (docker/Dockerfile) and youbot-api-tests:local
#      (docker/api-tests.Dockerfile) with `docker build --network host`, JOBS=2;
#   5. runs `compose up --abort-on-container-exit --exit-code-from api-tests`, then removes the
#      containers and the test's data volume;
#   6. prints the image sizes and the timings, and exits with the suite's exit code.
# Environment: YOUBOT_PORT (default 18080), YOUBOT_TOKEN / YOUBOT_VIEWER_TOKEN (test defaults in
# compose.yaml), JOBS (default 2), YOUBOT_KEEP_DOCKERD, YOUBOT_REBUILD_BASE.
set -euo pipefail
cd "$(dirname "$0")/.."

export YOUBOT_PORT=${YOUBOT_PORT:-18080}
JOBS=${JOBS:-2}
BASE_IMAGE=debian:bookworm
SERVER_IMAGE=youbot-server:local
TESTS_IMAGE=youbot-api-tests:local
PROJECT=youbot-compose-test
DOCKERD_LOG=${DOCKERD_LOG:-/var/log/youbot-dockerd.log}
SUDO=""; [ "$(id -u)" -eq 0 ] || SUDO="sudo"
export DOCKER_BUILDKIT=0        # the classic builder: Debian's docker.io has no buildx plugin
export COMPOSE_DOCKER_CLI_BUILD=0

log() { echo "[run-compose-test] $*" >&2; }
t0=$(date +%s)
declare -A took
timed() {  # timed NAME cmd...: runs cmd, records its wall time in seconds
  local name=$1 s; shift; s=$(date +%s)
  "$@"; local rc=$?
  took[$name]=$(( $(date +%s) - s ))
  return $rc
}

# --- 1. packages -------------------------------------------------------------------------------
need=()
command -v dockerd >/dev/null 2>&1 || need+=(docker.io)
command -v docker >/dev/null 2>&1 || need+=(docker.io)
if docker compose version >/dev/null 2>&1; then
  COMPOSE=(docker compose)
else
  command -v docker-compose >/dev/null 2>&1 || need+=(docker-compose)
  COMPOSE=(docker-compose)
fi
command -v debootstrap >/dev/null 2>&1 || need+=(debootstrap)
if [ ${#need[@]} -gt 0 ]; then
  mapfile -t need < <(printf '%s\n' "${need[@]}" | sort -u)
  log "installing ${need[*]}"
  $SUDO env DEBIAN_FRONTEND=noninteractive apt-get update -qq
  $SUDO env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
    "${need[@]}" ca-certificates >/dev/null
fi
DOCKER=(docker)
if ! docker info >/dev/null 2>&1 && [ -n "$SUDO" ]; then DOCKER=(sudo docker); COMPOSE=(sudo "${COMPOSE[@]}"); fi

# --- 2. engine ---------------------------------------------------------------------------------
started_dockerd=""
stop_dockerd() {
  if [ -n "$started_dockerd" ] && [ "${YOUBOT_KEEP_DOCKERD:-0}" != 1 ]; then
    log "stopping the dockerd this script started (pid $started_dockerd)"
    $SUDO kill "$started_dockerd" 2>/dev/null || true
    for _ in $(seq 30); do $SUDO kill -0 "$started_dockerd" 2>/dev/null || break; sleep 1; done
  fi
}
trap stop_dockerd EXIT
if ! "${DOCKER[@]}" info >/dev/null 2>&1; then
  log "starting dockerd (log: $DOCKERD_LOG)"
  # Under nice: the build containers (and the test's) inherit the engine's niceness, not the
  # docker client's, and this machine is shared.
  $SUDO sh -c "setsid nice -n ${YOUBOT_DOCKERD_NICE:-19} dockerd --iptables=false --ip6tables=false --bridge=none \
    >>'$DOCKERD_LOG' 2>&1 </dev/null & echo \$! >/run/youbot-dockerd.pid"
  started_dockerd=$($SUDO cat /run/youbot-dockerd.pid)
  for _ in $(seq 60); do
    [ -S /var/run/docker.sock ] && "${DOCKER[@]}" info >/dev/null 2>&1 && break
    $SUDO kill -0 "$started_dockerd" 2>/dev/null || { tail -20 "$DOCKERD_LOG" >&2; log "dockerd died"; exit 1; }
    sleep 1
  done
  "${DOCKER[@]}" info >/dev/null 2>&1 || { tail -20 "$DOCKERD_LOG" >&2; log "dockerd did not answer in 60 s"; exit 1; }
fi
[ -n "$started_dockerd" ] || log "using the running engine (builds run at its priority, not niced by this script)"
log "engine: $("${DOCKER[@]}" version --format 'server {{.Server.Version}}, client {{.Client.Version}}'); compose: $("${COMPOSE[@]}" version --short 2>/dev/null || "${COMPOSE[@]}" version | head -1)"

# --- 3. base image -----------------------------------------------------------------------------
apt_mirror() {  # the machine's Debian mirror (not the security one), from its apt sources
  local uri
  uri=$(grep -hE '^(deb |URIs:)' /etc/apt/sources.list /etc/apt/sources.list.d/*.list \
          /etc/apt/sources.list.d/*.sources 2>/dev/null |
        grep -oE '(https?|file)://[^ ]+' | grep -E '/debian/?$' | grep -v security | head -1 || true)
  echo "${uri:-http://deb.debian.org/debian}"
}
make_base() {
  local mirror dir security
  mirror=$(apt_mirror); security=${mirror%/debian}/debian-security
  dir=$(mktemp -d /var/tmp/youbot-rootfs.XXXXXX)
  log "debootstrap --variant=minbase bookworm from $mirror"
  $SUDO nice -n 19 debootstrap --variant=minbase bookworm "$dir" "$mirror" >"$dir.log" 2>&1 ||
    { tail -20 "$dir.log" >&2; exit 1; }
  $SUDO sh -c "cat >'$dir/etc/apt/sources.list'" <<EOF
deb $mirror bookworm main
deb $mirror bookworm-updates main
deb $security bookworm-security main
EOF
  # Like the official image: no .deb files or package caches left behind in any layer.
  $SUDO sh -c "cat >'$dir/etc/apt/apt.conf.d/docker-clean'" <<'EOF'
DPkg::Post-Invoke { "rm -f /var/cache/apt/archives/*.deb /var/cache/apt/archives/partial/*.deb /var/cache/apt/*.bin || true"; };
APT::Update::Post-Invoke { "rm -f /var/cache/apt/archives/*.deb /var/cache/apt/archives/partial/*.deb /var/cache/apt/*.bin || true"; };
Dir::Cache::pkgcache ""; Dir::Cache::srcpkgcache "";
EOF
  $SUDO sh -c "rm -rf '$dir'/var/cache/apt/archives/*.deb '$dir'/var/lib/apt/lists/* '$dir'/var/log/*.log"
  $SUDO tar -C "$dir" -c . | "${DOCKER[@]}" import -c 'CMD ["/bin/bash"]' - "$BASE_IMAGE" >/dev/null
  $SUDO rm -rf "$dir" "$dir.log"
}
if [ "${YOUBOT_REBUILD_BASE:-0}" = 1 ] || ! "${DOCKER[@]}" image inspect "$BASE_IMAGE" >/dev/null 2>&1; then
  timed base make_base
else
  log "base image $BASE_IMAGE exists"; took[base]=0
fi

# --- 4. images ---------------------------------------------------------------------------------
build() {  # build IMAGE DOCKERFILE [docker build options]: shows the steps, logs all to a file
  local image=$1 file=$2 logf; shift 2
  logf=$(mktemp /tmp/youbot-docker-build.XXXXXX.log)
  log "building $image from $file (log: $logf)"
  if ! "${DOCKER[@]}" build --network host "$@" -f "$file" -t "$image" . 2>&1 |
       tee "$logf" | { grep -E --line-buffered '^(Step [0-9]+/[0-9]+ : [A-Z]+|Successfully tagged)' || true; }; then
    tail -40 "$logf" >&2
    log "building $image failed (full log: $logf)"
    return 1
  fi
}
# npm in the api-tests build needs the CAs this machine trusts beyond Debian's (e.g. an egress
# proxy's): Debian keeps locally added ones in /usr/local/share/ca-certificates.
EXTRA_CA_CERTS=${EXTRA_CA_CERTS:-$(find /usr/local/share/ca-certificates -name '*.crt' -type f \
                                     -exec cat {} + 2>/dev/null || true)}
export EXTRA_CA_CERTS
timed server_image build "$SERVER_IMAGE" docker/Dockerfile --build-arg JOBS="$JOBS" --build-arg EXTRA_CA_CERTS
timed tests_image build "$TESTS_IMAGE" docker/api-tests.Dockerfile --build-arg EXTRA_CA_CERTS

# --- 5. the compose test -----------------------------------------------------------------------
compose=("${COMPOSE[@]}" -f docker/compose.yaml -p "$PROJECT")
"${compose[@]}" down -v --remove-orphans >/dev/null 2>&1 || true
log "compose up (server on 127.0.0.1:$YOUBOT_PORT, host network)"
set +e
timed compose "${compose[@]}" up --no-build --abort-on-container-exit --exit-code-from api-tests
rc=$?
set -e
"${compose[@]}" down -v --remove-orphans >/dev/null 2>&1 || true

# --- 6. report ---------------------------------------------------------------------------------
echo
echo "images:"
"${DOCKER[@]}" image ls --format '  {{.Repository}}:{{.Tag}}  {{.Size}}' |
  grep -E "^ *($BASE_IMAGE|$SERVER_IMAGE|$TESTS_IMAGE) " | sed "s/^ */  /" || true
echo "timings [s]: base ${took[base]:-0}, server image ${took[server_image]:-?}," \
     "api-tests image ${took[tests_image]:-?}, compose test ${took[compose]:-?}, total $(( $(date +%s) - t0 ))"
echo "compose test: $([ "$rc" -eq 0 ] && echo PASSED || echo "FAILED (exit $rc)")"
exit "$rc"
