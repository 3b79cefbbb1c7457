#!/usr/bin/env bash
# Installs the Debian bookworm packages deflash builds and runs with. Idempotent: installs only what is
# missing, so a second run is quick and needs no network.
set -euo pipefail

packages=(
  build-essential cmake ninja-build ccache pkg-config git
  cyclonedds-dev cyclonedds-tools      # DDS C API, idlc, ddsperf
  libdraco-dev                         # point-cloud compression on the bus
  zlib1g-dev                           # CRC-32 of payloads
  libzstd-dev                          # zstd chunks of audit recordings (MCAP)
  libisal-dev                          # fast CRC-32 of audit recordings (Intel ISA-L)
  liblzf-dev                           # PCD binary_compressed
  libgtest-dev libgmock-dev
  libcli11-dev nlohmann-json3-dev
  libeigen3-dev libnanoflann-dev       # linear algebra, 3D KD-trees
  libopencv-dev                        # contour rasters, Canny, contour tracing, PNG images
  libyaml-cpp-dev                      # pipeline configuration files
  libssl-dev                           # SHA-256 digests of audit recordings (libcrypto)
  libfcl-dev                           # collision check of arm and tool against part and fixture
  libsqlite3-dev                       # the cell's durable job store (WAL)
  libcpp-httplib-dev                   # HTTP: the operator's web view, ABB Robot Web Services
  libcurl4-openssl-dev                 # HTTP client: ABB Robot Web Services
  chromium                             # headless browser for the tests of the operator's web view
)

# Node.js runs the independent MCAP reader of the audit tests (tests/audit/reader, npm packages); any
# node >= 18 does, so Debian's is installed only when the machine has none.
command -v node >/dev/null 2>&1 || packages+=(nodejs)
command -v npm >/dev/null 2>&1 || packages+=(npm)

missing=()
for package in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$package" 2>/dev/null | grep -q "install ok installed" || missing+=("$package")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} packages present"
  exit 0
fi

sudo=()
[ "$(id -u)" -eq 0 ] || sudo=(sudo)
echo "install-deps: installing ${missing[*]}"
"${sudo[@]}" env DEBIAN_FRONTEND=noninteractive apt-get update -qq
"${sudo[@]}" env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
