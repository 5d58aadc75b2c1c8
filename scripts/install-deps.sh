#!/usr/bin/env bash
# Installs the Debian 12 packages Caustic builds against and tests with, then the npm packages of
# tests/js (the Khronos glTF Validator and three.js, pinned by its package-lock.json); does
# nothing when all are present.
set -euo pipefail
cd "$(dirname "$0")/.."

packages=(
  build-essential cmake ninja-build pkg-config
  libembree-dev libflann-dev liblz4-dev
  libopenexr-dev libopenimageio-dev openimageio-tools
  libtinygltf-dev nlohmann-json3-dev libstb-dev
  libtbb-dev libgtest-dev
  chromium clang-format
)
# Node.js and npm for the tests' JavaScript tools: Debian's, unless the machine has its own.
command -v node >/dev/null || packages+=(nodejs)
command -v npm >/dev/null || packages+=(npm)

# The npm packages of tests/js, from its lock file, when missing or older than the lock file.
install_js() {
  local js=tests/js
  if [ -f "$js/node_modules/.package-lock.json" ] &&
     [ ! "$js/package-lock.json" -nt "$js/node_modules/.package-lock.json" ]; then
    return 0
  fi
  echo "install-deps: installing the npm packages of $js (npm ci)" >&2
  (cd "$js" && npm ci --no-audit --no-fund --loglevel=error >&2)
}

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} Debian packages present" >&2
  install_js
  exit 0
fi

sudo=""
if [ "$(id -u)" -ne 0 ]; then
  command -v sudo >/dev/null || { echo "install-deps: not root and no sudo; install: ${missing[*]}" >&2; exit 1; }
  sudo="sudo"
fi
echo "install-deps: installing ${missing[*]}" >&2
export DEBIAN_FRONTEND=noninteractive
$sudo apt-get update -qq
$sudo apt-get install -y -qq --no-install-recommends "${missing[@]}" >&2
install_js
