#!/usr/bin/env bash
# The main job on the bundled sample data: build, then take samples/blanca.asc (a 300 x 300 DEM
# around Blanca Peak, Colorado) through ingest, triangulation and simplification, and print what
# each step measured. Output goes to build/demo/.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh release
cli=build/release/service/terrain-lod
out=build/demo
mkdir -p "$out"
echo "== info samples/Haystack_Rock.las (LAS 1.2, EPSG:3645)"
"$cli" info samples/Haystack_Rock.las
echo "== info samples/blanca.asc (ESRI ASCII grid, EPSG:4326)"
"$cli" info samples/blanca.asc
echo "== triangulate samples/blanca.asc -> $out/blanca.ply"
"$cli" triangulate samples/blanca.asc --out "$out/blanca.ply"
echo "== simplify to 1 % of the faces with QEM -> $out/blanca_qem.ply"
faces=$(( $("$cli" mesh-info "$out/blanca.ply" | python3 -c 'import json,sys; print(json.load(sys.stdin)["faces"])') / 100 ))
"$cli" simplify "$out/blanca.ply" --faces "$faces" --method qem --out "$out/blanca_qem.ply"
echo "== hausdorff full vs simplified"
"$cli" hausdorff "$out/blanca.ply" "$out/blanca_qem.ply"
echo "== tile samples/blanca.asc -> $out/tiles (quantized-mesh pyramid + layer.json)"
"$cli" tile samples/blanca.asc --out "$out/tiles" --quiet | python3 -c '
import json, sys
d = json.load(sys.stdin)
print("%d tiles, levels 0-%d, %.1f s" % (d["tiles"], d["max_zoom"], d["total_s"]))
for l in d["levels"]:
    print("  z%-2d target %9.1f m  measured %7.1f m  %6d triangles  %3d tiles  %7d bytes" % (
        l["z"], l["target_error_m"], l["measured_error_m"], l["mesh_triangles"], l["tiles"], l["bytes"]))'
echo "== tile-info of one deepest tile"
"$cli" tile-info "$(find "$out/tiles/$("$cli" tile-info --help >/dev/null; ls "$out/tiles" | grep -E '^[0-9]+$' | sort -n | tail -1)" -name '*.terrain' | head -1)" | head -12
