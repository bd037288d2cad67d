#!/usr/bin/env bash
# Runs samples/walkthrough.sh as a new user would, against the real server on a free port with a
# temp data dir, so the README's walkthrough cannot go stale. The script checks every step's HTTP
# status itself; this also checks that all ten steps ran and that the server ended up with the
# refined terrain the script claims.   usage: walkthrough_test.sh TERRAIN_LOD SAMPLES_DIR
set -euo pipefail
bin=$1 samples=$2
work=$(mktemp -d)
server=
cleanup() { if [ -n "$server" ]; then kill "$server" 2>/dev/null || true; wait "$server" 2>/dev/null || true; fi; rm -rf "$work"; }
trap cleanup EXIT

"$bin" serve --data "$work/data" --port 0 --quiet >"$work/out" 2>"$work/log" &
server=$!
for _ in $(seq 1 200); do grep -q '"port"' "$work/out" 2>/dev/null && break; sleep 0.05; done
port=$(python3 -c 'import json,sys; print(json.loads(open(sys.argv[1]).readline())["port"])' "$work/out")
base=http://127.0.0.1:$port

if ! bash "$samples/walkthrough.sh" "$base" | tee "$work/walk"; then
  echo "FAIL: samples/walkthrough.sh stopped (server log below)"; cat "$work/log"; exit 1
fi
fail=0
for step in $(seq 1 10); do
  grep -q "^== $step\. " "$work/walk" || { echo "FAIL: step $step did not run"; fail=1; }
done
n=$(grep -c -- '-> HTTP ' "$work/walk")
[ "$n" -ge 9 ] || { echo "FAIL: only $n HTTP calls shown"; fail=1; }
# What the server holds afterwards, asked independently of the script.
terrain=$(python3 -c 'import json,sys; print(json.load(sys.stdin)["terrains"][0]["id"])' < <(curl -sS "$base/v1/terrains"))
curl -sS "$base/v1/terrains/$terrain/refinements" | python3 -c '
import json, sys
d = json.load(sys.stdin)
assert len(d["refinements"]) == 1 and d["version"] == 2, d
assert d["refinements"][0]["max_error"] == 0.5, d
print("ok: the server holds one refinement, version 2")' || fail=1
# The tiles the walkthrough's refinement produced cover their rectangles (no holes in a globe).
python3 "$(dirname "$0")/tile_coverage.py" "$base" "$terrain" || fail=1
exit $fail
