"""The built book in a real browser: every page loads offline, tables and math show, sliders move.

Needs the book built (``make test`` builds it with QUICK=1 first) and Debian's Chromium.
Screenshots of every page at 1280 and 400 px are kept in ``_build/screenshots`` where LEGMODEL_SCREENSHOTS
is set (`LEGMODEL_SCREENSHOTS=1 make test`): about a quarter of the test's time (1.2-2.5 s of a page's 7-8 s).
"""

import functools
import http.server
import os
import re
import socketserver
import threading
from html import unescape
from pathlib import Path

import pytest

from legmodel import book

ROOT = Path(__file__).resolve().parent.parent
HTML = ROOT / "_build" / "html"
SHOTS = ROOT / "_build" / "screenshots"
CHROMIUM = Path("/usr/bin/chromium")
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync"]

pytestmark = pytest.mark.browser


def pages() -> list[Path]:
    return sorted(p for p in HTML.rglob("*.html") if "_static" not in p.parts and p.name not in ("genindex.html",))


def test_book_is_built():
    assert (HTML / "book" / "generated" / "results.html").exists(), "build the book first: make book QUICK=1"


def test_no_page_references_the_internet():
    pattern = re.compile(r'<(?:script|link)[^>]+(?:src|href)="(?:https?:)?//[^"]+"')
    offenders = [str(p.relative_to(HTML)) for p in pages() if pattern.search(p.read_text())]
    assert not offenders, offenders


#: A Markdown table row or separator left as text (CommonMark typesets "---" as an em dash).
RAW_TABLE = re.compile(r"^\s*\|.*\|\s*$|\|\s*:?(?:-{3,}|\u2014|\u2013)", re.MULTILINE)


def test_no_page_shows_a_markdown_table_as_text():
    from html.parser import HTMLParser

    class Text(HTMLParser):
        def __init__(self):
            super().__init__()
            self.skip, self.parts = 0, []

        def handle_starttag(self, tag, attrs):
            self.skip += tag in ("script", "style", "pre", "code")

        def handle_endtag(self, tag):
            self.skip -= tag in ("script", "style", "pre", "code") and self.skip > 0

        def handle_data(self, data):
            if not self.skip:
                self.parts.append(data)

    offenders = []
    for p in pages():
        t = Text()
        t.feed(p.read_text())
        text = "".join(t.parts)
        if RAW_TABLE.search(text):
            offenders.append((str(p.relative_to(HTML)), RAW_TABLE.search(text).group(0)[:80]))
    assert not offenders, offenders


# every chapter also carries the table of its parameters (``page.header``)
@pytest.mark.parametrize(("page", "tables"), [
    ("book/generated/results.html", 7),  # III, IV, change against config 0, findings, checks, diagnostics
    ("book/generated/search.html", 4),  # the optima per configuration, the certificate, the cost
    ("book/generated/fidelity.html", 6),  # the gap, the unknowns, the readings, the P_mean candidates and ratios
    ("book/generated/beyond.html", 3),  # without and with pretension, the held design
    ("book/generated/modelling.html", 2),  # the muscles
    ("book/generated/trajectory_optimisation.html", 2),  # the stages
    ("book/generated/reproduction_notes.html", 3),  # the choices, the sensitivity
    ("book/generated/explore.html", 1),
    ("book/learning_path.html", 1),  # the order of the chapters
])
def test_pages_carry_their_tables(page, tables):
    assert (HTML / page).read_text().count("<table") >= tables, page


def chapters() -> list[Path]:
    """The chapters computed from a run of the leg (the pendulum's is the same in every build)."""
    return sorted(p for p in (HTML / "book" / "generated").glob("*.html") if p.stem != "pendulum")


def test_every_chapter_says_with_which_parameters_and_build_it_was_made():
    quick = {p.name: 'class="admonition warning quick-build"' in p.read_text() for p in chapters()}
    assert len(quick) == len(book.NOTEBOOKS) - len(book.STANDALONE)
    assert len(set(quick.values())) == 1, f"the quick-build box on some chapters only: {quick}"
    for p in chapters():
        text = p.read_text()
        assert 'class="effective-parameters"' in text, f"{p.name}: no parameter table"
        assert str(ROOT) not in text, f"{p.name} shows a path of the build machine"
    if all(quick.values()):  # a quick build does not compare its numbers with the paper's
        results = (HTML / "book" / "generated" / "results.html").read_text()
        assert "ours beside the paper" not in results and "ours, the paper, difference" not in results


