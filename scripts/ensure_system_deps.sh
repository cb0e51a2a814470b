#!/usr/bin/env bash
# Open3D needs libusb-1.0 at import time. Install it when missing (as root), else explain.
set -euo pipefail
have_libusb() { ldconfig -p 2>/dev/null | grep -q 'libusb-1\.0\.so' || dpkg -s libusb-1.0-0 >/dev/null 2>&1; }
if have_libusb; then
    exit 0
fi
if [ "$(id -u)" = "0" ] && command -v apt-get >/dev/null 2>&1; then
    echo "installing libusb-1.0-0 (needed by open3d)"
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq libusb-1.0-0 >/dev/null
    exit 0
fi
echo "open3d needs the system library libusb-1.0 (Debian: apt-get install libusb-1.0-0); run as root or install it first" >&2
exit 1
