#!/usr/bin/env bash
# HTTP benchmark of `reorient serve` (Debian's wrk + python3):
#   * GET /api/health and GET /api/jobs with 100 jobs stored: requests/s, p50 and p99 latency;
#   * SSE fan-out: 20 clients follow one job that logs 1000 metrics/s (bench/sse_fanout.py).
# Usage: bench/server_bench.sh [BUILD_DIR]   (env: DURATION=10 CONNECTIONS=32 THREADS=2)
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD=${1:-${BUILD:-build}}
BIN="$BUILD/reorient"
DURATION=${DURATION:-10}
CONNECTIONS=${CONNECTIONS:-32}
THREADS=${THREADS:-2}
command -v wrk > /dev/null || { echo "server_bench: wrk is not installed (apt-get install wrk)"; exit 2; }
[ -x "$BIN" ] || { echo "server_bench: no $BIN (build first)"; exit 2; }

WORK=$(mktemp -d /tmp/reorient-server-bench.XXXXXX)
SERVER_PID=
JOB_PID=
cleanup() {
  set +e
  if [ -n "$JOB_PID" ]; then kill -9 "$JOB_PID" 2> /dev/null; fi
  if [ -n "$SERVER_PID" ]; then
    kill "$SERVER_PID" 2> /dev/null
    wait "$SERVER_PID" 2> /dev/null
  fi
  rm -rf "$WORK"
}
trap cleanup EXIT

"$BIN" serve --port 0 --data "$WORK/data" --max-jobs 1 --grace 1 > "$WORK/out.txt" 2> "$WORK/err.txt" &
SERVER_PID=$!
for _ in $(seq 100); do grep -q "serving on" "$WORK/out.txt" 2> /dev/null && break; sleep 0.1; done
PORT=$(grep -o '127\.0\.0\.1:[0-9]*' "$WORK/out.txt" | head -1 | cut -d: -f2)
URL="http://127.0.0.1:$PORT"
echo "server_bench: $URL (data $WORK/data)"

# 100 stored jobs: one held running by a FIFO mesh, 99 queued behind it (--max-jobs 1).
mkfifo "$WORK/gate.obj"
post() { curl -sf -X POST -H 'Content-Type: application/json' -d "$1" "$URL/api/jobs" > /dev/null; }
post "{\"kind\":\"assets.sample\",\"config\":{\"mesh_path\":\"$WORK/gate.obj\",\"num_points\":100}}"
for i in $(seq 99); do post "{\"kind\":\"assets.sample\",\"config\":{\"num_points\":$((100 + i))}}"; done
for _ in $(seq 100); do
  JOB_PID=$(curl -sf "$URL/api/jobs/1" | python3 -c 'import json,sys; print(json.load(sys.stdin)["pid"] or "")')
  [ -n "$JOB_PID" ] && break
  sleep 0.1
done
TOTAL=$(curl -sf "$URL/api/jobs?limit=1" | python3 -c 'import json,sys; print(json.load(sys.stdin)["total"])')
echo "server_bench: $TOTAL jobs stored"

run_wrk() {  # path label
  local out
  out=$(wrk -t"$THREADS" -c"$CONNECTIONS" -d"${DURATION}s" --latency "$URL$1")
  python3 - "$2" "$out" << 'EOF'
import json, re, sys
label, text = sys.argv[1], sys.argv[2]
def ms(v):
    n, unit = float(re.match(r"[\d.]+", v).group()), re.search(r"[a-z]+$", v).group()
    return round(n * {"us": 1e-3, "ms": 1.0, "s": 1e3}[unit], 3)
rps = float(re.search(r"Requests/sec:\s+([\d.]+)", text).group(1))
p50 = ms(re.search(r"\s50%\s+(\S+)", text).group(1))
p99 = ms(re.search(r"\s99%\s+(\S+)", text).group(1))
errors = re.search(r"Non-2xx or 3xx responses: (\d+)", text)
print(json.dumps({"bench": "server_http", "endpoint": label, "requests_per_s": rps,
                  "p50_ms": p50, "p99_ms": p99,
                  "non_2xx": int(errors.group(1)) if errors else 0}))
EOF
}
run_wrk /api/health "GET /api/health"
run_wrk "/api/jobs?limit=100" "GET /api/jobs (100 jobs)"

python3 bench/sse_fanout.py --server "$URL" --data "$WORK/data" --clients 20 --rate 1000 \
  --seconds "$DURATION"

# Leave nothing running: cancel the queued jobs and the held one.
for id in $(seq 100); do curl -s -X POST "$URL/api/jobs/$id/cancel" > /dev/null || true; done
sleep 1.5
