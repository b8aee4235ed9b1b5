# The server on the simulated robot plus the headless API suite against it; the suite's exit code
# is the result:
#   docker compose -f docker/compose.yaml up --abort-on-container-exit --exit-code-from api-tests
# (docker/run-compose-test.sh builds the images first and does exactly this.)
#
# Networking: both services use the host's network stack (network_mode: host) and talk over
# 127.0.0.1:${YOUBOT_PORT}. The engine on our machines runs without a bridge and without iptables
# (dockerd --bridge=none --iptables=false: no NAT is possible in this sandbox), so a compose
# network would have no connectivity; host networking works everywhere and is what the builds use
# too. Hence a port unlikely to clash with a developer's server (18080, not 8080), and the server
# binds 127.0.0.1 only, not all of the host's interfaces.
# Works with Compose v2 (`docker compose`) and Debian 12's docker-compose 1.29.

x-tokens: &tokens
  YOUBOT_TOKEN: ${YOUBOT_TOKEN:-compose-test-operator-token}
  YOUBOT_VIEWER_TOKEN: ${YOUBOT_VIEWER_TOKEN:-compose-test-viewer-token}

services:
  server:
    image: ${YOUBOT_SERVER_IMAGE:-youbot-server:local}
    build:
      context: ..
      dockerfile: docker/Dockerfile
      network: host
      args:
        EXTRA_CA_CERTS: ${EXTRA_CA_CERTS:-}
    network_mode: host
    environment:
      <<: *tokens
      YOUBOT_BACKEND: sim
      YOUBOT_HOST: 127.0.0.1
      YOUBOT_PORT: ${YOUBOT_PORT:-18080}
      YOUBOT_SPEED: ${YOUBOT_SPEED:-0}
      YOUBOT_SEED: ${YOUBOT_SEED:-1}
      YOUBOT_DATA_DIR: /var/lib/youbot
    volumes:
      - youbot-data:/var/lib/youbot
    healthcheck:
      test: ["CMD-SHELL", "curl -fsS -o /dev/null http://127.0.0.1:$${YOUBOT_PORT}/api/v1/health"]
      interval: 2s
      timeout: 3s
      retries: 30
      start_period: 120s
    stop_grace_period: 20s

  api-tests:
    image: ${YOUBOT_API_TESTS_IMAGE:-youbot-api-tests:local}
    build:
      context: ..
      dockerfile: docker/api-tests.Dockerfile
      network: host
      args:
        EXTRA_CA_CERTS: ${EXTRA_CA_CERTS:-}
    network_mode: host
    environment:
      <<: *tokens
      YOUBOT_URL: http://127.0.0.1:${YOUBOT_PORT:-18080}
    depends_on:
      server:
        condition: service_healthy

volumes:
  youbot-data:
