#!/usr/bin/env bash
# Installs the Debian 12 packages Caustic builds against, and nothing when all are present.
set -euo pipefail

packages=(
  build-essential cmake ninja-build pkg-config
  libembree-dev libflann-dev liblz4-dev
  libopenexr-dev
  libtinygltf-dev nlohmann-json3-dev libstb-dev
  libtbb-dev libgtest-dev
  chromium clang-format
)

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} packages present, nothing to do" >&2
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
