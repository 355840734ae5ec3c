#!/usr/bin/env bash
# Install pracmln 1.2.4 from the package index into the virtualenv given as $1.
#
# pracmln's setup.py is broken on modern pip (see the project's notes on
# pracmln under Python 3.11): it imports pip, so build isolation must be off,
# and it subclasses distutils.command.install without importing it, so a
# sitecustomize shim on an *absolute* PYTHONPATH imports it first.
# --no-deps keeps its bogus `Image` requirement (a Django app) out; the
# dependencies it really imports are installed by our own setup.cfg.
# --no-cache-dir makes every run build the sdist, so a cached wheel can never
# hide a broken build (and the build is what puts the examples and toulbar2
# into pracmln's data folder).
set -euo pipefail
venv=$1
shim=$(mktemp -d)
trap 'rm -rf "$shim"' EXIT
echo 'import distutils.command.install' > "$shim/sitecustomize.py"
"$venv/bin/python" -m pip install -q wheel appdirs
PYTHONPATH="$shim" "$venv/bin/python" -m pip install -q --no-cache-dir \
    --no-build-isolation --no-deps pracmln==1.2.4
