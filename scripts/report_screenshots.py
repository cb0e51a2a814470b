"""Screenshots of report.html's 3D view with its bend sliders, for the docs.

Writes ``docs/images/report_tpose.png`` (the built-in T-pose character, one
joint bent by a slider; the skeleton, joints and sections, which stay at rest,
hidden through the legend) and ``docs/images/report_<mesh>.png`` (a public
mesh of ``../shared/meshes``, default ``oded_human_man.obj``, at rest with
every layer; left out when absent).
Each page is written by the pipeline and ``report_html`` with the default bend
sliders, opened in headless Chromium (Debian's ``chromium`` through
playwright: :mod:`o3dcage.testing.browser`), a slider is moved by a click
on its rail when ``--tpose-bend`` / ``--mesh-bend`` name one (``JOINT:DEGREES``,
the run's joint index), and the view is saved scaled to ``--width`` pixels
with at most 256 colours (the files stay well under 300 kB).

    .venv/bin/python scripts/report_screenshots.py
    .venv/bin/python scripts/report_screenshots.py --mesh ../shared/meshes/oded_human_woman.obj --mesh-bend 3:30
"""
from __future__ import annotations

import argparse
import io
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from o3dcage.testing.browser import CHROMIUM_ARGS, PAGE_TIMEOUT_MS, chromium_path  # noqa: E402

DEFAULT_MESH = ROOT.parent / "shared" / "meshes" / "oded_cat-low-resolution.obj"
#: the screenshot's viewport, CSS pixels
VIEWPORT = {"width": 1280, "height": 1000}


def write_page(source: str | None, folder: Path) -> Path:
    """report.html of the pipeline's run on ``source`` (None: the built-in character), with bend sliders."""
    from o3dcage.pipeline import generate_cage
    from o3dcage.report.bend_poses import BendOptions
    from o3dcage.report.html import write_report_html
    from o3dcage.report.summary import build_report

    result = generate_cage(source)
    name = Path(source).stem if source else "tpose"
    return write_report_html(folder / f"{name}.html", build_report(result=result, input_path=source), result,
                             BendOptions())


def bend_spec(text: str | None) -> tuple[int, int] | None:
    """``JOINT:DEGREES`` -> (joint index, degrees), a multiple of 10 in -60..60."""
    if not text:
        return None
    joint, degrees = (int(part) for part in text.split(":"))
    if degrees % 10 or abs(degrees) > 60:
        raise SystemExit(f"bend angle {degrees} is not a slider step (-60..60 by 10)")
    return joint, degrees


def move_slider(page, joint: int, degrees: int) -> None:
    """Click the rail of joint ``joint``'s slider at the step of ``degrees``."""
    group = page.locator("#view3d .slider-group", has_text=f"bend joint {joint}:")
    if group.count() != 1:
        raise SystemExit(f"the page has no slider for joint {joint}")
    rail = group.locator(".slider-rail-rect")
    rail.scroll_into_view_if_needed()
    box = rail.bounding_box()
    page.mouse.click(box["x"] + (degrees + 60) / 120 * box["width"], box["y"] + box["height"] / 2)
    page.wait_for_timeout(2500)


def hide_layers(page, names: list[str]) -> None:
    """Click the legend entries whose text holds one of ``names`` (plotly hides those layers), one at a
    time: two clicks within plotly's double-click delay would show one layer alone instead."""
    for name in names:
        entries = page.locator("#view3d .legend .traces", has_text=name)
        for k in range(entries.count()):
            entries.nth(k).click()
            page.wait_for_timeout(800)
    page.wait_for_timeout(1500)


def screenshot(browser, page_path: Path, bend: tuple[int, int] | None, hidden: list[str]) -> bytes:
    """PNG bytes of the page's 3D view (with its sliders), after moving a slider when ``bend`` says so
    and hiding the ``hidden`` layers."""
    page = browser.new_page(viewport=VIEWPORT)
    page.set_default_timeout(PAGE_TIMEOUT_MS)
    try:
        page.goto(page_path.resolve().as_uri(), wait_until="load")
        page.wait_for_selector("#view3d .gl-container canvas", state="attached")
        page.wait_for_timeout(2500)
        if bend is not None:
            move_slider(page, *bend)
        hide_layers(page, hidden)
        return page.locator("#view3d").screenshot()
    finally:
        page.close()


def small_png(png: bytes, width: int) -> bytes:
    """The picture scaled to ``width`` pixels and reduced to 256 colours."""
    from PIL import Image

    image = Image.open(io.BytesIO(png)).convert("RGB")
    image = image.resize((width, round(image.height * width / image.width)), Image.LANCZOS)
    out = io.BytesIO()
    image.quantize(colors=256, method=Image.Quantize.MEDIANCUT).save(out, format="PNG", optimize=True)
    return out.getvalue()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--mesh", type=Path, default=DEFAULT_MESH, help="a public mesh of ../shared/meshes")
    ap.add_argument("--tpose-bend", default="12:-40", help="JOINT:DEGREES of the T-pose picture ('' for none)")
    ap.add_argument("--tpose-hide", default="skeleton,joints,sections",
                    help="legend entries to hide in the T-pose picture (they stay at rest when a joint bends)")
    ap.add_argument("--mesh-bend", default="", help="JOINT:DEGREES of the mesh's picture ('' for none)")
    ap.add_argument("--width", type=int, default=1000)
    ap.add_argument("--out-dir", type=Path, default=ROOT / "docs" / "images")
    args = ap.parse_args()
    from playwright.sync_api import sync_playwright

    executable = chromium_path()
    if executable is None:
        raise SystemExit("no Chromium installed (Debian: apt-get install chromium; or set O3DCAGE_CHROMIUM)")
    cases = [("tpose", None, bend_spec(args.tpose_bend), [n for n in args.tpose_hide.split(",") if n])]
    if args.mesh.exists():
        cases.append((args.mesh.stem, str(args.mesh), bend_spec(args.mesh_bend), []))
    else:
        print(f"{args.mesh} absent: only the T-pose picture", file=sys.stderr)
    args.out_dir.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as folder, sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=executable, args=list(CHROMIUM_ARGS))
        for name, source, bend, hidden in cases:
            png = small_png(screenshot(browser, write_page(source, Path(folder)), bend, hidden), args.width)
            target = args.out_dir / f"report_{name}.png"
            target.write_bytes(png)
            print(f"{target}: {len(png) / 1000:.0f} kB")
        browser.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
