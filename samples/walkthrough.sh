#!/usr/bin/env bash
# A first session with the terrain-lod REST API in plain curl, against a running server:
#
#   terrain-lod serve --data /tmp/terrain-data --port 8080 &
#   bash samples/walkthrough.sh http://127.0.0.1:8080
#
# Uploads samples/blanca.asc (a DEM around Blanca Peak, Colorado), waits for the build, reads
# layer.json and one tile, asks for the mesh of a small box at full resolution, refines a box
# around the summit, and prints what each step answered. Every step checks its HTTP status and
# stops the script on any other, so the tests run this file as it is. For a server started with
# --token, set TOKEN=... in the environment. The terrain is kept: open BASE_URL/ to see it.
set -euo pipefail
base=${1:-http://127.0.0.1:8080}
base=${base%/}
here=$(cd "$(dirname "$0")" && pwd)
auth=()
if [ -n "${TOKEN:-}" ]; then auth=(-H "Authorization: Bearer $TOKEN"); fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

# call EXPECTED_STATUS CURL_ARGS...: runs curl, prints the status, fails on any other status.
# The body is left in $tmp/body, the headers in $tmp/head.
call() {
  local want=$1; shift
  echo "\$ curl $(printf '%q ' "$@")"
  local got
  got=$(curl -sS -o "$tmp/body" -D "$tmp/head" -w '%{http_code}' "$@")
  echo "  -> HTTP $got"
  if [ "$got" != "$want" ]; then
    echo "walkthrough: expected HTTP $want, got $got:" >&2
    cat "$tmp/body" >&2; echo >&2
    exit 1
  fi
}
# field EXPR: a value from the JSON body ($tmp/body), e.g. field 'd["id"]'.
field() { python3 -c "import json,sys; d=json.load(open(sys.argv[1])); print($1)" "$tmp/body"; }

echo "== 1. is it up?"
call 200 "$base/healthz"

echo "== 2. upload samples/blanca.asc (ESRI ASCII grid; the .prj is not sent, so name the CRS)"
call 202 --data-binary "@$here/blanca.asc" "${auth[@]}" "$base/v1/terrains?format=raster&crs=EPSG:4326&name=blanca"
terrain=$(field 'd["id"]')
job=$(field 'd["job"]')
echo "  terrain $terrain, job $job"

echo "== 3. poll the build job until it is done"
for _ in $(seq 1 600); do
  call 200 "$base$job" >/dev/null
  state=$(field 'd["state"]')
  echo "  $state $(field 'd.get("stage","")') $(field 'round(100*d.get("progress",0))')%"
  case "$state" in
    done) break ;;
    failed|cancelled) echo "walkthrough: the build $state: $(field 'd.get("error")')" >&2; exit 1 ;;
  esac
  sleep 0.5
done
[ "$state" = done ] || { echo "walkthrough: the build did not finish in 5 minutes" >&2; exit 1; }

echo "== 4. the terrain record: bounds, counts, levels, measured error"
call 200 "$base/v1/terrains/$terrain"
field '"  bounds %s\n  %d posts -> %d TIN triangles, levels %d-%d, error %.2f m at the deepest level" % (d["bounds"], d["counts"]["input_points"], d["counts"]["triangles"], d["levels"]["min_zoom"], d["levels"]["max_zoom"], d["measured_error"])'

echo "== 5. layer.json (what CesiumTerrainProvider reads: point it at $base/v1/terrains/$terrain/)"
call 200 "$base/v1/terrains/$terrain/layer.json"
field '"  version %s, levels %d-%d, tiles %s" % (d["version"], d["minzoom"], d["maxzoom"], d["tiles"][0])'
# The first tile of the deepest level, from layer.json "available".
tile=$(field '"%d/%d/%d" % (d["maxzoom"], d["available"][-1][0]["startX"], d["available"][-1][0]["startY"])')
version=$(field 'd["version"]')

echo "== 6. one quantized-mesh tile ($tile)"
call 200 -H 'Accept-Encoding: gzip' "$base/v1/terrains/$terrain/$tile.terrain?v=$version"
grep -i -E '^(content-type|content-encoding|etag|cache-control):' "$tmp/head" | sed 's/^/  /'
python3 - "$tmp/body" <<'EOF'
import gzip, struct, sys
raw = open(sys.argv[1], "rb").read()
data = gzip.decompress(raw) if raw[:2] == b"\x1f\x8b" else raw
# quantized-mesh-1.0 header: centre (3 doubles), min/max height (2 floats), bounding sphere
# (4 doubles), horizon occlusion point (3 doubles), then the vertex count (uint32).
min_h, max_h = struct.unpack_from("<2f", data, 24)
(vertices,) = struct.unpack_from("<I", data, 88)
print(f"  {len(raw)} bytes on the wire, {len(data)} decoded: {vertices} vertices, heights {min_h:.1f}-{max_h:.1f} m")
EOF

echo "== 7. the mesh inside a 600 m box on the summit at full resolution (max_error=0)"
box='-105.4890,37.5740,-105.4825,37.5795'
call 200 "$base/v1/terrains/$terrain/mesh?bbox=$box&max_error=0"
field '"  %d vertices, %d triangles, max error %.3f m, highest vertex %.2f m" % (len(d["vertices"]), len(d["triangles"]), d["max_error"], max(v[2] for v in d["vertices"]))'

echo "== 8. refine a 2 km box around the summit to 0.5 m (the build stops at its target error)"
call 201 -X POST -H 'Content-Type: application/json' "${auth[@]}" \
  -d '{"bbox":[-105.4958,37.5667,-105.4758,37.5867],"max_error":0.5}' "$base/v1/terrains/$terrain/refinements"
field '"  refinement %s: version %d, %.2f s" % (d["id"], d["version"], d["seconds"])'

echo "== 9. layer.json again: a new version, so tile URLs change and caches fetch the new tiles"
call 200 "$base/v1/terrains/$terrain/layer.json"
field '"  version %s, levels %d-%d" % (d["version"], d["minzoom"], d["maxzoom"])'
deep=$(field '"%d/%d/%d" % (d["maxzoom"], d["available"][-1][0]["startX"], d["available"][-1][0]["startY"])')
version=$(field 'd["version"]')

echo "== 10. a tile of the refined level ($deep)"
call 200 -H 'Accept-Encoding: gzip' "$base/v1/terrains/$terrain/$deep.terrain?v=$version"
echo "  $(wc -c < "$tmp/body") bytes"

echo "== done: open $base/?terrain=$terrain in a browser to see it (wireframe, before/after, draw a box)"