@pytest.fixture(scope="module")
def server():
    handler = functools.partial(http.server.SimpleHTTPRequestHandler, directory=str(HTML))
    handler.log_message = lambda *a: None
    with socketserver.TCPServer(("127.0.0.1", 0), handler) as httpd:
        thread = threading.Thread(target=httpd.serve_forever, daemon=True)
        thread.start()
        yield f"http://127.0.0.1:{httpd.server_address[1]}"
        httpd.shutdown()


@pytest.fixture(scope="module")
def browser():
    assert CHROMIUM.exists(), "Debian's chromium is missing (make test installs it)"
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=str(CHROMIUM), args=ARGS)  # a fresh profile per launch
        yield b
        b.close()


def open_page(browser, url, width: int = 1280):
    page = browser.new_page(viewport={"width": width, "height": 900})
    errors, failed = [], []
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.on("requestfailed", lambda r: failed.append(r.url))
    page.on("response", lambda r: failed.append(f"{r.status} {r.url}") if r.status >= 400 else None)
    page.goto(url, wait_until="networkidle")
    # a long page (the animation's frames inline) may still be parsing when the network is idle
    page.wait_for_load_state("load")
    page.wait_for_function("document.readyState === 'complete'")
    return page, errors, failed


def test_every_page_loads_cleanly(server, browser):
    shots = bool(os.environ.get("LEGMODEL_SCREENSHOTS"))  # a quarter of the time: when asked for
    SHOTS.mkdir(parents=True, exist_ok=True)
    assert pages()
    for p in pages():
        rel = p.relative_to(HTML).as_posix()
        for width in (1280, 400):  # a laptop and a phone; the screenshots stay in the build folder
            page, errors, failed = open_page(browser, f"{server}/{rel}", width)
            suffix = "" if width == 1280 else f"-{width}px"
            if shots:
                page.screenshot(path=str(SHOTS / (rel.replace("/", "_") + suffix + ".png")), full_page=True)
            page.wait_for_timeout(300)  # fit-tables.js tightens a wide table as its fonts arrive
            wide = page.evaluate(OVERFLOWING)
            page.close()
            assert not errors, (rel, width, errors)
            assert not failed, (rel, width, failed)
            assert not wide, f"{rel} at {width} px, cut off at the column's edge (element, content, column px): {wide}"


#: Tables, printed outputs and displayed equations whose content is wider than the box they scroll
#: in (a reader sees them cut off), and the page itself wider than the screen.
OVERFLOWING = """() => {
  const out = [];
  const box = (el) => { let c = el.parentElement;
    while (c && c !== document.body && getComputedStyle(c).overflowX === 'visible') c = c.parentElement;
    return c || document.body; };
  document.querySelectorAll('.bd-article table, .bd-article .cell_output pre').forEach((el) => {
    if (el.closest('.text_html .highlight')) return;  // a code listing scrolls sideways; printed text wraps
    const c = box(el);
    if (c.scrollWidth > c.clientWidth + 2)
      out.push([el.tagName + ' ' + (el.innerText || '').slice(0, 40).replace(/\\s+/g, ' '),
                c.scrollWidth, c.clientWidth]);
  });
  document.querySelectorAll('.bd-article mjx-container[display="true"]').forEach((el) => {
    if (el.scrollWidth > el.clientWidth + 2) out.push(['equation', el.scrollWidth, el.clientWidth]);
  });
  if (document.documentElement.scrollWidth > window.innerWidth + 2)
    out.push(['page', document.documentElement.scrollWidth, window.innerWidth]);
  return out; }"""


def test_every_chapter_offers_its_notebook_without_machine_paths():
    for p in chapters() + [HTML / "book" / "generated" / "pendulum.html"]:
        html = p.read_text()
        assert "btn-download-source-button" in html, p.name
        source = HTML / "_sources" / "book" / "generated" / f"{p.stem}.ipynb"
        assert source.exists(), source
        assert str(ROOT) not in source.read_text(), f"{source.name} names a path of the build machine"


def test_search_page_shows_its_evidence(server, browser):
    page, errors, _ = open_page(browser, f"{server}/book/generated/search.html")
    text = page.inner_text("main")
    assert "nesting certificate" in text.lower()
    assert "Certificate" in text or "Nesting certificate violated" in text  # the box says which
    assert page.locator("main img").count() >= 3  # the optima and two landscapes
    assert not errors
    page.close()


def test_results_page_shows_tables_and_math(server, browser):
    page, _, _ = open_page(browser, f"{server}/book/generated/results.html")
    text = page.inner_text("main")
    assert "Table III" in text
    assert "Table IV" in text
    assert "E_total" in text
    assert page.locator("table").count() >= 3
    page.close()
    page, _, _ = open_page(browser, f"{server}/book/generated/trajectory_optimisation.html")
    page.wait_for_selector("mjx-container", timeout=20000)
    assert page.locator("mjx-container").count() > 0
    page.close()


