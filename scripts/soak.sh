#!/usr/bin/env bash
# Soak test of `terrain-lod serve` on loopback: a real terrain (samples/blanca.asc) is built, then
# for SECONDS two wrk clients run at once while builds keep running (upload -> build -> delete of
# tests/data/luxembourg.asc, over and over):
#   - tiles: 3/4 of the connections fetch random existing tiles of the pyramid (from layer.json);
#   - mixed: the other 1/4 alternate /mesh by a random bbox inside the terrain (1 in 4 requests)
#     with metadata (the terrain record, layer.json, the terrain list, /healthz).
# Prints wrk's latency (tile p99 = the tiles client), non-2xx responses by status (503 overloaded
# counted apart: deliberate load shedding), socket errors, and the server's resident memory
# (VmRSS from /proc/PID/status every 5 s) with its growth after the warm-up (first 20 %).
# Usage: scripts/soak.sh [seconds=600] [connections=64] [path/to/terrain-lod] [extra serve flags...]
# Bounded: wrk stops after SECONDS, the build loop with it; nothing listens beyond 127.0.0.1.
set -euo pipefail
cd "$(dirname "$0")/.."
secs=${1:-600}
conns=${2:-64}
cli=${3:-build/release/service/terrain-lod}
shift $(( $# < 3 ? $# : 3 ))
work=$(mktemp -d)
pid= builder=
trap '[ -n "$builder" ] && kill "$builder" 2>/dev/null; [ -n "$pid" ] && kill "$pid" 2>/dev/null; wait 2>/dev/null; rm -rf "$work"' EXIT

port=$(python3 -c 'import socket;s=socket.socket();s.bind(("127.0.0.1",0));print(s.getsockname()[1])')
base=http://127.0.0.1:$port
"$cli" serve --data "$work/data" --bind 127.0.0.1 --port "$port" --threads "$conns" --quiet "$@" >"$work/out" 2>"$work/err" &
pid=$!
for _ in $(seq 100); do curl -fs "$base/healthz" >/dev/null && break; sleep 0.1; done

wait_job() {  # job URL -> final state
  local s
  for _ in $(seq 1200); do
    s=$(curl -s "$base$1" | python3 -c 'import json,sys; print(json.load(sys.stdin)["state"])')
    case $s in queued|running) sleep 0.25 ;; *) echo "$s"; return ;; esac
  done
  echo timeout
}
upload() {  # file query -> "terrain-id job-url"
  curl -s -X POST --data-binary @"$1" "$base/v1/terrains?$2" |
    python3 -c 'import json,sys; j=json.load(sys.stdin); print(j["id"], j["job"])'
}

read -r tid job < <(upload samples/blanca.asc "format=raster&crs=EPSG:4326&name=soak&anneal_seconds=1")
state=$(wait_job "$job")
[ "$state" = done ] || { echo "the soak terrain did not build: $state" >&2; curl -s "$base$job" >&2; exit 1; }
curl -s "$base/v1/terrains/$tid/layer.json" >"$work/layer.json"
curl -s "$base/v1/terrains/$tid" >"$work/terrain.json"

# Lua tables of the existing tiles and of the terrain's bounds.
python3 - "$work" "$tid" <<'PY'
import json, sys
work, tid = sys.argv[1:]
layer = json.load(open(work + "/layer.json"))
tiles = []
for z, ranges in enumerate(layer["available"]):
    for r in ranges:
        for x in range(r["startX"], r["endX"] + 1):
            for y in range(r["startY"], r["endY"] + 1):
                tiles.append('"%d/%d/%d"' % (z, x, y))
