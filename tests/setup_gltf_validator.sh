#!/bin/sh
# Install the Khronos glTF validator (npm package gltf-validator) that tests/test_export.py runs
# under Node.js. It goes into tests/.node/ (git-ignored). Needs node and npm on PATH.
set -eu
here="$(cd "$(dirname "$0")" && pwd)"
mkdir -p "$here/.node"
cd "$here/.node"
[ -f package.json ] || printf '{\n  "private": true\n}\n' > package.json
npm install --no-audit --no-fund --loglevel=error gltf-validator@2.0.0-dev.3.10
node -e "require('$here/.node/node_modules/gltf-validator'); console.log('gltf-validator ready')"
