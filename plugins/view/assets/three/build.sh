#!/usr/bin/env bash
# Rebuild three.min.js (committed; nothing at build or test time runs this):
# three.js r188 and its OrbitControls and ConvexGeometry addons from the npm
# registry, bundled by esbuild into one classic script that defines the
# global THREE (a page opened from disk cannot import ES modules from
# files beside it, nor from inline scripts).
set -euo pipefail
cd "$(dirname "$0")"
npm install --no-audit --no-fund --silent
npx esbuild entry.js --bundle --minify --format=iife --global-name=THREE \
    --banner:js='/* three.js 0.188.0 (MIT, LICENSE beside this file) with OrbitControls and ConvexGeometry; bundled by esbuild 0.28.2 (build.sh) */' \
    --outfile=three.min.js
rm -rf node_modules
