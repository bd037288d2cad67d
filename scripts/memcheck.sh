#!/usr/bin/env bash
# valgrind memcheck on the service's integration path (not in CI: ~5 minutes). Runs
# `terrain-lod serve` under memcheck (a build without sanitizers; RelWithDebInfo gives line numbers
# in the report, Release function names only) and drives one user session with curl: a rejected upload, an upload of
# tests/data/luxembourg.asc and its build, layer.json, tiles, /mesh (JSON and PLY), a refinement,
# its tiles, its removal, the terrain's deletion, /metrics; then SIGTERM (graceful stop, so leaks
# are reported). Fails when memcheck reports any error or a definite leak.
# Usage: scripts/memcheck.sh [path/to/terrain-lod]
set -euo pipefail
cd "$(dirname "$0")/.."
cli=${1:-build/release/service/terrain-lod}
work=$(mktemp -d)
pid=
trap '[ -n "$pid" ] && kill "$pid" 2>/dev/null; rm -rf "$work"' EXIT
port=$(python3 -c 'import socket;s=socket.socket();s.bind(("127.0.0.1",0));print(s.getsockname()[1])')
base=http://127.0.0.1:$port
log=${MEMCHECK_LOG:-$PWD/build/memcheck.log}
valgrind --tool=memcheck --error-exitcode=99 --leak-check=full --show-leak-kinds=definite \
  --errors-for-leak-kinds=definite --num-callers=30 --log-file="$log" \
  "$cli" serve --data "$work/data" --port "$port" --threads 4 --quiet >"$work/out" 2>"$work/err" &
pid=$!
for _ in $(seq 600); do curl -fs "$base/healthz" >/dev/null && break; sleep 0.2; done
step() { printf '%-44s %s\n' "$1" "$2"; }
code() { curl -s -o "$work/body" -w '%{http_code}' "$@"; }
json() { python3 -c "import json,sys; print(json.load(open('$work/body'))$1)"; }

step "upload of a LAS body that is not LAS" "$(code -X POST --data-binary @tests/data/luxembourg.asc "$base/v1/terrains?format=las")"
step "upload luxembourg.asc" "$(code -X POST --data-binary @tests/data/luxembourg.asc "$base/v1/terrains?format=raster&crs=EPSG:4326&anneal_seconds=1")"
tid=$(json '["id"]') job=$(json '["job"]')
for _ in $(seq 1200); do
  code "$base$job" >/dev/null
  s=$(json '["state"]'); case $s in queued|running) sleep 0.5 ;; *) break ;; esac
done
step "build" "$s"
step "layer.json" "$(code "$base/v1/terrains/$tid/layer.json")"
step "tile 0/1/0 (gzip)" "$(code -H 'Accept-Encoding: gzip' "$base/v1/terrains/$tid/0/1/0.terrain")"
step "tile 0/1/0 with extensions, gunzipped" "$(code -H 'Accept: application/vnd.quantized-mesh;extensions=octvertexnormals-metadata' "$base/v1/terrains/$tid/0/1/0.terrain")"
bbox=6.0,49.6,6.1,49.7
step "mesh json" "$(code "$base/v1/terrains/$tid/mesh?bbox=$bbox&max_error=5")"
step "mesh ply" "$(code "$base/v1/terrains/$tid/mesh?bbox=$bbox&max_error=0&format=ply")"
step "refinement" "$(code -X POST -H 'Content-Type: application/json' -d "{\"bbox\":[6.0,49.6,6.1,49.7],\"max_error\":0}" "$base/v1/terrains/$tid/refinements")"
rid=$(json '["id"]')
step "layer.json after the refinement" "$(code "$base/v1/terrains/$tid/layer.json")"
step "tile 8/264/198 (refined box)" "$(code "$base/v1/terrains/$tid/8/264/198.terrain")"
step "delete the refinement" "$(code -X DELETE "$base/v1/terrains/$tid/refinements/$rid")"
step "delete the terrain" "$(code -X DELETE "$base/v1/terrains/$tid")"
step "metrics" "$(code "$base/metrics")"
kill -TERM "$pid"
set +e
wait "$pid"
rc=$?
set -e
pid=
grep -E "ERROR SUMMARY|definitely lost|indirectly lost|possibly lost|still reachable" "$log" || true
echo "memcheck exit status $rc (99 = errors or definite leaks); full log: $log"
exit $rc
