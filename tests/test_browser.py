"""Notebook 01 in a real JupyterLab, in headless Chromium: run every cell, then step the
rollout viewer with the keyboard and the Play button, and check that the kernel redraws
the frame and the caption in the page (RECIPES: a real browser; ipywidgets viewer).
Then save it as a user would: jupytext writes its py:percent twin beside it, and once
stripped (``make strip``'s nbstripout) the pair passes the committed-notebook checks.
JupyterLab is started by ``tools/lab.py``, the command ``make lab`` runs.

The server runs on 127.0.0.1 with a random port and token, on a temporary copy of
``notebooks/`` whose ``parameters`` cell is set to quick mode and a temporary
``output_dir`` (``browser_support.lab_copy``), so neither autosave nor the notebook
writes into the repository. Chromium is required: where ``/usr/bin/chromium`` is
missing the test fails (``bash tools/install_chromium.sh`` installs it). A failing run
leaves a screenshot and the server log in ``build/browser/``.
"""

from __future__ import annotations

import contextlib
import json
import re
import shutil
from collections.abc import Iterator
from pathlib import Path

import pytest
from browser_support import CHROMIUM, CHROMIUM_ARGS, LabServer, lab_copy, start_lab
from notebook_checks import clean_problems, strip, twin_problems
from playwright.sync_api import Locator, Page, sync_playwright
from playwright.sync_api import TimeoutError as PlaywrightTimeoutError

from visgail import paths

NAME = "01_environment_rendering"
ARTIFACTS: Path = paths.BUILD / "browser"
KERNEL_TIMEOUT_MS = 60_000
RUN_TIMEOUT_MS = 120_000
STEP_TIMEOUT_MS = 15_000
CAPTION = re.compile(r"^Step (\d+)/(\d+) \| (.*)$")

# The notebook panel: stashed once the kernel is up, so a dialog taking focus later
# cannot make `currentWidget` point elsewhere.
STASH_PANEL = f"""() => {{
    const w = window.jupyterapp?.shell?.currentWidget;
    if (!w?.sessionContext?.session?.kernel || w.context?.path !== "{NAME}.ipynb") return false;
    window.visgailPanel = w;
    return true;
}}"""
RUN_ALL = """async (ms) => {
    await window.visgailPanel.sessionContext.ready;
    const timer = new Promise((_, reject) => setTimeout(() => reject(new Error(`run-all took over ${ms} ms`)), ms));
    return await Promise.race([window.jupyterapp.commands.execute("notebook:run-all-cells"), timer]);
}"""
ALL_EXECUTED = """() => {
    const panel = window.visgailPanel;
    const code = panel.content.widgets.filter(c => c.model.type === "code");
    return panel.sessionContext.session?.kernel?.status === "idle"
        && code.length > 0 && code.every(c => c.model.executionCount !== null);
}"""
# nbformat outputs of every code cell (the model, not the DOM), plus any stderr text the
# page renders: a traceback in either is an error.
ERRORS = r"""() => {
    const bad = [];
    window.visgailPanel.content.widgets.forEach((cell, i) => {
        if (cell.model.type !== "code") return;
        for (const out of cell.model.outputs.toJSON()) {
            const text = [].concat(out.text ?? [], out.traceback ?? []).join("\n").replace(/\x1b\[[0-9;]*m/g, "");
            if (out.output_type === "error" || (out.name === "stderr" && text.includes("Traceback")))
                bad.push(`cell ${i}: ${out.ename ?? "stderr"} ${out.evalue ?? ""} ${text.slice(0, 500)}`);
        }
    });
    const stderr = '[data-mime-type="application/vnd.jupyter.stderr"]';
    for (const el of document.querySelectorAll(`.jp-OutputArea-output${stderr}, .jp-RenderedText${stderr}`))
        if (el.textContent.includes("Traceback")) bad.push(`page: ${el.textContent.slice(0, 500)}`);
    return bad;
}"""
# A fingerprint of the pixels the <img> shows (FNV-1a over its RGBA data): a new `src`
# alone would not prove that a different frame arrived.
PIXELS = """async (img) => {
    await img.decode();
    const canvas = document.createElement("canvas");
    canvas.width = img.naturalWidth; canvas.height = img.naturalHeight;
    const ctx = canvas.getContext("2d");
    ctx.drawImage(img, 0, 0);
    const data = ctx.getImageData(0, 0, canvas.width, canvas.height).data;
    let h = 0x811c9dc5;
    for (let i = 0; i < data.length; i++) { h ^= data[i]; h = Math.imul(h, 16777619) >>> 0; }
    return `${canvas.width}x${canvas.height}:${h.toString(16)}`;
}"""


