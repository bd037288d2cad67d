#!/usr/bin/env bash
# Installs the viewer's npm packages (CesiumJS, served by `terrain-lod serve` under /cesium/, and
# playwright-core, which drives Debian's chromium in the browser test) into viewer/node_modules,
# exactly as viewer/package-lock.json pins them. Runs as the calling user (never needs root).
# Idempotent: does nothing when node_modules was installed from the same lockfile.
set -euo pipefail
cd "$(dirname "$0")/../viewer"
stamp=node_modules/.terrain-lod-lock.sha256
want=$(sha256sum package-lock.json | cut -d' ' -f1)
if [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$want" ] && [ -f node_modules/cesium/Build/Cesium/Cesium.js ] \
   && [ -f node_modules/playwright-core/package.json ]; then
  echo "viewer-deps: node_modules matches package-lock.json"
  exit 0
fi
if ! command -v npm >/dev/null; then
  echo "viewer-deps: npm not found (scripts/install-deps.sh installs Node.js and npm)" >&2
  exit 1
fi
# --ignore-scripts: nothing from the registry runs here; the packages are used as shipped.
npm ci --ignore-scripts --no-audit --no-fund --loglevel=error
echo "$want" > "$stamp"
echo "viewer-deps: installed $(node -p 'require("./node_modules/cesium/package.json").version' 2>/dev/null || echo '?') cesium into viewer/node_modules"
