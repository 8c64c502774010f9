"""The report in a real browser: every image loads from file:// and the claims table has a
column per case.

Headless Chromium without Selenium: a copy of report.html with a small script appended is
opened with --dump-dom; on `load` the script writes each image's naturalWidth and the claims
table's column heads into the DOM, which --dump-dom prints. This needs no WebDriver (no
chromedriver version pinning, no test dependency) and checks what a reader's browser does.
"""

from __future__ import annotations

import json
import re
import shutil
import subprocess
from pathlib import Path

import pytest

from contactnet.paper.reproduce import PaperOptions, reproduce

from test_paper import SMOKE, FakeBackends

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
pytestmark = pytest.mark.skipif(CHROMIUM is None, reason="chromium is not installed")
ROOT = Path(__file__).resolve().parents[1]

CHECK_SCRIPT = """
<script>
window.addEventListener('load', () => {
  const images = Array.from(document.images).map(i => ({src: i.getAttribute('src'),
                                                         width: i.complete ? i.naturalWidth : 0}));
  const heads = Array.from(document.querySelectorAll('#claims th.case-column')).map(t => t.textContent.trim());
  const out = document.createElement('pre');
  out.id = 'contactnet-check';
  const claims = document.querySelector('#claims');
  const page = document.documentElement;
  out.textContent = JSON.stringify({images: images, heads: heads,
                                    claims_right: claims ? claims.getBoundingClientRect().right : null,
                                    viewport: page.clientWidth, page_width: page.scrollWidth});
  document.body.appendChild(out);
});
</script>
"""


def browser_check(report: Path, tmp_path: Path, width: int = 1280) -> dict:
    """Open a checking copy of `report` (beside it, so relative paths hold) in a window `width`
    pixels wide and read the result."""
    probe = report.with_name("report_check.html")
    probe.write_text(report.read_text(encoding="utf-8").replace("</body>", CHECK_SCRIPT + "</body>"),
                     encoding="utf-8")
    profile = tmp_path / "chromium-profile"
    cmd = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
           "--disable-background-networking", "--disable-component-update", "--disable-sync",
           f"--user-data-dir={profile}", "--allow-file-access-from-files",
           "--virtual-time-budget=10000", f"--window-size={width},2000", "--dump-dom", probe.as_uri()]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    match = re.search(r'<pre id="contactnet-check">(.*?)</pre>', done.stdout, re.S)
    assert match, f"the check script did not run; chromium said: {done.stderr[-2000:]}"
    text = match.group(1).replace("&quot;", '"').replace("&amp;", "&").replace("&lt;", "<").replace("&gt;", ">")
    return json.loads(text)


def _assert_report_reads(report: Path, case_names: list[str], tmp_path: Path) -> None:
    result = browser_check(report, tmp_path)
    assert result["images"], "the report shows no image"
    for image in result["images"]:
        assert image["width"] > 0, f"image {image['src']} did not load"
    assert result["heads"] == [name.replace("_", " ") for name in case_names]


def test_generated_report_loads_in_chromium(tmp_path):
    out = tmp_path / "paper"
    fake = FakeBackends()
    result = reproduce(PaperOptions(out_dir=out, cases_dir=SMOKE, seeds=1, progress=False, modulus_case=None),
                       run_case=fake.run_case, analyze_run=fake.analyze_run)
    _assert_report_reads(out / "report.html", result.table.cases, tmp_path)


def test_a_missing_image_is_detected(tmp_path):
    # The check must be able to fail: delete one figure and it reports width 0 for it.
    out = tmp_path / "paper"
    fake = FakeBackends()
    reproduce(PaperOptions(out_dir=out, cases_dir=SMOKE, seeds=1, progress=False, modulus_case=None),
              run_case=fake.run_case, analyze_run=fake.analyze_run)
    (out / "figures" / "cuboid_centric.png").unlink()
    widths = {i["src"]: i["width"] for i in browser_check(out / "report.html", tmp_path)["images"]}
    assert widths["figures/cuboid_centric.png"] == 0
    assert widths["figures/comparison.png"] > 0


@pytest.mark.skipif(not (ROOT / "results" / "paper" / "report.html").is_file(),
                    reason="no committed results/paper/report.html")
def test_committed_report_loads_in_chromium(tmp_path):
    # Copied, so the committed folder is never written to; report and figures only (no runs/).
    copy = tmp_path / "committed"
    shutil.copytree(ROOT / "results" / "paper", copy, ignore=shutil.ignore_patterns("runs"))
    cases = json.loads((copy / "claims.json").read_text())["cases"]
    _assert_report_reads(copy / "report.html", cases, tmp_path)


@pytest.mark.parametrize("width", [1000, 1600])
def test_the_claims_table_fits_the_window(tmp_path, width):
    """No column of the claims table (the last, 'overall', above all) is cut off at 1000 px:
    the committed report and a freshly rendered one."""
    import re as _re

    template = (ROOT / "src/contactnet/paper/templates/report.html.j2").read_text(encoding="utf-8")
    committed = ROOT / "results/paper/report.html"
    style = _re.compile(r"<style>.*?</style>", _re.S)
    # the committed page carries the template's styles (its runs are not in the checkout to render it again)
    assert style.search(committed.read_text(encoding="utf-8")).group(0) == style.search(template).group(0)
    copy = tmp_path / "committed"
    shutil.copytree(committed.parent, copy)
    fresh = tmp_path / "fresh"
    reproduce(PaperOptions(out_dir=fresh, cases_dir=SMOKE, seeds=1, progress=False),
              run_case=FakeBackends().run_case, analyze_run=FakeBackends().analyze_run)
    for report in (copy / "report.html", fresh / "report.html"):
        seen = browser_check(report, tmp_path, width)
        assert seen["claims_right"] is not None and seen["claims_right"] <= seen["viewport"], seen
        assert seen["page_width"] <= seen["viewport"], f"{report}: the page scrolls sideways at {width} px"