@pytest.fixture(scope="module")
def lab(tmp_path_factory) -> Iterator[tuple[LabServer, Path, Path]]:
    """JupyterLab on a quick-mode copy of the notebooks; yields ``(server, output_dir, root)``."""
    if not CHROMIUM.is_file():
        pytest.fail(f"{CHROMIUM} is missing: run `bash tools/install_chromium.sh` (the browser test never skips)")
    tmp = tmp_path_factory.mktemp("lab")
    root, out = lab_copy(tmp)
    server = start_lab(root, tmp)
    try:
        yield server, out, root
    finally:
        server.stop()
        ARTIFACTS.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(server.log, ARTIFACTS / "jupyter-lab.log")


@contextlib.contextmanager
def screenshot_on_failure(page: Page, name: str) -> Iterator[None]:
    """Save ``build/browser/<name>.png`` if the block raises, then re-raise."""
    try:
        yield
    except BaseException:
        ARTIFACTS.mkdir(parents=True, exist_ok=True)
        with contextlib.suppress(Exception):
            page.screenshot(path=str(ARTIFACTS / f"{name}.png"), full_page=True)
        raise


def committed_state() -> dict[str, tuple[int, int] | None]:
    """``(mtime_ns, size)`` of the committed notebook and every figure/result file."""
    files = [paths.NOTEBOOKS / f"{NAME}.ipynb", *paths.FIGURES.glob("01_*"), *paths.RESULTS.glob("01_*")]
    return {str(p): (p.stat().st_mtime_ns, p.stat().st_size) if p.exists() else None for p in files}


def caption(label: Locator) -> tuple[int, int, str]:
    """``(step, last, rest)`` parsed from the viewer's ``"Step t/T | ..."`` label."""
    text = label.inner_text().strip()
    match = CAPTION.match(text)
    assert match, f"the viewer's label reads {text!r}, expected 'Step t/T | ...'"
    return int(match[1]), int(match[2]), match[3]


def wait_for_step(page: Page, label: Locator, image: Locator, step: int, last: int, old_src: str) -> str:
    """Wait until the kernel has redrawn frame ``step``: the label names it and the image
    ``src`` differs from ``old_src``. Returns the image's pixel fingerprint."""
    wait_for_caption(page, label, step, last, STEP_TIMEOUT_MS)
    try:
        page.wait_for_function(
            "([img, old]) => img.src && img.src !== old", arg=[image.element_handle(), old_src], timeout=STEP_TIMEOUT_MS
        )
    except PlaywrightTimeoutError:
        pytest.fail(f"the label reached step {step} but the image src did not change in {STEP_TIMEOUT_MS} ms")
    return image.evaluate(PIXELS)


def wait_for_caption(page: Page, label: Locator, step: int, last: int, timeout_ms: int) -> None:
    """Wait until the label reads ``"Step <step>/<last> | ..."``; fail naming what it reads."""
    try:
        page.wait_for_function(
            "([el, prefix]) => el.textContent.trim().startsWith(prefix)",
            arg=[label.element_handle(), f"Step {step}/{last} |"],
            timeout=timeout_ms,
        )
    except PlaywrightTimeoutError:
        pytest.fail(
            f"after {timeout_ms} ms the viewer's label reads {label.inner_text()!r}, "
            f"expected 'Step {step}/{last} | ...' (did the kernel redraw?)"
        )


def open_and_run(page: Page, server: LabServer) -> None:
    """Open the notebook, wait for its kernel, run all cells; fail on any error output,
    else wait until every code cell has run and the kernel is idle."""
    page.goto(server.notebook_url(NAME), timeout=KERNEL_TIMEOUT_MS)
    page.wait_for_function(STASH_PANEL, timeout=KERNEL_TIMEOUT_MS)
    ok = page.evaluate(RUN_ALL, RUN_TIMEOUT_MS)
    errors = page.evaluate(ERRORS)
    assert not errors, "error output in the notebook:\n" + "\n".join(errors)
    assert ok is True, "notebook:run-all-cells reported failure (but no error output)"
    page.wait_for_function(ALL_EXECUTED, timeout=RUN_TIMEOUT_MS)


