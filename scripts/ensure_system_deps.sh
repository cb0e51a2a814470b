#!/usr/bin/env bash
# System packages the tests need, installed when missing (as root with apt-get), else explained:
# - libusb-1.0: Open3D needs it at import time (required: exit 1 when it cannot be had);
# - chromium: the browser test of report.html drives it through playwright (optional: that test skips
#   without it, so a missing browser only prints a note).
set -euo pipefail
have_libusb() { ldconfig -p 2>/dev/null | grep -q 'libusb-1\.0\.so' || dpkg -s libusb-1.0-0 >/dev/null 2>&1; }
have_chromium() { command -v chromium >/dev/null 2>&1 || [ -x /usr/bin/chromium ]; }
can_apt() { [ "$(id -u)" = "0" ] && command -v apt-get >/dev/null 2>&1; }
apt_updated=0
apt_install() {
    if [ "$apt_updated" = "0" ]; then
        apt-get update -qq
        apt_updated=1
    fi
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "$@" >/dev/null
}

if ! have_libusb; then
    if can_apt; then
        echo "installing libusb-1.0-0 (needed by open3d)"
        apt_install libusb-1.0-0
    else
        echo "open3d needs the system library libusb-1.0 (Debian: apt-get install libusb-1.0-0); run as root or install it first" >&2
        exit 1
    fi
fi

if ! have_chromium; then
    if can_apt; then
        echo "installing chromium (for the browser test of report.html)"
        apt_install chromium || echo "could not install chromium: the browser test will be skipped" >&2
    else
        echo "note: no chromium (Debian: apt-get install chromium); the browser test of report.html will be skipped" >&2
    fi
fi
exit 0