def test_each_slider_changes_the_energies(server, browser):
    page, errors, _ = open_page(browser, f"{server}/book/generated/explore.html")
    page.wait_for_selector(".js-plotly-plot", timeout=20000)
    plots = page.locator(".js-plotly-plot")
    assert plots.count() == 3
    for i in range(3):
        plot = plots.nth(i)
        texts = "el => Array.from(el.querySelectorAll('.bartext')).map(t => t.textContent)"
        before = plot.evaluate(texts)
        steps = plot.locator(".slider-rail-touch-rect")
        plot.scroll_into_view_if_needed()
        box = steps.first.bounding_box()
        page.mouse.click(box["x"] + 3, box["y"] + box["height"] / 2)  # the first (smallest) value
        page.wait_for_timeout(600)
        after = plot.evaluate(texts)
        assert before and after
        assert before != after, f"slider {i} did not change the energies: {before}"
    page.screenshot(path=str(SHOTS / "explore-after-sliders.png"), full_page=True)
    assert not errors
    page.close()


def test_the_teaching_chapter_shows_its_code_figure_and_answers():
    html = (HTML / "book" / "generated" / "pendulum.html").read_text()
    text = unescape(re.sub(r"<[^>]+>", "", html))  # the code is highlighted token by token
    assert "def solve(p: Pendulum" in text and "Hermite interpolation at the midpoint" in text  # the file, whole
    assert "<img" in html and "Answers (click to show)" in text
    assert "output traceback" not in html  # an error cell


def test_the_motion_plays_without_a_kernel(server, browser):
    page, errors, _ = open_page(browser, f"{server}/book/generated/results.html")
    page.wait_for_selector(".js-plotly-plot", timeout=20000)
    anim = page.locator(".js-plotly-plot").first
    anim.scroll_into_view_if_needed()
    state = "el => [el._fullLayout.sliders[0].active, JSON.stringify(el.data.map(t => t.x))]"
    before = anim.evaluate(state)
    page.wait_for_timeout(1200)
    assert anim.evaluate(state) == before, "the animation plays before its reader presses Play"
    assert anim.evaluate("el => el._fullLayout.annotations.map(a => a.text).join(' ')").count("config") >= 2
    anim.locator(".updatemenu-button").first.click()  # Play
    page.wait_for_timeout(2000)
    after = anim.evaluate(state)
    assert after[0] > before[0], "the time slider did not advance"
    assert after[1] != before[1], "the leg did not move"
    anim.locator(".updatemenu-button").nth(1).click()  # Pause: no uncaught error
    page.wait_for_timeout(800)
    paused = anim.evaluate(state)
    page.wait_for_timeout(800)
    assert anim.evaluate(state) == paused, "Pause did not stop the animation"
    names = anim.evaluate("el => el.data.map(t => t.name)")
    assert {"CoM", "ZMP", "base of support"} <= set(names)
    page.screenshot(path=str(SHOTS / "results-motion-playing.png"))
    assert not errors
    page.close()


def test_the_sweep_sliders_answer_the_keyboard_and_list_the_designs(server, browser):
    page, errors, _ = open_page(browser, f"{server}/book/generated/explore.html")
    page.wait_for_selector(".js-plotly-plot", timeout=20000)
    plot = page.locator(".js-plotly-plot").first
    before = plot.evaluate("el => Array.from(el.querySelectorAll('.bartext')).map(t => t.textContent)")
    keys = page.locator(".sweep-keys input").first
    keys.focus()
    page.keyboard.press("Home")  # the first step
    page.wait_for_timeout(500)
    after = plot.evaluate("el => Array.from(el.querySelectorAll('.bartext')).map(t => t.textContent)")
    assert before != after, "the keyboard did not move the slider"
    assert plot.evaluate("el => el._fullLayout.sliders[0].active") == 0
    text = page.inner_text("main")
    assert page.locator("table.sweep-steps").count() == 3
    assert "k " in text and "n " in text and "the paper's" in text  # designs per step, the reference marked
    assert "largest change of E_total" in text
    assert "Move a slider: the configuration is re-solved" not in text  # no inert live widget
    assert not errors
    page.close()


