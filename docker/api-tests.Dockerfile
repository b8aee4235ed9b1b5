# The headless API suite (tests/api, Node's test runner) as an image: Node + the npm packages
# pinned in package-lock.json + the suite, with the API contract (api/) and the models (hw/models)
# beside it for tests that read them. No browser: the api suite needs none. It runs against the
# server named by YOUBOT_URL with YOUBOT_TOKEN (+ YOUBOT_VIEWER_TOKEN); see docker/compose.yaml.
#
#   docker build --network host -f docker/api-tests.Dockerfile -t youbot-api-tests:local .

FROM debian:bookworm AS npm
ENV DEBIAN_FRONTEND=noninteractive
RUN apt-get update -qq \
 && apt-get install -y -qq --no-install-recommends nodejs npm ca-certificates >/dev/null \
 && rm -rf /var/lib/apt/lists/*
# CA certificates the build machine added locally (PEM, e.g. of a TLS-inspecting egress proxy in
# front of the npm registry): docker/run-compose-test.sh passes /usr/local/share/ca-certificates.
# Public certificates, no secret; only this throw-away stage sees them.
ARG EXTRA_CA_CERTS=""
RUN if [ -n "$EXTRA_CA_CERTS" ]; then printf '%s\n' "$EXTRA_CA_CERTS" >>/etc/ssl/certs/ca-certificates.crt; fi
WORKDIR /opt/youbot
COPY package.json package-lock.json ./
RUN npm ci --no-audit --no-fund --ignore-scripts --loglevel=error --cafile=/etc/ssl/certs/ca-certificates.crt

# api/ (the contract, examples) may not exist yet in a checkout: then an empty folder.
FROM debian:bookworm AS assets
COPY . /src/
RUN mkdir -p /src/api

FROM debian:bookworm AS api-tests
ENV DEBIAN_FRONTEND=noninteractive
RUN apt-get update -qq \
 && apt-get install -y -qq --no-install-recommends nodejs ca-certificates >/dev/null \
 && rm -rf /var/lib/apt/lists/* \
 && useradd --system --uid 10001 --user-group --home-dir /opt/youbot --shell /usr/sbin/nologin youbot
WORKDIR /opt/youbot
COPY --from=npm /opt/youbot/node_modules/ node_modules/
COPY package.json package-lock.json ./
COPY --from=assets /src/api/ api/
COPY hw/models/ hw/models/
COPY docker/api-tests.sh /usr/local/bin/youbot-api-tests
COPY tests/api/ tests/api/
USER youbot
ENV YOUBOT_URL=http://127.0.0.1:8080
CMD ["/usr/local/bin/youbot-api-tests"]
