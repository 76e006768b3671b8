#!/usr/bin/env bash
# The test command (README, .ci/run): install uneven with its test, Ray and ocp extras,
# start a private local Ray head for the Ray backend test, run the whole suite,
# stop that head. Exit code: pytest's (1 if set-up failed).
#
# Safe on a shared machine: every Ray port is a free one picked now (bound to
# port 0 by the OS), Ray's temporary directory and the logs are in a fresh
# mktemp directory (removed at the end), and only the head this script started
# is stopped (its process group; never `ray stop`, which stops every Ray on the
# machine). Extra set-up steps (e.g. a browser for a UI test) go in "set-up".
set -uo pipefail
cd "$(dirname "$0")/.."

work=$(mktemp -d "${TMPDIR:-/tmp}/uneven-test.XXXXXX") || exit 1
ray_pid=""

stop_ray() {
  # SIGTERM to the head's process group: `ray start --block` then shuts down the
  # processes it started (they also die with it: Ray's kernel fate-sharing);
  # whatever is left of the group after 30 s gets SIGKILL.
  if [ -n "$ray_pid" ]; then
    kill -TERM -- "-$ray_pid" 2>/dev/null
    (sleep 30; kill -KILL -- "-$ray_pid" 2>/dev/null) &
    local timer=$!
    wait "$ray_pid" 2>/dev/null
    kill "$timer" 2>/dev/null
    kill -KILL -- "-$ray_pid" 2>/dev/null
  fi
  ray_pid=""
}
cleanup() {
  stop_ray
  rm -rf "$work"
}
trap cleanup EXIT
trap 'exit 130' INT
trap 'exit 143' TERM

# --- set-up ------------------------------------------------------------------
python -m pip install --quiet ".[test,ray,robots,ocp]" || exit 1
# tests/test_viewer.py drives a headless Chromium from the distribution (it skips without one)
if ! command -v chromium >/dev/null 2>&1 && command -v apt-get >/dev/null 2>&1; then
  sudo=""; [ "$(id -u)" = 0 ] || sudo="sudo -n"
  { $sudo apt-get update -qq && DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq chromium; } >/dev/null 2>&1 \
    || echo "test.sh: could not install chromium; the browser test will be skipped" >&2
fi

# --- a private Ray head --------------------------------------------------------
# nine distinct free ports on loopback, held open together so they differ (the
# dashboard process runs even with --include-dashboard=false, on 8265 by default)
read -r gcs node_manager object_manager client agent_listen agent_grpc metrics runtime_env dashboard < <(
  python - <<'EOF'
import socket
socks = [socket.socket() for _ in range(9)]
for s in socks:
    s.bind(("127.0.0.1", 0))
print(*(s.getsockname()[1] for s in socks))
for s in socks:
    s.close()
EOF
) || exit 1
# Ray 2.5x+ refuses to start a head without an authentication token; this one
# lives only in this script's environment.
RAY_AUTH_TOKEN=$(python -c 'import secrets; print(secrets.token_hex(32))')
export RAY_AUTH_TOKEN
# setsid: the head leads its own process group, which stop_ray signals; no
# drain wait on SIGTERM (nothing here needs one). `python -m`: the head, and so
# its workers, run on this python, which has uneven installed.
RAY_GRACEFUL_SHUTDOWN_DRAIN_TIMEOUT_S=0 setsid python -m ray.scripts.scripts start --head --block --node-ip-address=127.0.0.1 --port="$gcs" \
  --node-manager-port="$node_manager" --object-manager-port="$object_manager" \
  --ray-client-server-port="$client" --dashboard-agent-listen-port="$agent_listen" \
  --dashboard-agent-grpc-port="$agent_grpc" --metrics-export-port="$metrics" \
  --runtime-env-agent-port="$runtime_env" --dashboard-port="$dashboard" \
  --temp-dir="$work/ray" --num-cpus=2 --include-dashboard=false --disable-usage-stats >"$work/ray-start.log" 2>&1 &
ray_pid=$!
# the head is up once it has written its address into its temporary directory
for _ in $(seq 1 120); do
  [ -s "$work/ray/ray_current_cluster" ] && break
  kill -0 "$ray_pid" 2>/dev/null || break
  sleep 1
done
if [ ! -s "$work/ray/ray_current_cluster" ]; then
  echo "scripts/test.sh: the Ray head did not start; its log:" >&2
  cat "$work/ray-start.log" >&2
  exit 1
fi

# --- the suite -----------------------------------------------------------------
# on pytest-xdist workers: two by default (not one per core: the machine may be shared), or
# UNEVEN_TEST_WORKERS; tests that share a module fixture are grouped (xdist_group) and run on one
# worker (--dist loadgroup). Arguments after the script's name are pytest's and come last, so
# `bash scripts/test.sh -n 0` runs in this process and `-m "not slow"` is the fast subset.
workers=${UNEVEN_TEST_WORKERS:-2}
RAY_ADDRESS="127.0.0.1:$gcs" python -m pytest -n "$workers" --dist loadgroup "$@"
status=$?
stop_ray
exit $status
