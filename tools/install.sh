#!/usr/bin/env bash
# Install hops-graph and what it needs on a fresh Debian/Ubuntu machine.
#   bash tools/install.sh          the package and its dependencies
#   bash tools/install.sh --test   the same, plus the test tools (pytest, hypothesis, evo, nbclient)
set -euo pipefail
cd "$(dirname "$0")/.."
say() { echo "[install] $*"; }

# open3d's wheel links against libusb-1.0 and does not import without it.
if ! ldconfig -p 2>/dev/null | grep -q 'libusb-1.0.so.0'; then
  if [ "$(id -u)" = 0 ]; then SUDO=""; else SUDO="sudo"; fi
  say "installing the Debian package libusb-1.0-0 (needed by open3d)"
  $SUDO apt-get install -y -q libusb-1.0-0 >/dev/null 2>&1 || {
    say "refreshing the Debian package lists first"
    $SUDO apt-get update -q >/dev/null && $SUDO apt-get install -y -q libusb-1.0-0 >/dev/null; }
else
  say "libusb-1.0-0 is present (open3d needs it)"
fi

PY=${PYTHON:-python3}
extra=""
if [ "${1:-}" = "--test" ]; then extra="[test]"; fi
say "installing hops-graph${extra} and its Python dependencies with pip (gtsam, numpy, scipy, opencv, pycolmap,"
say "  trimesh, scikit-learn, open3d, matplotlib, optuna${extra:+; pytest, hypothesis, evo, nbclient}); a first install takes a few minutes"
start=$(date +%s)
set +e
"$PY" -m pip install -q --disable-pip-version-check -e ".${extra}" 2>&1 \
  | grep -v -e "is ignored: it is neither a file nor a directory"
status=${PIPESTATUS[0]}
set -e
[ "$status" -eq 0 ] || { say "pip install failed (exit $status)"; exit 1; }
say "pip finished in $(( $(date +%s) - start )) s; checking that open3d, gtsam and hops_graph import"
"$PY" -c "import open3d, gtsam, hops_graph" >/dev/null
say "hops-graph installed ($("$PY" -c 'import hops_graph; print(hops_graph.__version__)'))"
