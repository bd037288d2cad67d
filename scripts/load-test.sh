#!/usr/bin/env bash
# Load test of tile serving with wrk: `terrain-lod serve` on a data dir holding one ready terrain
# whose tiles are the real quantized-mesh tile tests/data/qmesh/tile-with-extensions.terrain
# (gzip-compressed, as builds store them) at every address of levels 0-6, and wrk fetching them
# round-robin over keep-alive connections, as a web map does.
# Usage: scripts/load-test.sh [path/to/terrain-lod] [seconds] [connections]
set -euo pipefail
cd "$(dirname "$0")/.."
cli=${1:-build/release/service/terrain-lod}
secs=${2:-30}
conns=${3:-64}
work=$(mktemp -d)
pid=
trap '[ -n "$pid" ] && kill "$pid" 2>/dev/null; rm -rf "$work"' EXIT

tid=0123456789abcdef0123456789abcdef base=fedcba9876543210fedcba9876543210
dir=$work/data/terrains/$tid
mkdir -p "$dir/base-$base" "$work/data/jobs" "$work/data/uploads" "$work/data/tmp"
gzip -c tests/data/qmesh/tile-with-extensions.terrain >"$work/tile.gz"
python3 - "$dir" "$base" "$tid" "$work/tile.gz" <<'PY'
import json, os, shutil, sys
d, base, tid, tile = sys.argv[1:]
avail = []
for z in range(7):
    avail.append([{"startX": 0, "endX": 2 ** (z + 1) - 1, "startY": 0, "endY": 2 ** z - 1}])
    for x in range(2 ** (z + 1)):
        os.makedirs("%s/base-%s/%d/%d" % (d, base, z, x), exist_ok=True)
        for y in range(2 ** z):
            shutil.copyfile(tile, "%s/base-%s/%d/%d/%d.terrain" % (d, base, z, x, y))
json.dump({"tilejson": "2.1.0", "format": "quantized-mesh-1.0", "scheme": "tms", "available": avail},
          open("%s/base-%s/layer.json" % (d, base), "w"))
json.dump({"id": tid, "name": "load", "state": "ready", "job": "", "base": base, "version": 1, "layers": [],
           "options": {"format": "raster", "crs": "EPSG:4326", "target_error": 1.0},
           "summary": {"bounds": [-180, -90, 180, 90], "crs": "EPSG:4326", "input_points": 0, "vertices": 0,
                       "triangles": 0, "min_zoom": 0, "max_zoom": 6, "measured_error": 0, "extra": {}}},
          open(d + "/terrain.json", "w"))
PY
port=$(python3 -c 'import socket;s=socket.socket();s.bind(("127.0.0.1",0));print(s.getsockname()[1])')
"$cli" serve --data "$work/data" --port "$port" --threads "$conns" --quiet >"$work/out" 2>"$work/err" &
pid=$!
for _ in $(seq 100); do curl -fs "http://127.0.0.1:$port/healthz" >/dev/null && break; sleep 0.1; done
cat >"$work/tiles.lua" <<LUA
local n = 0
request = function()
  n = n + 1
  local z = n % 7
  local x = (n * 7919) % (2 ^ (z + 1))
  local y = (n * 104729) % (2 ^ z)
  return wrk.format("GET", string.format("/v1/terrains/$tid/%d/%d/%d.terrain?v=1.0.1", z, x, y),
    {["Accept-Encoding"] = "gzip", ["Accept"] = "application/vnd.quantized-mesh;extensions=octvertexnormals-watermask-metadata"})
end
LUA
echo "== $(nproc) cores, load average before: $(cut -d' ' -f1-3 /proc/loadavg)"
wrk -t"${WRK_THREADS:-2}" -c"$conns" -d"${secs}s" --latency -s "$work/tiles.lua" "http://127.0.0.1:$port"
curl -s "http://127.0.0.1:$port/metrics" | grep -E '^terrain_(tiles_served_total|tile_cache_requests_total|http_requests_total\{route="tile")'
