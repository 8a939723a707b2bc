#!/usr/bin/env bash
# Re-fetches the three.js build vendored into the study's report viewer
# (src/pipeline/study/viewer/three.module.min.js and THREE_LICENSE) from the npm registry at the
# pinned version and checks both against the recorded sha256.
# 0.170.0 is the last release whose build/three.module.min.js is one self-contained ES module
# (later ones import ./three.core.min.js).
# Usage: bash validation/vendor_three.sh           check the vendored files against npm
#        bash validation/vendor_three.sh --write   (re)write them from npm, then check
set -euo pipefail
cd "$(dirname "$0")/.."
VERSION=0.170.0
MODULE_SHA256=08fd7545d13d2c7fb65ab691530a802dafefd638596501854f267d0fb13c39e7
LICENSE_SHA256=4c40a1ef62450b857c3b2aaf294936304cd552d965fbcd9d32d4c5bcf4ba4454
dest=src/pipeline/study/viewer
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
(cd "$tmp" && npm pack --silent "three@$VERSION" > /dev/null && tar xzf "three-$VERSION.tgz")
check() { # file expected-sha256
  local got
  got=$(sha256sum "$1" | cut -d' ' -f1)
  if [ "$got" != "$2" ]; then
    echo "FAIL $1: sha256 $got, expected $2" >&2
    return 1
  fi
}
check "$tmp/package/build/three.module.min.js" "$MODULE_SHA256"
check "$tmp/package/LICENSE" "$LICENSE_SHA256"
if [ "${1:-}" = "--write" ]; then
  cp "$tmp/package/build/three.module.min.js" "$dest/three.module.min.js"
  cp "$tmp/package/LICENSE" "$dest/THREE_LICENSE"
fi
check "$dest/three.module.min.js" "$MODULE_SHA256"
check "$dest/THREE_LICENSE" "$LICENSE_SHA256"
cmp -s "$tmp/package/build/three.module.min.js" "$dest/three.module.min.js"
echo "three@$VERSION: the vendored build and licence match npm (sha256 $MODULE_SHA256)"
