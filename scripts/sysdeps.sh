#!/bin/sh
# Install what mvrec needs from the system: Python >= 3.11 with venv, and libusb-1.0-0
# (Open3D's wheel links against libusb-1.0.so.0). As root it uses apt-get; otherwise it
# stops and prints the exact command to run.
set -e
PY="${1:-python3}"
if [ -z "$PY" ] || ! command -v "$PY" >/dev/null 2>&1; then
    echo "mvrec: no python3 found. Install Python 3.11: apt-get install python3 python3-venv" >&2
    exit 1
fi
if ! "$PY" -c 'import sys; sys.exit(0 if sys.version_info >= (3, 11) else 1)'; then
    echo "mvrec: needs Python >= 3.11; $PY is $("$PY" -V 2>&1). Run: make PYTHON=/path/to/python3.11" >&2
    exit 1
fi
missing=""
if ! "$PY" -c 'import venv, ensurepip' >/dev/null 2>&1; then
    missing="$missing python3-venv"
fi
if ! { ldconfig -p 2>/dev/null | grep -q 'libusb-1.0.so.0'; } \
   && ! ls /usr/lib/*/libusb-1.0.so.0 /lib/*/libusb-1.0.so.0 >/dev/null 2>&1; then
    missing="$missing libusb-1.0-0"
fi
[ -z "$missing" ] && exit 0
if [ "$(id -u)" = "0" ] && command -v apt-get >/dev/null 2>&1; then
    echo "mvrec: installing system packages:$missing"
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $missing >/dev/null
else
    echo "mvrec: missing system packages:$missing" >&2
    echo "Run:  sudo apt-get install -y$missing   then run make again." >&2
    exit 1
fi