def test_figures_enlarge_on_click_and_carry_numbered_captions(server, browser):
    page, errors, _ = open_page(browser, f"{server}/book/generated/results.html")
    text = page.inner_text("main")
    for n, fig in ((1, "Fig. 7"), (2, "Fig. 8"), (3, "Fig. 9")):
        assert re.search(rf"Figure {n} \(the paper.s {fig}\)", text), f"no caption for Figure {n}"
    img = page.locator(".cell_output img").first
    img.scroll_into_view_if_needed()
    img.click()
    assert page.locator(".figure-overlay").evaluate("el => getComputedStyle(el).display") != "none"
    page.keyboard.press("Escape")
    assert page.locator(".figure-overlay").evaluate("el => getComputedStyle(el).display") == "none"
    assert not errors
    page.close()
    # on a phone the enlarged figure keeps its own width and the overlay pans (legible text)
    page, errors, _ = open_page(browser, f"{server}/book/generated/results.html", 400)
    img = page.locator(".cell_output img").first
    img.scroll_into_view_if_needed()
    img.click()
    assert page.locator(".figure-overlay img").evaluate("el => el.getBoundingClientRect().width") >= 800
    assert not errors
    page.close()


def test_every_chapter_ends_with_exercises_and_their_answers():
    for p in chapters() + [HTML / "book" / "generated" / "pendulum.html"]:
        text = unescape(re.sub(r"<[^>]+>", "", p.read_text()))
        assert "Exercises" in text and "Answers (click to show)" in text, p.name


def test_the_book_carries_its_source():
    import tarfile

    archive = HTML / "legmodel-source.tar.gz"
    assert archive.exists(), "the build did not archive the repository"
    with tarfile.open(archive) as tar:
        names = set(tar.getnames())
    assert {"legmodel/pyproject.toml", "legmodel/legmodel/course/pendulum.py", "legmodel/LICENSE"} <= names
    intro = (HTML / "book" / "intro.html").read_text()
    assert 'href="../legmodel-source.tar.gz"' in intro
    assert "This build is of commit" in intro  # which commit the archive and the numbers are


def test_the_first_page_says_what_this_build_finds(tmp_path):
    """The findings box is the build's own: the text the builder computes from its (quick) results,
    with a verdict for each claim and a working link to the evidence."""
    from legmodel.book.builder import findings
    from legmodel.book.params import defaults

    intro = unescape(re.sub(r"<[^>]+>", "", (HTML / "book" / "intro.html").read_text()))
    params = defaults(quick=True)
    text = findings(book.compute(params, progress=None), params, tmp_path / "findings.md")
    assert "What this build finds" in intro and "This is a quick build" in intro
    for line in text.splitlines():
        if line.startswith("- **"):
            name, verdict = re.match(r"- \*\*(.+?): (.+?)\.\*\*", line).groups()
            assert f"{name}: {verdict}." in intro, f"the page lacks the claim {name} as the build judged it"
    html = (HTML / "book" / "intro.html").read_text()
    for target in re.findall(r'class="admonition tip findings".*?</div>', html, re.S)[0:1]:
        for href in re.findall(r'href="([^"#]+)', target):
            assert (HTML / "book" / href).exists(), f"the findings box links {href}, which is not built"


def test_every_figure_has_an_alt_text_from_its_caption_and_is_drawn_at_200_dpi():
    """No image's alt text is a file's hash; a figure's PNG holds at least twice the pixels it is shown
    at (the inline backend's retina format), so it stays sharp when enlarged."""
    import struct

    shown = 0
    for p in pages():
        for tag in re.findall(r"<img\b[^>]*>", p.read_text()):
            src = re.search(r'src="([^"]+)"', tag).group(1)
            alt = unescape(re.search(r'alt="([^"]*)"', tag).group(1)) if 'alt="' in tag else ""
            assert alt and not re.search(r"[0-9a-f]{16,}", alt), (p.name, src, alt)
            width = re.search(r'width="(\d+)|width: (\d+)px', tag)  # myst-nb writes the retina size as a style
            path = (p.parent / src).resolve()
            if src.endswith(".png") and width and path.exists() and "_images" in src:
                png_width = struct.unpack(">I", path.read_bytes()[16:20])[0]
                shown_px = int(width.group(1) or width.group(2))
                assert png_width >= 1.9 * shown_px, (p.name, src, png_width, shown_px)
                shown += 1
    assert shown, "no figure found to check"


def test_no_figure_is_too_small_to_read_at_the_column_width():
    """Every figure shown was measured in its kernel (``report.legibility``): none says under it that
    its smallest text is under 9 px where the book shows it."""
    from legmodel.report.legibility import ILLEGIBLE

    small = [(p.name, m) for p in pages() for m in re.findall(ILLEGIBLE + r"[^<]*", unescape(p.read_text()))]
    assert not small, small
