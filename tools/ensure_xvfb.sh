#!/usr/bin/env bash
# Make sure the Xvfb virtual X server is available for the GUI tests
# (tests/gui start it themselves).  Installs Debian/Ubuntu's xvfb package when
# Xvfb is missing and we are root with apt-get; otherwise explains why not.
# Never fails the build by itself: the GUI tests fail with a clear message if
# Xvfb is still missing.
set -u

if command -v Xvfb >/dev/null 2>&1; then
    exit 0
fi

if [ "$(id -u)" -ne 0 ]; then
    echo "ensure_xvfb: Xvfb is not installed and we are not root; install it with" \
         "'sudo apt-get install xvfb' (or your system's equivalent) to run the GUI tests." >&2
    exit 0
fi
if ! command -v apt-get >/dev/null 2>&1; then
    echo "ensure_xvfb: Xvfb is not installed and apt-get is not available;" \
         "install Xvfb with your system's package manager to run the GUI tests." >&2
    exit 0
fi

echo "ensure_xvfb: installing xvfb with apt-get" >&2
if ! { DEBIAN_FRONTEND=noninteractive apt-get update -qq \
       && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq xvfb >/dev/null; }; then
    echo "ensure_xvfb: apt-get could not install xvfb (no network or package index?);" \
         "the GUI tests will fail until Xvfb is installed." >&2
    exit 0
fi
command -v Xvfb >/dev/null 2>&1 || echo "ensure_xvfb: xvfb installed but Xvfb is not on PATH" >&2
exit 0
