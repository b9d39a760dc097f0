#!/usr/bin/env bash
# Re-fetches the MediaPipe face mesh files the studio's camera uses (clients/web/vendor/face_mesh/)
# from the npm registry and checks them against PROVENANCE.md: the tarball's integrity as npm
# publishes it, then each file's SHA-256. `--check` (the default) only compares; `--write` copies
# the package's files into the folder first (after the integrity check), for a deliberate update.
#   tools/web-vendor/fetch-face-mesh.sh [--check|--write]
set -euo pipefail
cd "$(dirname "$0")/../.."
PACKAGE=@mediapipe/face_mesh
VERSION=0.4.1657299874
INTEGRITY=sha512-Jdza+77HjDH4SQ6/DAYmnKUYdh2fU1GbhuGqXZbkK5rnJKpZLZe5KQeJmwUq9dmkYkCPSq4oe9vmcuveRPpwag==
DEST=clients/web/vendor/face_mesh
# Only what the page loads: the loader, the graph, the SIMD wasm build and the packed models.
FILES="face_mesh.js face_mesh.binarypb face_mesh_solution_packed_assets.data
face_mesh_solution_packed_assets_loader.js face_mesh_solution_simd_wasm_bin.js
face_mesh_solution_simd_wasm_bin.wasm"
mode=${1:---check}

work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
(cd "$work" && npm pack --silent "$PACKAGE@$VERSION" >/dev/null)
tarball=$(ls "$work"/*.tgz)
got="sha512-$(openssl dgst -sha512 -binary "$tarball" | base64 -w0)"
if [ "$got" != "$INTEGRITY" ]; then
    echo "the tarball's integrity is $got, expected $INTEGRITY" >&2
    exit 1
fi
tar xzf "$tarball" -C "$work"
status=0
for f in $FILES; do
    if [ "$mode" = --write ]; then
        install -m 0644 "$work/package/$f" "$DEST/$f"
    fi
    want=$(grep -F "| \`$f\` |" "$DEST/PROVENANCE.md" | awk -F'|' '{gsub(/[ `]/, "", $4); print $4}')
    have=$(sha256sum "$work/package/$f" | cut -d' ' -f1)
    vendored=$(sha256sum "$DEST/$f" | cut -d' ' -f1)
    if [ "$want" != "$have" ] || [ "$vendored" != "$have" ]; then
        echo "$f: package $have, vendored $vendored, PROVENANCE.md '$want'" >&2
        status=1
    else
        echo "ok $f $have"
    fi
done
exit $status
