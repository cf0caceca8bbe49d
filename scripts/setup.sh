#!/usr/bin/env bash
# Installs, idempotently, every system package reorient needs on Debian 12.
# Skips what is present; fails naming the package it could not get.
# Usage: scripts/setup.sh [--check]   (--check: only report what is missing, exit 1 if anything is)
set -euo pipefail

APT_PACKAGES=(
  # toolchain
  build-essential g++ cmake make pkg-config git
  # numerics and learning
  libtorch-dev libopenblas0-pthread libeigen3-dev
  # data-parallel training: the headers of Gloo, which libtorch's c10d ProcessGroupGloo includes
  libgloo-dev
  # physics, point clouds, images
  libbullet-dev libpcl-dev libopencv-dev
  # headless rendering (Mesa EGL surfaceless on CPU machines)
  libegl-dev libgles-dev libegl-mesa0 libgl1-mesa-dri
  # server
  libcpp-httplib-dev nlohmann-json3-dev libsqlite3-dev libssl-dev zlib1g-dev
  # checkpoints are zip archives, checked before libtorch reads them
  libminizip-dev
  # tests and benchmarks
  libgtest-dev libgmock-dev python3 python3-torch wrk
  # fuzzing the parsers (libFuzzer, ASan and UBSan come with clang)
  clang
  # browser tests (Node.js/npm are checked by command below: some images ship NodeSource's
  # nodejs, which bundles npm and conflicts with Debian's npm package)
  chromium
)

check_only=0
need_node=0
command -v node >/dev/null 2>&1 && command -v npm >/dev/null 2>&1 || need_node=1
[ "${1:-}" = "--check" ] && check_only=1

missing=()
for p in "${APT_PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

[ $need_node -eq 1 ] && missing+=(nodejs npm)

if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: all ${#APT_PACKAGES[@]} system packages present"
elif [ $check_only -eq 1 ]; then
  echo "setup: missing: ${missing[*]}"
  exit 1
else
  echo "setup: installing ${#missing[@]} package(s): ${missing[*]}"
  SUDO=""
  if [ "$(id -u)" -ne 0 ]; then
    command -v sudo >/dev/null || { echo "setup: ERROR: not root and no sudo; install as root: ${missing[*]}" >&2; exit 1; }
    SUDO="sudo"
  fi
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -qq || { echo "setup: ERROR: apt-get update failed" >&2; exit 1; }
  if ! $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"; then
    # Retry one by one so the error names the package that could not be had.
    for p in "${missing[@]}"; do
      if ! $SUDO apt-get install -y -qq --no-install-recommends "$p"; then
        echo "setup: ERROR: could not install Debian package '$p'" >&2
        exit 1
      fi
    done
  fi
fi

# libtorch must link against OpenBLAS, not the reference BLAS (about 10x slower).
blas=$(readlink -f /usr/lib/x86_64-linux-gnu/libblas.so.3 2>/dev/null || true)
if [ -n "$blas" ] && ! echo "$blas" | grep -qi openblas; then
  if [ $check_only -eq 0 ] && [ -e /usr/lib/x86_64-linux-gnu/openblas-pthread/libblas.so.3 ]; then
    ${SUDO:-} update-alternatives --set libblas.so.3-x86_64-linux-gnu \
      /usr/lib/x86_64-linux-gnu/openblas-pthread/libblas.so.3 >/dev/null || true
    blas=$(readlink -f /usr/lib/x86_64-linux-gnu/libblas.so.3 2>/dev/null || true)
  fi
fi
if echo "$blas" | grep -qi openblas; then
  echo "setup: BLAS alternative -> $blas"
else
  echo "setup: WARNING: libblas.so.3 resolves to '$blas', not OpenBLAS: libtorch will be ~10x slower." >&2
  echo "setup:          fix: apt-get install libopenblas0-pthread" >&2
fi

# Web dashboard dependencies (npm, with the lock file).
here=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
if [ -f "$here/web/package.json" ] && [ $check_only -eq 0 ]; then
  if [ ! -d "$here/web/node_modules" ] || [ "$here/web/package-lock.json" -nt "$here/web/node_modules/.package-lock.json" ]; then
    echo "setup: installing web dependencies (npm ci)"
    (cd "$here/web" && npm ci --no-audit --no-fund --loglevel=error) || {
      echo "setup: ERROR: npm ci failed in web/" >&2; exit 1; }
  fi
fi
echo "setup: ok"
