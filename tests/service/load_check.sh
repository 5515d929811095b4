#!/usr/bin/env bash
# Load check of the job service (not a ctest; needs `wrk`, Debian package): starts `snowsph serve` on a free
# loopback port with a temporary data dir, finishes a few small jobs, keeps one job running, and drives
# GET /jobs/{id} and GET /jobs with wrk for DURATION seconds each. Prints requests/s, p99 latency and errors.
#   tests/service/load_check.sh [path/to/snowsph] [DURATION_S] [CONNECTIONS]
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
exe=${1:-$here/../../build/service/snowsph}
duration=${2:-20}
conns=${3:-8}
command -v wrk >/dev/null || { echo "load_check: needs wrk (apt-get install wrk)" >&2; exit 2; }
[ -x "$exe" ] || { echo "load_check: no snowsph at $exe" >&2; exit 2; }
data=$(mktemp -d /tmp/snowsph-load-XXXXXX)
"$exe" serve --port 0 --data "$data" --workers 1 --threads-per-job 1 --http-threads "$((conns + 2))" \
  --scenes "$here/../../scenes" >"$data/serve.log" 2>&1 &
pid=$!
trap 'kill "$pid" 2>/dev/null; wait "$pid" 2>/dev/null; rm -rf "$data"' EXIT
port=""
for _ in $(seq 200); do
  port=$(sed -n 's|.*listening on http://127.0.0.1:\([0-9]*\)/.*|\1|p' "$data/serve.log")
  [ -n "$port" ] && break
  sleep 0.05
done
[ -n "$port" ] || { cat "$data/serve.log"; exit 1; }
S=http://127.0.0.1:$port
post() { curl -sf -X POST "$S/jobs" -d "$1" | sed -n 's/.*"jobID": *"\([^"]*\)".*/\1/p'; }
for _ in 1 2 3 4 5; do post '{"preset":"dambreak-2d","end_time":0.02,"resolution":{"dx":0.005}}' >/dev/null; done
# Wait until the small jobs are done, then start one that runs for the whole check.
for _ in $(seq 600); do
  curl -s "$S/jobs?status=successful" | grep -q '"numberMatched": 5' && break
  sleep 0.1
done
id=$(post '{"preset":"dambreak-2d","end_time":30}')
for _ in $(seq 200); do curl -s "$S/jobs/$id" | grep -q '"status": "running"' && break; sleep 0.05; done
echo "load_check: $(nproc) cores, wrk -t2 -c$conns -d${duration}s, one job running ($id)"
run() {
  local name=$1 url=$2 out
  out=$(wrk -t2 -c"$conns" -d"${duration}s" --latency "$url")
  local rps p99 sock non2xx
  rps=$(awk '/^Requests\/sec:/ {print $2}' <<<"$out")
  p99=$(awk '$1 == "99%" {print $2}' <<<"$out")
  sock=$(awk '/Socket errors:/ {gsub(",", ""); print $4 + $6 + $8 + $10}' <<<"$out")
  non2xx=$(awk '/Non-2xx or 3xx responses:/ {print $5}' <<<"$out")
  printf '%-16s requests/s %-10s p99 %-9s errors %s (socket %s, non-2xx %s)\n' "$name" "$rps" "$p99" \
    "$(( ${sock:-0} + ${non2xx:-0} ))" "${sock:-0}" "${non2xx:-0}"
}
run "GET /jobs/{id}" "$S/jobs/$id"
run "GET /jobs" "$S/jobs"
state=$(curl -s "$S/jobs/$id" | sed -n 's/.*"status": *"\([^"]*\)".*/\1/p')
echo "load_check: the job was still '$state' at the end"
