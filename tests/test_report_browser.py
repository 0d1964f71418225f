"""The Snakemake report as a reader sees it: figures visible offline, captions, landing page.

Slow tier: the report of the session's shared workflow run (``report`` in tests/conftest.py,
built once for these tests and the end-to-end one). The HTML checks always run; the rendering
checks need Debian's ``chromium`` (headless) and the LaTeX checks ``pdflatex``, each skipped
with its reason where it is not installed (decision 0077).
"""

from __future__ import annotations

import base64
import re
import shutil
import subprocess
from pathlib import Path

import pytest
import yaml

from hapfid.tables import LATEX_PACKAGES

pytestmark = pytest.mark.slow
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
PDFLATEX = shutil.which("pdflatex")
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _scene_of(tree: Path, figure: str) -> dict:
    config = yaml.safe_load((tree / "config" / "config.yaml").read_text())
    scene = config["theory"]["figures"][figure]["scene"]
    return yaml.safe_load((tree / scene).read_text())


def test_every_figure_is_embedded_as_a_png(report, workflow_tree):
    html = report.read_text(errors="replace")
    # data:image/png;charset=utf8;filename=NAME.png;base64,DATA
    pngs = dict(re.findall(r"data:image/png;[^,]*?filename=([^;,]+)\.png;base64,"
                           r"([A-Za-z0-9+/=]{16})", html))
    pdfs = set(re.findall(r"data:application/pdf;[^,]*?filename=([^;,]+)\.pdf;", html))
    figures = sorted(p.stem for p in (workflow_tree / "results" / "e2e").glob("*.png"))
    assert figures
    for name in figures:
        assert name in pngs, f"{name}.png is not in the report"
        assert base64.b64decode(pngs[name])[:8] == PNG_MAGIC
        assert name in pdfs, f"{name}.pdf is not beside its PNG"


def test_captions_quote_the_scene_and_the_claim_and_there_is_a_landing_page(report,
                                                                           workflow_tree):
    html = report.read_text(errors="replace")
    description = " ".join(_scene_of(workflow_tree, "fig04a_damper_cutoff")["description"].split())
    first_words = " ".join(description.split()[:6])
    assert first_words in html
    assert "Claim tested" in html
    assert "How the workflow runs" in html and "Reading the figures" in html


#: Opens one result of the report's app as a reader's click does (app.setView, see
#: snakemake/report/html_reporter/template/components/result_view_button.js).
_OPEN_RESULT = """<script>
window.addEventListener("load", function () {
  setTimeout(function () {
    const key = Object.keys(results).find(k => k.endsWith("/%s"));
    app.setView({content: "img", contentPath: results[key].data_uri, resultPath: key,
                 navbarMode: "resultinfo"});
  }, 500);
});
</script>"""


def _chromium(page: Path, shot: Path) -> str:
    """Open ``page`` headless once: its screenshot into ``shot``, its rendered DOM returned."""
    flags = ["--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
             "--virtual-time-budget=15000", "--window-size=1400,1300"]
    run = subprocess.run([CHROMIUM, *flags, f"--screenshot={shot}", "--dump-dom", page.as_uri()],
                         capture_output=True, text=True, timeout=180)
    assert shot.exists(), run.stderr[-2000:]
    return run.stdout


def _drawn(image, box) -> bool:
    """Whether ``box`` shows a figure: a white page with dark ink on it.

    An embedded PDF that the browser cannot show is one flat colour (measured: grey 38, sd 0).
    """
    from PIL import ImageStat

    region = image.crop(box).convert("L")
    histogram = region.histogram()
    total = max(1, sum(histogram))
    white, ink = sum(histogram[240:]) / total, sum(histogram[:120]) / total
    return white > 0.5 and ink > 0.005 and ImageStat.Stat(region).stddev[0] > 10


@pytest.mark.skipif(CHROMIUM is None, reason="chromium is not installed (Debian: apt-get "
                    "install chromium); the report's rendering is not checked here")
def test_the_report_renders_in_a_headless_browser(report, tmp_path):
    from PIL import Image

    shot = tmp_path / "landing.png"
    dom = _chromium(report, shot)
    assert "How the workflow runs" in dom  # the landing page, rendered by the report's app
    assert "Rendered dynamics (sections 2-4)" in dom
    low, high = Image.open(shot).convert("L").getextrema()
    assert high - low > 100  # not a blank page
    # A figure as a reader opens it: its PNG drawn in the content pane, its caption beside it.
    html = report.read_text(errors="replace")
    page = tmp_path / "figure.html"
    end = html.rfind("</body>")
    page.write_text(html[:end] + _OPEN_RESULT % "fig04a_damper_cutoff.png" + html[end:])
    shot = tmp_path / "figure.png"
    dom = _chromium(page, shot)
    image = Image.open(shot)
    width, height = image.size
    # the content pane (right of the caption pane) shows the figure
    assert _drawn(image, (int(0.62 * width), int(0.2 * height), width, int(0.8 * height)))
    assert "Claim tested" in dom and "fig04a_damper_cutoff.png" in dom


@pytest.mark.skipif(PDFLATEX is None, reason="pdflatex is not installed (Debian: texlive-latex-"
                    "base, texlive-latex-recommended, texlive-latex-extra, texlive-science)")
def test_every_tex_table_of_the_release_compiles(workflow_tree, tmp_path):
    tables = sorted((workflow_tree / "results" / "e2e").rglob("*.tex"))
    assert len(tables) >= 5
    inputs = "\n".join(f"\\input{{{t}}}\\clearpage" for t in tables)
    (tmp_path / "all.tex").write_text(
        "\\documentclass{article}\\usepackage[T1]{fontenc}"
        f"\\usepackage{{{','.join(LATEX_PACKAGES)}}}\\begin{{document}}\n{inputs}\n"
        "\\end{document}\n")
    run = subprocess.run([PDFLATEX, "-interaction=nonstopmode", "-halt-on-error", "all.tex"],
                         cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stdout[-3000:]
