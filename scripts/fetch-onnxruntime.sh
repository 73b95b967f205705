#!/usr/bin/env bash
# Fetches the ONNX Runtime shared library that `crowdsort::detect` loads at run time.
#
# The library comes from PyPI's `onnxruntime==1.32.0` wheel (the `ort` crate's own download
# feature needs a CDN that is not reachable here). Both the wheel and the extracted library are
# checked against pinned sha256 values. The library is cached outside `target/` in
#   ${CROWDSORT_CACHE:-$HOME/.cache/crowdsort}/onnxruntime-1.32.0/libonnxruntime.so.1.32.0
# and the script is idempotent: a cached, verified library means no download. On success the
# last line printed is the library's path (use it as ORT_DYLIB_PATH, or rely on the default).
set -euo pipefail

VERSION=1.32.0
WHEEL=onnxruntime-${VERSION}-cp311-cp311-manylinux_2_28_x86_64.whl
WHEEL_SHA256=5a34fc4dfeb5a7b4a74c95dcba1e773d722abda720b474edf1b0c419dc6d163d
LIB=libonnxruntime.so.${VERSION}
LIB_SHA256=6c1585d1bbf45b0712ea4a21b705c5fcb4ba04ff2e30f1fbf81a49faf658638f

CACHE="${CROWDSORT_CACHE:-$HOME/.cache/crowdsort}/onnxruntime-${VERSION}"
DEST="$CACHE/$LIB"

sha() { sha256sum "$1" | cut -d' ' -f1; }

check() { # check FILE EXPECTED WHAT
  local got
  got=$(sha "$1")
  if [ "$got" != "$2" ]; then
    echo "error: sha256 mismatch for $3 ($1)" >&2
    echo "  expected: $2" >&2
    echo "  got:      $got" >&2
    return 1
  fi
}

if [ -f "$DEST" ] && [ "$(sha "$DEST")" = "$LIB_SHA256" ]; then
  echo "$DEST"
  exit 0
fi

PYTHON="${PYTHON:-python3}"
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT

echo "downloading onnxruntime==${VERSION} from PyPI ..." >&2
"$PYTHON" -m pip download --quiet --no-deps --only-binary=:all: \
  --platform manylinux_2_28_x86_64 --python-version 3.11 \
  "onnxruntime==${VERSION}" -d "$TMP" >&2
check "$TMP/$WHEEL" "$WHEEL_SHA256" "wheel $WHEEL"

"$PYTHON" - "$TMP/$WHEEL" "$TMP/$LIB" "onnxruntime/capi/$LIB" <<'PY'
import shutil, sys, zipfile
wheel, out, member = sys.argv[1:]
with zipfile.ZipFile(wheel) as z, z.open(member) as src, open(out, "wb") as dst:
    shutil.copyfileobj(src, dst)
PY
check "$TMP/$LIB" "$LIB_SHA256" "$LIB"

mkdir -p "$CACHE"
chmod 755 "$TMP/$LIB"
mv "$TMP/$LIB" "$DEST.partial"
mv "$DEST.partial" "$DEST"
echo "$DEST"
