# youbot-server in a container: a build stage that sets up and builds with the project's own
# scripts (scripts/deps.sh holds the one Debian package list, scripts/build.sh the one build), and
# a slim runtime stage with the server binary, the dashboard (web/) and the robot/scene models.
#
#   docker build --network host -f docker/Dockerfile -t youbot-server:local .
#   docker run --network host -e YOUBOT_TOKEN=secret -e YOUBOT_PORT=18080 youbot-server:local
#
# The base image debian:bookworm may be a local debootstrap import (docker/run-compose-test.sh).
# Sources live at /opt/youbot in both stages, so the paths compiled into the binary (the web
# assets, hw/models with the built-in demo scene) are valid in the runtime image too.

FROM debian:bookworm AS build
ARG JOBS=2
ENV DEBIAN_FRONTEND=noninteractive
WORKDIR /opt/youbot
# Dependencies first: this layer is rebuilt only when the package list changes.
COPY scripts/deps.sh scripts/deps.sh
RUN scripts/deps.sh && rm -rf /var/lib/apt/lists/*
# Then the sources the server build needs (tests and benchmarks are not built here).
COPY CMakeLists.txt ./
COPY cmake/ cmake/
COPY engine/ engine/
COPY hw/ hw/
COPY server/ server/
COPY tools/ tools/
COPY scripts/build.sh scripts/build.sh
RUN JOBS="${JOBS}" CMAKE_ARGS="-DYOUBOT_BUILD_TESTS=OFF" scripts/build.sh youbot_server \
 && strip build/bin/youbot-server

# The dashboard (web/) with the browser modules it imports (three.js), which scripts/web-deps.sh
# copies from the npm packages pinned in package-lock.json into web/vendor/ (git-ignored, so a
# fresh clone has none): the same script as on a developer's machine, so the list stays in one place.
FROM debian:bookworm AS web
ENV DEBIAN_FRONTEND=noninteractive
RUN apt-get update -qq \
 && apt-get install -y -qq --no-install-recommends nodejs npm ca-certificates >/dev/null \
 && rm -rf /var/lib/apt/lists/*
# CA certificates the build machine added locally (PEM, e.g. of a TLS-inspecting egress proxy in
# front of the npm registry): docker/run-compose-test.sh passes /usr/local/share/ca-certificates.
ARG EXTRA_CA_CERTS=""
RUN if [ -n "$EXTRA_CA_CERTS" ]; then printf '%s\n' "$EXTRA_CA_CERTS" >>/etc/ssl/certs/ca-certificates.crt; fi
ENV npm_config_cafile=/etc/ssl/certs/ca-certificates.crt \
    npm_config_ignore_scripts=true
WORKDIR /src
COPY package.json package-lock.json ./
COPY scripts/web-deps.sh scripts/web-deps.sh
COPY web/ web/
RUN scripts/web-deps.sh && test -s web/vendor/three.module.js

FROM debian:bookworm AS runtime
ENV DEBIAN_FRONTEND=noninteractive
COPY scripts/deps.sh /tmp/deps.sh
RUN /tmp/deps.sh --runtime && rm -rf /var/lib/apt/lists/* /tmp/deps.sh \
 && useradd --system --uid 10001 --user-group --home-dir /var/lib/youbot --shell /usr/sbin/nologin youbot \
 && mkdir -p /var/lib/youbot && chown youbot:youbot /var/lib/youbot
COPY --from=build /opt/youbot/build/bin/youbot-server /opt/youbot/bin/youbot-server
COPY --from=web /src/web/ /opt/youbot/web/
COPY hw/models/ /opt/youbot/hw/models/
COPY docker/entrypoint.sh /usr/local/bin/youbot-entrypoint
# Fails the build when scripts/deps.sh --runtime misses a shared library the server needs.
RUN ldd /opt/youbot/bin/youbot-server | awk '/not found/ {print "missing: " $0; bad=1} END {exit bad}' \
 && /opt/youbot/bin/youbot-server --help >/dev/null

ENV YOUBOT_BACKEND=sim \
    YOUBOT_HOST=0.0.0.0 \
    YOUBOT_PORT=8080 \
    YOUBOT_SPEED=1 \
    YOUBOT_SEED=1 \
    YOUBOT_DATA_DIR=/var/lib/youbot
USER youbot
WORKDIR /var/lib/youbot
VOLUME /var/lib/youbot
EXPOSE 8080
# No --start-period: dockerfilelint 1.8 rejects it (its option regex stops at the hyphen); 12
# retries 5 s apart give a starting server the same minute.
HEALTHCHECK --interval=5s --timeout=3s --retries=12 \
  CMD curl -fsS -o /dev/null "http://127.0.0.1:${YOUBOT_PORT}/api/v1/health" || exit 1
ENTRYPOINT ["/usr/local/bin/youbot-entrypoint"]
CMD []
