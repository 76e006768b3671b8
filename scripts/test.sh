#!/usr/bin/env bash
# Install uneven with its test and Ray extras, start a local Ray head on loopback
# for the Ray backend test, run the whole test suite, stop Ray. Exit code: pytest's.
set -uo pipefail
cd "$(dirname "$0")/.."
python -m pip install --quiet ".[test,ray,robots]" || exit 1
port=6390
# Ray 2.5x+ refuses to start a head without an authentication token; this one
# lives only in this script's environment.
RAY_AUTH_TOKEN=$(python -c 'import secrets; print(secrets.token_hex(32))')
export RAY_AUTH_TOKEN
ray start --head --node-ip-address=127.0.0.1 --port=$port --num-cpus=2 \
  --include-dashboard=false --disable-usage-stats >/tmp/uneven-ray-start.log 2>&1 \
  || { cat /tmp/uneven-ray-start.log; exit 1; }
RAY_ADDRESS=127.0.0.1:$port python -m pytest
status=$?
ray stop --force >/dev/null 2>&1
exit $status
