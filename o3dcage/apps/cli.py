"""Command-line entry points (Hydra): ``o3dcage`` and ``o3dcage-verify``.

``o3dcage input=PATH [cage=mat|hull|obb] [output.dir=DIR] [output.format=obj]``
writes ``cage.<fmt>``, ``report.json`` and ``report.md`` (+ ``report.html``).
Exit codes: 0 verified cage; 1 a cage that failed verification; 2 bad input
or configuration (one line on stderr, no traceback; ``report.json`` still
written with the error).

``o3dcage-verify input=MESH cage=CAGE [output.dir=DIR]`` verifies any cage and
writes ``report.json`` / ``report.md`` (+ ``report.html``); exit 0 when it
verifies, 1 when it does not, 2 on bad input.  The command-line keys are those
of :mod:`o3dcage.apps.overrides`.
"""
from __future__ import annotations

import io
import sys
import time
import traceback
from pathlib import Path
from typing import Any, Callable

import hydra
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode

from o3dcage.apps.overrides import CommandLine, KeyAlias, prepare_argv
from o3dcage.apps.process import check_output_dir, refuse_input_as_output, signals_held, terminated_by_signals
from o3dcage.config import CONFIG_PATH, register_configs, rewrite_overrides, to_object
from o3dcage.errors import ConfigError, O3dcageError
from o3dcage.mesh.io import write_json, write_mesh, write_text
from o3dcage.report.summary import build_report, report_markdown

EXIT_OK, EXIT_FAILED, EXIT_INVALID = 0, 1, 2


def run_output_dir(cfg_dir: str | None) -> Path:
    if cfg_dir:
        return Path(cfg_dir)
    try:
        return Path(HydraConfig.get().runtime.output_dir)
    except ValueError:  # not inside a Hydra app
        return Path.cwd()


def _is_multirun() -> bool:
    try:
        return HydraConfig.get().mode == RunMode.MULTIRUN
    except ValueError:
        return False


def error_line(prog: str, error: BaseException) -> None:
    print(f"{prog}: error: {error}", file=sys.stderr)


def write_outputs(out_dir: Path, report: dict[str, Any], html: bool, render: Callable[[], Any] | None) -> None:
    """report.json + report.md (+ report.html when ``render`` is given and html is on)."""
    write_json(out_dir / "report.json", report)
    write_text(out_dir / "report.md", report_markdown(report))
    if html and render is not None:
        render()


def write_error_report(out_dir: Path, report: dict[str, Any]) -> None:
    """report.json + report.md of a run that failed; nothing when the folder takes no file (the
    error line on stderr then says why)."""
    try:
        write_outputs(out_dir, report, html=False, render=None)
    except OSError:
        pass


def run_generate(cfg: Any) -> int:
    """The body of ``o3dcage``: returns the exit code (never raises O3dcageError)."""
    from o3dcage.pipeline import generate_cage

    input_path = None
    out_dir = Path.cwd()
    config = None
    try:
        config = to_object(cfg)
        input_path = config.input.path
        out_dir = run_output_dir(config.output.dir)
        check_output_dir(out_dir, config.output.min_free_mb)
        refuse_input_as_output(input_path, out_dir, _output_names(config.output.format.value))
        result = generate_cage(None, cfg=config)
    except O3dcageError as error:
        report = build_report(error=error, cfg=config or cfg, input_path=input_path)
        write_error_report(out_dir, report)
        error_line("o3dcage", error)
        return EXIT_INVALID if error.status == "invalid_input" else EXIT_FAILED
    except Exception as error:  # a bug: still one line and a report with the traceback
        report = build_report(error=error, cfg=config or cfg, input_path=input_path)
        report["error"]["traceback"] = traceback.format_exc()
        write_error_report(out_dir, report)
        error_line("o3dcage", RuntimeError(f"internal error {type(error).__name__}: {error} (see report.json)"))
        return EXIT_FAILED

    with signals_held():  # all of the outputs or, when interrupted before this, none
        report, cage_path = _write_run_outputs(out_dir, result, config, input_path)
    v = result.verification
    print(
        f"o3dcage: {report['status']}: {result.shape.name}: {cage_path} "
        f"(faces {v.faces}, c/v {v.volume_ratio:.3f}, {result.timings.get('total', 0.0):.2f} s)"
    )
    if not result.verification.ok:
        error_line("o3dcage", ValueError(report["error"]["message"]))
        return EXIT_FAILED
    return EXIT_OK


