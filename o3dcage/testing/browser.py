"""The system's Chromium for the browser test and the screenshots of report.html.

Debian's ``chromium`` package (or the executable ``$O3DCAGE_CHROMIUM`` names), driven by playwright
through its ``executable_path``: never a browser playwright downloads.
"""
from __future__ import annotations

import os
import shutil

#: a busy machine with software WebGL needs a while for a 10 MB page
PAGE_TIMEOUT_MS = 240_000
CHROMIUM_ARGS = (
    "--no-sandbox",  # Chromium refuses to run as root with its sandbox
    "--enable-unsafe-swiftshader",  # software WebGL when there is no GPU
)


def chromium_path() -> str | None:
    """The Chromium executable: ``$O3DCAGE_CHROMIUM``, else ``chromium`` on the PATH, else None."""
    candidates = [os.environ.get("O3DCAGE_CHROMIUM"), shutil.which("chromium"), shutil.which("chromium-browser"),
                  "/usr/bin/chromium"]
    return next((c for c in candidates if c and os.access(c, os.X_OK)), None)
