"""What a command-line run owes the process it runs in: exit codes on signals, whole outputs,
and an output folder checked before any work.

- Ctrl-C (SIGINT) ends the run with exit 130 and SIGTERM with exit 143, each with one line on
  stderr. The files being written are temp files that the writers remove on the way out, so an
  interrupted run leaves no partial file (:func:`terminated_by_signals`).
- The outputs of a finished run are written with both signals held back: a signal that comes
  meanwhile takes effect once every file is in place (:func:`signals_held`).
- :func:`check_output_dir` refuses, before the run starts, a folder that cannot be made or
  written, or whose disk has less than ``min_free_mb`` free.
"""
from __future__ import annotations

import os
import shutil
import signal
import sys
import tempfile
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

from o3dcage.errors import ConfigError, ResourceError

EXIT_INTERRUPTED = 128 + signal.SIGINT  # 130
EXIT_TERMINATED = 128 + signal.SIGTERM  # 143
#: free space an output folder must have before a run starts
MIN_FREE_MB = 32.0


class Terminated(BaseException):
    """SIGTERM arrived (a BaseException, like KeyboardInterrupt: no ``except Exception`` holds it)."""


def _raise_terminated(signum: int, frame: object) -> None:
    raise Terminated()


@contextmanager
def terminated_by_signals(prog: str) -> Iterator[None]:
    """Turn SIGINT into exit 130 and SIGTERM into exit 143, with one line on stderr; the previous
    SIGTERM handler is restored when the block ends normally."""
    previous = signal.signal(signal.SIGTERM, _raise_terminated)
    try:
        yield
    except KeyboardInterrupt:
        print(f"{prog}: interrupted (SIGINT): no output written", file=sys.stderr)
        sys.exit(EXIT_INTERRUPTED)
    except Terminated:
        print(f"{prog}: terminated (SIGTERM): no output written", file=sys.stderr)
        sys.exit(EXIT_TERMINATED)
    finally:
        signal.signal(signal.SIGTERM, previous)


@contextmanager
def signals_held() -> Iterator[None]:
    """Hold SIGINT and SIGTERM back while the block runs; one that came meanwhile is delivered at
    its end (after every output is written)."""
    held = {signal.SIGINT, signal.SIGTERM}
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, held)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)


def check_output_dir(path: Path, min_free_mb: float = MIN_FREE_MB) -> Path:
    """Make ``path`` (and its parents) and prove it writable with a temp file; refuse it
    (:class:`ResourceError`) when that fails or its disk has less than ``min_free_mb`` free."""
    try:
        path.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(prefix=".o3dcage-probe.", dir=path)
        os.close(fd)
        os.unlink(probe)
    except OSError as error:
        raise ResourceError(f"output folder {path} is not writable: {error.strerror or error}",
                            path=str(path)) from error
    free_mb = shutil.disk_usage(path).free / 1e6
    if free_mb < min_free_mb:
        raise ResourceError(f"output folder {path} has {free_mb:.1f} MB free, below {min_free_mb:g} MB",
                            path=str(path), free_mb=free_mb)
    return path


def refuse_input_as_output(input_path: str | None, out_dir: Path, names: tuple[str, ...]) -> None:
    """:class:`ConfigError` when the input is one of the files ``names`` the run writes into
    ``out_dir``: outputs never overwrite the input."""
    if not input_path or not Path(input_path).exists():
        return
    for name in names:
        target = out_dir / name
        if target.exists() and os.path.samefile(target, input_path):
            raise ConfigError(f"refusing to overwrite the input file {input_path}: the run writes {name} there")
