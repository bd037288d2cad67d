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
