#!/usr/bin/env bash
# Fetch the inputs of the "james" default face from PyPI by pinned version and unpack the four data
# files the converter reads. Usage: tools/assets/fetch.sh [CACHE_DIR]   (default: target/assets-cache)
#
# pip prepares the sdist's metadata even with --no-deps, and menpo3d's setup.py imports numpy and
# Cython (and needs wheel), so the script makes a private venv inside the cache holding pinned numpy,
# cython, wheel and setuptools.
# Nothing outside CACHE_DIR is written. The sdist's SHA-256 is checked; a different file stops the
# script with an error.
set -euo pipefail

MENPO3D_VERSION=0.8.6
MENPO3D_SHA256=96ad2c8b55b74e026cdc190cf6b1564ad7c8e6c53976cf897d6a1bf4940f084a
NUMPY_VERSION=1.26.4
CYTHON_VERSION=3.0.11
WHEEL_VERSION=0.45.1
SETUPTOOLS_VERSION=65.5.0

cache=${1:-target/assets-cache}
mkdir -p "$cache"
cache=$(cd "$cache" && pwd)
python=${PYTHON:-python3}

if [ ! -x "$cache/venv/bin/python" ]; then
    "$python" -m venv "$cache/venv"
fi
"$cache/venv/bin/python" -m pip install --quiet --disable-pip-version-check \
    "numpy==$NUMPY_VERSION" "cython==$CYTHON_VERSION" "wheel==$WHEEL_VERSION" "setuptools==$SETUPTOOLS_VERSION"

sdist="$cache/menpo3d-$MENPO3D_VERSION.tar.gz"
if [ ! -f "$sdist" ]; then
    "$cache/venv/bin/python" -m pip download --disable-pip-version-check --no-deps --no-build-isolation \
        --no-binary :all: -d "$cache" "menpo3d==$MENPO3D_VERSION"
fi

actual=$(sha256sum "$sdist" | cut -d' ' -f1)
if [ "$actual" != "$MENPO3D_SHA256" ]; then
    echo "fetch.sh: $sdist has SHA-256 $actual, expected $MENPO3D_SHA256: the package changed; stop." >&2
    exit 1
fi

out="$cache/james"
rm -rf "$out"
mkdir -p "$out"
tar -xzf "$sdist" -C "$cache" \
    "menpo3d-$MENPO3D_VERSION/menpo3d/data/james.obj" \
    "menpo3d-$MENPO3D_VERSION/menpo3d/data/james.jpg" \
    "menpo3d-$MENPO3D_VERSION/menpo3d/data/james.obj.mtl" \
    "menpo3d-$MENPO3D_VERSION/menpo3d/data/james.ljson" \
    "menpo3d-$MENPO3D_VERSION/LICENSE.txt"
for f in james.obj james.jpg james.obj.mtl james.ljson; do
    cp "$cache/menpo3d-$MENPO3D_VERSION/menpo3d/data/$f" "$out/$f"
done
cp "$cache/menpo3d-$MENPO3D_VERSION/LICENSE.txt" "$out/LICENSE.txt"
echo "fetch.sh: inputs in $out"