def _output_names(fmt: str) -> tuple[str, ...]:
    """The files a run of ``o3dcage`` may write into its output folder."""
    return (f"cage.{fmt}", f"cage.failed.{fmt}", "report.json", "report.md", "report.html")


def _write_run_outputs(out_dir: Path, result: Any, config: Any, input_path: str | None) -> tuple[dict[str, Any], Path]:
    """The cage, the debug files and the reports of a finished run; (report, cage path)."""
    fmt = config.output.format.value
    cage_name = f"cage.{fmt}" if result.verification.ok else f"cage.failed.{fmt}"
    protect = (Path(input_path),) if input_path else ()
    cage_path = write_mesh(out_dir / cage_name, result.cage.vertices, result.cage.faces, protect=protect)
    report = build_report(result=result, cfg=config, input_path=input_path, cage_path=str(cage_path))
    _write_debug(out_dir, result, config)
    bend = bend_options(config) if config.output.bend else None
    write_outputs(out_dir, report, html=config.output.html, render=_html_renderer(out_dir, report, result, bend))
    return report, cage_path


def bend_options(config: Any) -> Any:
    """The bend sliders of report.html from a config's ``output.bend_joints`` and ``deform.method``."""
    from o3dcage.report.bend_poses import BendOptions

    return BendOptions(joints=config.output.bend_joints, method=config.deform.method.value)


def _html_renderer(out_dir: Path, report: dict[str, Any], result: Any, bend: Any = None) -> Callable[[], Any] | None:
    try:
        from o3dcage.report.html import write_report_html
    except ImportError:
        return None
    return lambda: write_report_html(out_dir / "report.html", report, result, bend)


def _verify_html_renderer(
    out_dir: Path, report: dict[str, Any], shape: Any, cage_path: str, verification: Any
) -> Callable[[], Any] | None:
    """report.html of ``o3dcage-verify``: the external cage rendered over the mesh."""
    try:
        from o3dcage.report.html import verification_result, write_report_html
    except ImportError:
        return None

    def render() -> Any:
        from o3dcage.mesh.io import read_mesh

        cage_vertices, cage_faces = read_mesh(cage_path)
        result = verification_result(shape, cage_vertices, cage_faces, verification, report.get("timings"))
        return write_report_html(out_dir / "report.html", report, result)

    return render


def _write_debug(out_dir: Path, result: Any, config: Any) -> None:
    if not config.output.debug:
        return
    try:
        from o3dcage.report.debug_outputs import write_debug_outputs
    except ImportError:
        return
    write_debug_outputs(out_dir, result, config)


class _CommandLineErrors(io.StringIO):
    """Stands in for stderr while Hydra parses the command line and composes the
    config.  Hydra reports a bad override (``sampling.points=abc``, an unknown
    option of a group) in several lines and exits 1; :func:`run_app` turns that
    into one line and exit 2.  The app's body calls :meth:`release` first, so
    everything from then on (and anything Hydra printed before) reaches the real
    stderr."""

    def __init__(self, real: Any) -> None:
        super().__init__()
        self.real = real
        self.released = False

    def release(self) -> None:
        if not self.released:
            self.released = True
            sys.stderr = self.real
            self.real.write(self.getvalue())

    def write(self, text: str) -> int:
        # a handler that took this object as its stream writes through once released
        return self.real.write(text) if self.released else super().write(text)

    def flush(self) -> None:
        if self.released:
            self.real.flush()

    def one_line(self) -> str:
        """Hydra's message on one line, without its key paths and search path."""
        lines = []
        for ln in (x.strip() for x in self.getvalue().splitlines()):
            if ln.startswith("Config search path"):
                break
            if ln and "HYDRA_FULL_ERROR" not in ln and not ln.startswith(_HYDRA_DETAIL):
                lines.append(ln)
        return " ".join(lines) or "bad command line"


#: detail lines of Hydra's override errors left out of the one-line message
_HYDRA_DETAIL = ("full_key:", "reference_type=", "object_type=", "provider=")


def release_stderr() -> None:
    if isinstance(sys.stderr, _CommandLineErrors):
        sys.stderr.release()


