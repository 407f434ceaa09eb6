#!/usr/bin/env bash
# make test-wheel: installs dist/'s manylinux wheel into a fresh virtual
# environment and, in a private mount namespace where the system's Bullet
# libraries are masked (each bound over by /dev/null), runs the episodes
# `drystack evaluate` runs and checks that their IoU_30 and AD_30 are the
# command line's, bit for bit. Needs root (unshare -m) and the release
# binary (`make build`), which links the system's Bullet and so runs
# outside the namespace.
set -euo pipefail
cd "$(dirname "$0")/.."
wheel=$(ls dist/drystack-*-manylinux_*.whl 2>/dev/null | head -1)
[ -n "$wheel" ] || { echo "test-wheel: no manylinux wheel in dist/ (run make wheel)" >&2; exit 1; }
bin=${DRYSTACK:-target/release/drystack}
[ -x "$bin" ] || { echo "test-wheel: $bin not found (run make build)" >&2; exit 1; }
policies="cross-correlation,learned"
expected=$("$bin" evaluate --policy "$policies" --episodes 2 --seed 1 --json 2>/dev/null | grep '^{')
venv=$(mktemp -d /tmp/drystack-wheel.XXXXXX)
trap 'rm -rf "$venv"' EXIT
python3 -m venv "$venv"
"$venv/bin/pip" install --quiet --disable-pip-version-check "$wheel"
libdir=/usr/lib/x86_64-linux-gnu
masked=$(find "$libdir" -maxdepth 1 -type f \( -name 'libBullet*' -o -name 'libLinearMath*' \) | tr '\n' ' ')
[ -n "$masked" ] || { echo "test-wheel: no system Bullet in $libdir to hide" >&2; exit 1; }
# In the namespace: mask every Bullet library, prove it is unreadable, then
# run the package from a folder outside the checkout (so that python/ is
# not what gets imported).
check=$(realpath scripts/test-wheel-check.py)
EXPECTED="$expected" POLICIES="$policies" unshare -m --propagation private \
    bash -c 'set -euo pipefail; for f in $2; do mount --bind /dev/null "$f"; done; cd /tmp; "$1" "$3"' \
    masking "$venv/bin/python" "$masked" "$check"