w, s, e, n = json.load(open(work + "/terrain.json"))["bounds"]
common = """
codes = {}
response = function(status, headers, body) codes[status] = (codes[status] or 0) + 1 end
local threads = {}
setup = function(thread) table.insert(threads, thread) end
init = function(args) math.randomseed(os.time() + math.floor(os.clock() * 1e6)) end
done = function(summary, latency, requests)
  local total = {}
  for _, t in ipairs(threads) do
    local c = t:get("codes")
    for k, v in pairs(c) do total[k] = (total[k] or 0) + v end
  end
  for k, v in pairs(total) do io.write(string.format("status %d: %d\\n", k, v)) end
end
"""
with open(work + "/tiles.lua", "w") as f:
    f.write("local tiles = {%s}\n" % ",".join(tiles))
    f.write(common)
    f.write("""request = function()
  local t = tiles[math.random(#tiles)]
  return wrk.format("GET", "/v1/terrains/%s/" .. t .. ".terrain?v=1.0.1", {["Accept-Encoding"] = "gzip"})
end
""" % tid)
with open(work + "/mixed.lua", "w") as f:
    f.write("local w, s, e, n = %r, %r, %r, %r\n" % (w, s, e, n))
    f.write(common)
    f.write("""local k = 0
local meta = {"/v1/terrains/%s", "/v1/terrains/%s/layer.json", "/v1/terrains", "/healthz"}
request = function()
  k = k + 1
  if k %% 4 == 0 then
    local dx, dy = (e - w) * 0.1, (n - s) * 0.1
    local x, y = w + math.random() * (e - w - dx), s + math.random() * (n - s - dy)
    return wrk.format("GET", string.format("/v1/terrains/%s/mesh?bbox=%%.6f,%%.6f,%%.6f,%%.6f&max_error=20", x, y, x + dx, y + dy))
  end
  return wrk.format("GET", meta[(k %% #meta) + 1])
end
""" % (tid, tid, tid))
print("%d tiles in levels 0-%d; bounds %.4f,%.4f,%.4f,%.4f" % (len(tiles), len(layer["available"]) - 1, w, s, e, n))
PY

# Builds all along: upload, wait, delete, again (the terrain list stays small).
(
  while true; do
    read -r btid bjob < <(upload tests/data/luxembourg.asc "format=raster&crs=EPSG:4326&name=churn&anneal_seconds=1") || exit 0
    s=$(wait_job "$bjob"); echo "$s" >>"$work/builds"
    curl -s -X DELETE "$base/v1/terrains/$btid" >/dev/null
  done
) 2>/dev/null &
builder=$!

# Resident memory every 5 s.
(
  while kill -0 "$pid" 2>/dev/null; do
    echo "$(date +%s) $(awk '/^VmRSS/ {print $2}' /proc/$pid/status)" >>"$work/rss"
    sleep 5
  done
) &
sampler=$!

tile_conns=$(( conns * 3 / 4 )) mixed_conns=$(( conns - conns * 3 / 4 ))
echo "== $(nproc) cores, load average before: $(cut -d' ' -f1-3 /proc/loadavg); ${secs}s, $tile_conns tile + $mixed_conns mixed connections"
wrk -t1 -c"$mixed_conns" -d"${secs}s" --timeout 10s --latency -s "$work/mixed.lua" "$base" >"$work/mixed.out" 2>&1 &
mixed=$!
wrk -t1 -c"$tile_conns" -d"${secs}s" --timeout 10s --latency -s "$work/tiles.lua" "$base" >"$work/tiles.out" 2>&1
wait "$mixed"
kill "$builder" 2>/dev/null || true; wait "$builder" 2>/dev/null || true; builder=
kill "$sampler" 2>/dev/null || true

echo "== tiles client"; cat "$work/tiles.out"
echo "== mixed client (/mesh 1 in 4, metadata)"; cat "$work/mixed.out"
echo "== builds during the run: $(grep -c . "$work/builds" 2>/dev/null || echo 0) ($(sort "$work/builds" 2>/dev/null | uniq -c | tr '\n' ' '))"
python3 - "$work" <<'PY'
import re, sys
work = sys.argv[1]
bad = shed = 0
for name in ("tiles", "mixed"):
    text = open("%s/%s.out" % (work, name)).read()
    for code, n in re.findall(r"status (\d+): (\d+)", text):
        code, n = int(code), int(n)
        if code == 503: shed += n
        elif not 200 <= code < 300: bad += n
    m = re.search(r"Socket errors: (.*)", text)
    if m: print("%s socket errors: %s" % (name, m.group(1)))
print("non-2xx responses other than 503: %d; 503 (deliberate shedding): %d" % (bad, shed))
rss = [(int(t), int(k)) for t, k in (l.split() for l in open(work + "/rss") if len(l.split()) == 2)]
if rss:
    t0 = rss[0][0]
    warm = rss[max(1, len(rss) // 5)][1]
    after = [k for t, k in rss[len(rss) // 5:]]
    print("VmRSS samples (s, MiB): " + " ".join("%d:%.0f" % (t - t0, k / 1024) for t, k in rss[:: max(1, len(rss) // 20)]))
    print("VmRSS after warm-up %.0f MiB, max after %.0f MiB, last %.0f MiB: growth %.1f %%" %
          (warm / 1024, max(after) / 1024, rss[-1][1] / 1024, 100.0 * (max(after) - warm) / warm))
PY
