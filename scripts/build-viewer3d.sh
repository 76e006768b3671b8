#!/usr/bin/env bash
# Bundle the 3D viewer (src/uneven/reports/viewer3d/web/main.js) with three.js from npm into
# src/uneven/reports/viewer3d/viewer3d.js, the one script the page embeds (one IIFE, minified).
# Developers run it after editing main.js; the bundle is committed (the package then needs no Node).
set -euo pipefail
cd "$(dirname "$0")/.."
work=$(mktemp -d "${TMPDIR:-/tmp}/uneven-viewer3d.XXXXXX")
trap 'rm -rf "$work"' EXIT
THREE_VERSION=0.187.0
ESBUILD_VERSION=0.25.12
npm install --silent --no-save --no-audit --no-fund --prefix "$work" "three@$THREE_VERSION" "esbuild@$ESBUILD_VERSION"
dest=src/uneven/reports/viewer3d
"$work/node_modules/.bin/esbuild" "$dest/web/main.js" --bundle --minify --format=iife --target=es2020 \
  --legal-comments=none --log-level=warning "--alias:three=$work/node_modules/three" \
  "--outfile=$dest/viewer3d.js"
cp "$work/node_modules/three/LICENSE" "$dest/THREE_LICENSE"
echo "wrote $dest/viewer3d.js ($(wc -c < "$dest/viewer3d.js") bytes), three.js $THREE_VERSION"