def run_app(prog: str, app: Callable[[], Any]) -> None:
    """Run a Hydra app; a command-line error before its body starts becomes
    ``<prog>: error: <Hydra's message on one line>`` and exit 2.  A multirun is
    left to Hydra: its launcher may run the bodies in other processes, so this
    one would hold stderr to the end."""
    if any(a in ("-m", "--multirun") for a in sys.argv[1:]):
        with terminated_by_signals(prog):
            app()
        return
    held = _CommandLineErrors(sys.stderr)
    sys.stderr = held
    try:
        with terminated_by_signals(prog):
            app()
    except SystemExit as exc:
        if not held.released and exc.code not in (0, None):
            held.released = True  # its text is replaced by the one line
            sys.stderr = held.real
            error_line(prog, ConfigError(held.one_line()))
            sys.exit(EXIT_INVALID)
        raise
    finally:
        held.release()


@hydra.main(config_path=CONFIG_PATH, config_name="config", version_base=None)
def _generate_app(cfg: Any) -> int:
    release_stderr()
    code = run_generate(cfg)
    if not _is_multirun() and code != EXIT_OK:
        sys.exit(code)
    return code


def run_verify(cfg: Any) -> int:
    """The body of ``o3dcage-verify``: returns the exit code."""
    from o3dcage import api

    mesh_path = cage_path = None
    out_dir = Path.cwd()
    try:
        config = to_object(cfg)
        mesh_path, cage_path = config.input.path or config.mesh, config.cage_path
        out_dir = run_output_dir(config.output.dir)
        if not mesh_path or not cage_path:
            raise ConfigError("o3dcage-verify needs input=MESH and cage=CAGE")
        check_output_dir(out_dir, config.output.min_free_mb)
        start = time.perf_counter()
        taken = api.load_input(mesh_path, cfg=config.input)
        shape = taken.shape
        loaded = time.perf_counter()
        verification = api.verify_cage(taken, cage_path, verify_cfg=config.verify)
        timings = {"load": loaded - start, "verify": time.perf_counter() - loaded, "total": time.perf_counter() - start}
    except O3dcageError as error:
        report = build_report(error=error, cfg=cfg, input_path=mesh_path)
        report["cage"] = {"path": cage_path}
        write_error_report(out_dir, report)
        error_line("o3dcage-verify", error)
        return EXIT_INVALID
    report = api.verification_report(shape, mesh_path, cage_path, verification, config, taken.facts())
    report["timings"] = timings
    write_outputs(out_dir, report, html=config.output.html,
                  render=_verify_html_renderer(out_dir, report, shape, cage_path, verification))
    v = verification
    print(
        f"o3dcage-verify: {'ok' if v.ok else 'failed'}: watertight={v.watertight} enclosing={v.enclosing} "
        f"enclosing_input={v.encloses_input} "
        f"self_intersecting={v.self_intersecting} c/v={v.volume_ratio:.4f} faces={v.faces} -> {out_dir / 'report.json'}"
    )
    return EXIT_OK if v.ok else EXIT_FAILED


@hydra.main(config_path=CONFIG_PATH, config_name="verify_app", version_base=None)
def _verify_app(cfg: Any) -> int:
    release_stderr()
    code = run_verify(cfg)
    if code != EXIT_OK:
        sys.exit(code)
    return code


#: ``o3dcage``: ``input=PATH`` (a glob or a comma list for a multirun) is ``input.path=...``
GENERATE_COMMAND_LINE = CommandLine("o3dcage", rewrite=rewrite_overrides)

#: ``o3dcage-verify input=MESH cage=CAGE``: ``cage`` is also the name of a config group, which
#: Hydra would try to select, so it stands for ``cage_path``; ``mesh=`` is the old ``input=``
VERIFY_COMMAND_LINE = CommandLine(
    "o3dcage-verify",
    aliases=(KeyAlias("mesh", "input"), KeyAlias("cage", "cage_path", deprecated=False)),
    rewrite=rewrite_overrides,
)


def main() -> None:
    """Console script ``o3dcage``."""
    register_configs()
    prepare_argv(GENERATE_COMMAND_LINE)
    run_app("o3dcage", _generate_app)


def verify_main() -> None:
    """Console script ``o3dcage-verify``."""
    register_configs()
    prepare_argv(VERIFY_COMMAND_LINE)
    run_app("o3dcage-verify", _verify_app)


if __name__ == "__main__":
    main()
