#!/usr/bin/env bash
# Install hops-graph and what it needs on a fresh Debian/Ubuntu machine.
#   bash tools/install.sh          the package and its dependencies
#   bash tools/install.sh --test   the same, plus the test tools (pytest, evo, nbclient)
set -euo pipefail
cd "$(dirname "$0")/.."

# open3d's wheel links against libusb-1.0 and does not import without it.
if ! ldconfig -p 2>/dev/null | grep -q 'libusb-1.0.so.0'; then
  if [ "$(id -u)" = 0 ]; then SUDO=""; else SUDO="sudo"; fi
  echo "installing the Debian package libusb-1.0-0 (needed by open3d)"
  $SUDO apt-get install -y -q libusb-1.0-0 >/dev/null 2>&1 || {
    $SUDO apt-get update -q >/dev/null && $SUDO apt-get install -y -q libusb-1.0-0 >/dev/null; }
fi

PY=${PYTHON:-python3}
extra=""
if [ "${1:-}" = "--test" ]; then extra="[test]"; fi
"$PY" -m pip install -q --disable-pip-version-check -e ".${extra}"
"$PY" -c "import open3d, gtsam, hops_graph" >/dev/null
echo "hops-graph installed ($("$PY" -c 'import hops_graph; print(hops_graph.__version__)'))"
