#!/usr/bin/env bash
# Side by side in one run, on the 513 x 513 post crop of tests/data/trinidad.nc around Blanca Peak
# (the crop of ../shared/reference/anchors.md) at the given triangle counts: Delatin 0.2 and
# meshoptimizer 1.3 (npm, bench/anchors/compare.mjs) beside our QEM and simulated annealing from
# QEM. Every mesh is measured by the vertical error at every post and by our `hausdorff` command
# (two-sided, Metro-style) against the full-resolution TIN.
#   bench/anchors/run.sh [BUILD_DIR] [COUNTS] [SA_SECONDS]
set -euo pipefail
cd "$(dirname "$0")/../.."
build=${1:-build/release}
counts=${2:-5244,10487}
sa_seconds=${3:-20}
cli=$build/service/terrain-lod
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
(cd bench/anchors && npm ci --no-audit --no-fund --silent 2>/dev/null || npm install --no-audit --no-fund --silent)
gdal_translate -q -srcwin 362 251 513 513 -of GTiff tests/data/trinidad.nc "$out/crop.tif"
"$cli" triangulate "$out/crop.tif" --crs EPSG:4326 --z-units ft --out "$out/tin.ply" >/dev/null
node bench/anchors/compare.mjs "$out/tin.ply" 513 513 "$out" "$counts" >"$out/npm.jsonl"
for t in ${counts//,/ }; do
  "$cli" simplify "$out/tin.ply" --faces "$t" --method qem --out "$out/qem-$t.ply" >"$out/qem-$t.json"
  "$cli" simplify "$out/tin.ply" --faces "$t" --method sa --init qem --time-limit "$sa_seconds" --out "$out/sa-$t.ply" >"$out/sa-$t.json"
  for m in delatin meshopt; do "$cli" hausdorff "$out/tin.ply" "$out/$m-$t.ply" >"$out/$m-$t.hd.json"; done
done
python3 - "$out" "$counts" <<'PY'
import json, sys
out, counts = sys.argv[1], [int(c) for c in sys.argv[2].split(',')]
npm = {}
for line in open(f'{out}/npm.jsonl'):
    r = json.loads(line); npm[(r['method'], r['target'])] = r
print('| triangles | method | triangles out | time ms | 3D Hausdorff m | vertical max m | vertical RMS m | flipped (xy) | posts outside |')
print('|---|---|---|---|---|---|---|---|---|')
for t in counts:
    rows = []
    for key, name in (('delatin', 'Delatin 0.2 (npm)'), ('meshoptimizer', 'meshoptimizer 1.3 (npm)')):
        r = npm[(key, t)]
        hd = json.load(open(f'{out}/{"delatin" if key == "delatin" else "meshopt"}-{t}.hd.json'))
        v = r['vertical']
        rows.append((name, r['triangles'], r['ms'], hd['hausdorff'], v['max'], v['rms'], r['flipped'], v['outside']))
    for m, name in (('qem', 'ours: QEM'), ('sa', 'ours: SA from QEM')):
        j = json.load(open(f'{out}/{m}-{t}.json'))
        v = j['vertical']
        # time_ms: progressive mesh construction, the greedy run and (SA) the annealing with its guard
        rows.append((name, j['output']['faces'], j['time_ms'], j['hausdorff'], v['max_at_posts'],
                     v['rms_at_posts'], v['flipped_triangles'], v['posts_outside']))
    for r in rows:
        print(f'| {t:,} | {r[0]} | {r[1]:,} | {r[2]:.0f} | {r[3]:.2f} | {r[4]:.2f} | {r[5]:.2f} | {r[6]} | {r[7]} |')
PY
