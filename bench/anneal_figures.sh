#!/usr/bin/env bash
# Rebuilds the paper's figures 7-9 for our annealer (see bench/bench_anneal.cpp): builds the
# 513 x 513 post crop of tests/data/trinidad.nc around Blanca Peak (the crop of
# ../shared/reference/anchors.md) as a TIN, runs bench_anneal on cow, bunny and the crop, and draws
# docs/anneal-hausdorff.svg from the CSV. Not part of CI (minutes of CPU).
#   bench/anneal_figures.sh BUILD_DIR [MOVES] [OUT_DIR]
set -euo pipefail
build=${1:?usage: bench/anneal_figures.sh BUILD_DIR [MOVES] [OUT_DIR]}
moves=${2:-20000}
out=${3:-/tmp/sa-bench}
root=$(cd "$(dirname "$0")/.." && pwd)
mkdir -p "$out"
# Blanca Peak (37.5775 N, 105.4856 W) is post (618, 507) of the 3-arc-second grid; 256 posts around it.
gdal_translate -q -srcwin 362 251 513 513 -of GTiff "$root/tests/data/trinidad.nc" "$out/blanca513.tif"
"$build/service/terrain-lod" triangulate "$out/blanca513.tif" --crs EPSG:4326 --z-units ft --out "$out/blanca513.ply" > /dev/null
nice -n 10 "$build/bench/bench_anneal" --meshes cow,bunny --ratios ${ratios:-1,2,5,10} --moves "$moves" --csv "$out/general.csv" > "$out/general.md" &
nice -n 10 "$build/bench/bench_anneal" --meshes terrain --terrain "$out/blanca513.ply" --ratios ${ratios:-1,2,5,10} --moves "${terrain_moves:-$moves}" --csv "$out/terrain.csv" > "$out/terrain.md" &
wait
{ cat "$out/general.csv"; tail -n +2 "$out/terrain.csv"; } > "$out/all.csv"
python3 "$root/bench/anneal_plot.py" "$out/all.csv" "$root/docs/anneal-hausdorff.svg"
cat "$out/general.md" "$out/terrain.md"
