"""The report page as a reader sees it (issue 16): ``index.html`` in headless Chromium at
1400 px wide. Every image loads; a figure with text beside it fills its column (about two
thirds of the row) and the text beside it needs no scroll bar of its own; a figure without
text is drawn at its own size or the page's width, whichever is less. Skipped where Chromium
is not installed (Debian's ``chromium`` package)."""

import json
import shutil
import subprocess
import tempfile
from pathlib import Path

import matplotlib.image
import numpy as np
import pytest

pytestmark = pytest.mark.slow

BROWSER = next((b for b in ("chromium", "chromium-browser", "google-chrome") if shutil.which(b)), None)
WIDTH = 1400
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
         "--disable-component-update", "--disable-sync", "--no-first-run", f"--window-size={WIDTH},2000"]

#: measures the laid-out page once every image has loaded, into <body data-measured='...'>
_MEASURE = """<script>
window.addEventListener('load', () => {
  const imgs = [...document.images].map(i => ({src: i.getAttribute('src'), broken: !(i.complete && i.naturalWidth > 0),
      natural: i.naturalWidth, width: i.getBoundingClientRect().width,
      column: (i.closest('.row') || i.closest('figure') || document.body).getBoundingClientRect().width,
      beside: !!i.closest('.row')}));
  const sides = [...document.querySelectorAll('.side')].map(s => ({scroll: s.scrollHeight, client: s.clientHeight,
      overflow: getComputedStyle(s).overflowY}));
  const root = document.documentElement;
  document.body.setAttribute('data-measured', JSON.stringify({imgs, sides, page: document.body.clientWidth,
      overflow_x: root.scrollWidth - root.clientWidth}));
});
</script>"""


def _chromium(*args, cwd):
    with tempfile.TemporaryDirectory() as profile:
        return subprocess.run([BROWSER, *FLAGS, f"--user-data-dir={profile}", *args], cwd=cwd, capture_output=True,
                              text=True, timeout=180)


@pytest.fixture(scope="module")
def page(tiny_report):
    if BROWSER is None:
        pytest.skip("no Chromium (apt-get install chromium)")
    out = Path(tiny_report["out_dir"])
    probe = out / "index-measured.html"
    probe.write_text((out / "index.html").read_text(encoding="utf-8").replace("</body>", _MEASURE + "</body>"),
                     encoding="utf-8")
    dom = _chromium("--virtual-time-budget=10000", "--dump-dom", probe.as_uri(), cwd=out)
    start = dom.stdout.find("data-measured=\"")
    assert start >= 0, dom.stderr[-2000:]
    import html

    raw = dom.stdout[start + len("data-measured=\""):]
    measured = json.loads(html.unescape(raw[: raw.index('"')]))
    shot = out / "index-screenshot.png"
    _chromium(f"--screenshot={shot}", (out / "index.html").as_uri(), cwd=out)
    return {"measured": measured, "screenshot": shot}


def test_every_image_loads(page):
    imgs = page["measured"]["imgs"]
    assert imgs, "the page shows no image"
    assert [i["src"] for i in imgs if i["broken"]] == []


def test_figures_fill_their_column(page):
    for i in page["measured"]["imgs"]:
        if i["beside"]:  # text beside it: the figure takes about two thirds of the row
            assert 0.6 * i["column"] <= i["width"] <= 0.75 * i["column"], i
        else:            # its own size, or the column's when it is wider
            assert i["width"] >= 0.98 * min(i["natural"], i["column"]), i


def test_text_beside_a_figure_needs_no_scroll_bar_of_its_own(page):
    for s in page["measured"]["sides"]:
        assert s["overflow"] == "visible" and s["scroll"] <= s["client"] + 1, s


def test_the_page_does_not_scroll_sideways(page):
    """Nothing is wider than the window (a bordered image at max-width 100% of content-box width
    was 2 px too wide and made the whole page scroll sideways)."""
    assert page["measured"]["overflow_x"] <= 0, page["measured"]["overflow_x"]


def test_the_screenshot_is_the_page_at_its_width(page):
    img = matplotlib.image.imread(page["screenshot"])
    assert img.shape[1] == WIDTH
    assert np.std(img[..., :3]) > 0.05  # not a blank page: figures and text are drawn
