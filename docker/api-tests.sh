#!/bin/sh
# Runs the headless API suite against the external server at $YOUBOT_URL (tests/api/harness.mjs):
# every tests/api/*.test.mjs file, one after another, because they share that one server (a file
# that loads a scene or engages the e-stop must not race another). Exit 0 only if all passed.
set -u
[ -d tests/api ] || cd /opt/youbot   # the image's WORKDIR; from a checkout, run it at the top
: "${YOUBOT_URL:?set YOUBOT_URL, e.g. http://127.0.0.1:18080}"
echo "api-tests: node $(node --version) against $YOUBOT_URL"
rc=0; n=0; failed=""
for f in tests/api/*.test.mjs; do
  n=$((n + 1))
  node --test --test-reporter=spec "$f" || { rc=1; failed="$failed $f"; }
done
if [ "$rc" -eq 0 ]; then echo "api-tests: all $n files passed"; else echo "api-tests: FAILED:$failed"; fi
exit "$rc"