def step_viewer(page: Page) -> int:
    """Drive the viewer: ArrowRight, ArrowLeft, then Play to the end. Returns ``T``."""
    viewers = page.locator(".jp-OutputArea-output .widget-vbox:has(img.widget-image)")
    viewers.first.wait_for(timeout=STEP_TIMEOUT_MS)
    assert viewers.count() == 1, f"expected one rollout viewer in the outputs, found {viewers.count()}"
    viewer = viewers.first
    image, label = viewer.locator("img.widget-image"), viewer.locator("div.widget-label")
    handle, readout = viewer.locator(".widget-hslider .noUi-handle"), viewer.locator(".widget-hslider .widget-readout")
    step, last, what = caption(label)
    assert step == 0 and last >= 3 and what.startswith("action ("), (step, last, what)
    assert image.get_attribute("width") == "318"
    src0, pixels0 = image.get_attribute("src"), image.evaluate(PIXELS)

    handle.focus()
    page.keyboard.press("ArrowRight")
    pixels1 = wait_for_step(page, label, image, 1, last, src0)
    assert pixels1 != pixels0, "frame 1 shows the same pixels as frame 0"
    assert readout.inner_text().strip() == "1" and handle.get_attribute("aria-valuenow") == "1.0"

    src1 = image.get_attribute("src")
    page.keyboard.press("ArrowLeft")
    assert wait_for_step(page, label, image, 0, last, src1) == pixels0, "back at step 0 the frame differs"

    src = image.get_attribute("src")
    viewer.locator(".widget-play button:has(i.fa-play)").click()
    wait_for_caption(page, label, last, last, STEP_TIMEOUT_MS + 1000 * last)  # Play steps every 400 ms
    step, _, what = caption(label)
    assert step == last and what.startswith("goal reached |"), (step, what)
    assert readout.inner_text().strip() == str(last), "the slider readout did not follow Play to the last step"
    pixels_end = wait_for_step(page, label, image, last, last, src)
    assert pixels_end not in (pixels0, pixels1)
    return last


SAVE = """async () => {
    await window.jupyterapp.commands.execute("docmanager:save");
    return window.visgailPanel.context.model.dirty;
}"""


def save_and_check_pair(page: Page, root: Path) -> None:
    """Save the notebook from the page; check that jupytext wrote the twin and that,
    stripped, the saved pair passes ``notebook_checks``."""
    notebook, twin = root / f"{NAME}.ipynb", root / f"{NAME}.py"
    assert twin_problems(notebook) == [], "lab_copy should leave each pair in sync"
    twin_before = twin.stat().st_mtime_ns
    assert page.evaluate(SAVE) is False, "the notebook is still dirty after docmanager:save"
    page.wait_for_function("() => !window.visgailPanel.context.model.dirty", timeout=STEP_TIMEOUT_MS)
    assert twin.stat().st_mtime_ns != twin_before, "saving in JupyterLab did not write the py:percent twin"
    saved = json.loads(notebook.read_text())
    assert any(c.get("outputs") for c in saved["cells"]), "the saved notebook should hold the run's outputs"
    assert clean_problems(notebook), "outputs should fail the clean check before stripping"
    assert "quick = True" in twin.read_text(), "the twin does not hold the saved parameters"
    strip(notebook)
    assert clean_problems(notebook) == [], clean_problems(notebook)
    assert twin_problems(notebook) == [], twin_problems(notebook)


@pytest.mark.timeout(300)
def test_notebook_01_runs_in_jupyterlab_and_the_viewer_steps(lab):
    server, out, root = lab
    before = committed_state()
    assert f"token={server.token}" in server.log_tail(200), "tools/lab.py did not print the URL with its token"
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), headless=True, args=list(CHROMIUM_ARGS))
        try:
            page = browser.new_page(viewport={"width": 1400, "height": 1000})
            with screenshot_on_failure(page, "test_notebook_01"):
                open_and_run(page, server)
                last = step_viewer(page)
                errors = page.evaluate(ERRORS)
                assert not errors, "error output after stepping the viewer:\n" + "\n".join(errors)
                save_and_check_pair(page, root)
        finally:
            browser.close()
    result = json.loads((out / "results" / f"{NAME}.json").read_text())
    assert result["parameters"]["quick"] is True and result["rollout"]["steps"] == last
    assert sorted(p.name for p in (out / "figures").iterdir()) == [
        "01_expert_rollout.png",
        "01_game_gallery.png",
        "01_manyhot_channels.png",
    ]
    assert committed_state() == before, "the browser run wrote into the repository"
