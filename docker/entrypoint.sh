#!/bin/sh
# Entrypoint of the youbot-server image: maps environment variables to the server's options
# (../shared/docs/contracts.md, "Programs"); arguments given to `docker run IMAGE ...` come last
# and so override them. YOUBOT_TOKEN and YOUBOT_VIEWER_TOKEN are read by the server itself from
# the environment, so they never show up on a command line (ps, docker inspect of the args).
#
#   YOUBOT_BACKEND       --backend        sim | ros                       (image default: sim)
#   YOUBOT_SCENE         --scene          scene JSON file               (default: built-in demo)
#   YOUBOT_HOST          --host           listen address                (image default: 0.0.0.0)
#   YOUBOT_PORT          --port           listen port                   (image default: 8080)
#   YOUBOT_SPEED         --speed          simulation time factor, 0 = as fast as possible
#   YOUBOT_SEED          --seed           seed of the simulation's noise
#   YOUBOT_DATA_DIR      --data-dir       persisted data (a volume)     (image default: /var/lib/youbot)
#   YOUBOT_ALLOW_ORIGIN  --allow-origin   extra allowed browser Origin
#   YOUBOT_WEB_DIR       --web-dir        dashboard files               (default: /opt/youbot/web)
#   YOUBOT_TOKEN, YOUBOT_VIEWER_TOKEN     operator / read-only token (read by the server)
set -eu

set -- \
  --backend "${YOUBOT_BACKEND:-sim}" \
  --host "${YOUBOT_HOST:-0.0.0.0}" \
  --port "${YOUBOT_PORT:-8080}" \
  --speed "${YOUBOT_SPEED:-1}" \
  --seed "${YOUBOT_SEED:-1}" \
  --data-dir "${YOUBOT_DATA_DIR:-/var/lib/youbot}" \
  --web-dir "${YOUBOT_WEB_DIR:-/opt/youbot/web}" \
  ${YOUBOT_SCENE:+--scene "$YOUBOT_SCENE"} \
  ${YOUBOT_ALLOW_ORIGIN:+--allow-origin "$YOUBOT_ALLOW_ORIGIN"} \
  "$@"

exec /opt/youbot/bin/youbot-server "$@"
