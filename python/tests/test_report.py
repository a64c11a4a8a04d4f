"""report.html in a real browser: headless Chromium, driven through ChromeDriver (WebDriver),
loads the report of a simulation, a plan, an ensemble, a closed-loop flight and a survey at a
desktop and at a phone's size.
Each page loads without a console error, draws something (a screenshot that is not blank),
redraws the cable when the slider moves (real key presses on the slider), lists every check of
verification.json, and nothing on it overlaps.

Needs Debian's chromium and chromium-driver (.ci/run installs them) and selenium (PyPI)."""

import io
import json
import os
import shutil
import subprocess
import tempfile

import pytest

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
PROBLEMS = os.path.join(ROOT, "problems")
CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
CHROMEDRIVER = shutil.which("chromedriver") or "/usr/bin/chromedriver"
SIZES = [(1280, 800), (390, 844)]


def cli():
    exe = os.environ.get("TOWCABLE_BIN", os.path.join(ROOT, "target", "release", "towcable"))
    if not os.path.exists(exe):
        pytest.skip("the towcable binary is not built (cargo build --release)")
    return exe


@pytest.fixture(scope="module")
def reports():
    """One run of each kind, into a temporary directory: {kind: its output directory}."""
    exe = cli()
    base = tempfile.mkdtemp(prefix="towcable-report-")
    dirs = {k: os.path.join(base, k) for k in ["simulate", "winch", "plan", "ensemble", "fly", "survey"]}
    subprocess.run([exe, "simulate", os.path.join(PROBLEMS, "u-turn.json"), "--out", dirs["simulate"], "--quiet"], check=True)
    # With the winch: a third panel, the scope's.
    subprocess.run([exe, "simulate", os.path.join(PROBLEMS, "pay-out.json"), "--out", dirs["winch"], "--quiet"], check=True)
    subprocess.run([exe, "plan", os.path.join(PROBLEMS, "line-turn.json"), "--out", dirs["plan"], "--quiet"], check=True)
    # line-turn-robust.json's uncertainty, flown on line-turn.json's plan: some runs miss.
    subprocess.run(
        [exe, "ensemble", os.path.join(PROBLEMS, "line-turn-robust.json"), "--plan", dirs["plan"], "--runs", "6",
         "--seed", "3", "--out", dirs["ensemble"], "--quiet"],
        check=False,
    )
    # line-turn.json's plan flown closed loop at sea (line-turn-sea.json's sensors and control).
    subprocess.run(
        [exe, "fly", os.path.join(PROBLEMS, "line-turn-sea.json"), "--plan", dirs["plan"], "--out", dirs["fly"],
         "--quiet"],
        check=False,
    )
    # A survey of two lines: one line change, its own page linked from the survey's.
    survey = os.path.join(base, "two-lines.json")
    with open(survey, "w") as f:
        json.dump({
            "name": "two lines", "problem": os.path.join(PROBLEMS, "line-turn.json"), "start_utc": "2026-06-01T06:00:00Z",
            "lines": {"pattern": {"start": {"lat_deg": 57.5, "lon_deg": 1.25}, "heading_deg": 0, "length_m": 1500,
                                  "spacing_m": 500, "count": 2, "side": "starboard"}},
            "run_in_m": 300, "run_out_m": 200, "cross_track_m": 10,
            "tide": {"epoch_utc": "2026-06-01T00:00:00Z",
                     "constituents": [{"name": "M2", "major_m_s": 0.3, "direction_deg": 45, "phase_deg": 0}]},
        }, f)
    subprocess.run([exe, "survey", survey, "--out", dirs["survey"], "--quiet"], check=False)
    yield dirs
    shutil.rmtree(base, ignore_errors=True)


@pytest.fixture(scope="module")
def browser():
    # CI (.ci/run) requires the browser; elsewhere the tests say why they are skipped.
    required = os.environ.get("TOWCABLE_BROWSER_TESTS") == "required"
    if required:
        from selenium import webdriver
    else:
        webdriver = pytest.importorskip("selenium.webdriver")
    if not (os.path.exists(CHROMIUM) and os.path.exists(CHROMEDRIVER)):
        if required:
            pytest.fail("chromium and chromedriver are required (apt-get install chromium chromium-driver)")
        pytest.skip("no chromium and chromedriver here (Debian: apt-get install chromium chromium-driver)")
    from selenium.webdriver.chrome.service import Service

    opts = webdriver.ChromeOptions()
    opts.binary_location = CHROMIUM
    profile = tempfile.mkdtemp(prefix="towcable-chromium-")
    # The flags a closed network needs: nothing in the background reaches out.
    for flag in ["--headless=new", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync",
                 "--disable-dev-shm-usage", "--user-data-dir=" + profile]:
        opts.add_argument(flag)
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(options=opts, service=Service(executable_path=CHROMEDRIVER))
    yield driver
    driver.quit()
    shutil.rmtree(profile, ignore_errors=True)


def load(driver, directory, size, page="report.html"):
    w, h = size
    driver.execute_cdp_cmd("Emulation.setDeviceMetricsOverride", {"width": w, "height": h, "deviceScaleFactor": 1, "mobile": False})
    driver.get("about:blank")
    driver.get_log("browser")  # what an earlier page logged
    driver.get("file://" + os.path.join(directory, page))
    from selenium.webdriver.support.ui import WebDriverWait

    WebDriverWait(driver, 10).until(lambda d: d.execute_script("return document.body.dataset.frame !== undefined"))


def test_a_broken_page_is_caught(browser, tmp_path):
    """The checks can fail: a page whose script throws logs a console error, and its plots stay
    blank."""
    (tmp_path / "report.html").write_text("<!DOCTYPE html><body><div id=plan-plot style='height:50px'></div>"
                                          "<script>document.body.dataset.frame = 0; throw new Error('drawn nothing');</script>")
    load(browser, str(tmp_path), SIZES[0])
    assert any("drawn nothing" in e["message"] for e in console_errors(browser))
    from selenium.webdriver.common.by import By

    assert not not_blank(browser.find_element(By.ID, "plan-plot").screenshot_as_png, 0.02)


def console_errors(driver):
    return [e for e in driver.get_log("browser") if e["level"] in ("SEVERE", "ERROR")]


def not_blank(png, least=0.1):
    """The screenshot has drawing on it: many colours, and more than `least` of it is not its
    commonest colour (the background)."""
    import numpy as np
    from PIL import Image

    img = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(np.int32)
    # Every other pixel each way, each colour packed into one integer.
    rgb = img[::2, ::2].reshape(-1, 3)
    pixels = (rgb[:, 0] << 16) | (rgb[:, 1] << 8) | rgb[:, 2]
    colours, counts = np.unique(pixels, return_counts=True)
    drawn = 1.0 - counts.max() / len(pixels)
    return len(colours) > 20 and drawn > least


# Pairs of boxes that intersect: the page's blocks, the controls, and every text of every plot.
OVERLAPS = """
const hits = [];
const box = (e) => e.getBoundingClientRect();
const meets = (a, b) => a.width > 0 && b.width > 0 && a.left < b.right - 0.5 && b.left < a.right - 0.5 && a.top < b.bottom - 0.5 && b.top < a.bottom - 0.5;
const name = (e) => e.id || e.className.baseVal || e.className || e.tagName;
function pairs(list, where) {
  const boxes = Array.from(list, box);
  for (let i = 0; i < list.length; i++)
    for (let j = i + 1; j < list.length; j++)
      if (meets(boxes[i], boxes[j])) hits.push(where + ": " + name(list[i]) + " '" + list[i].textContent.slice(0, 30) + "' x " + name(list[j]) + " '" + list[j].textContent.slice(0, 30) + "'");
}
const visible = (nodes) => Array.from(nodes).filter((e) => !e.closest("[hidden]"));
pairs(visible(document.querySelectorAll("body > *:not(script)")), "page");
for (const sel of ["#head > *", "#controls > *", "#worst > *"]) pairs(visible(document.querySelectorAll(sel)), sel);
pairs(visible(document.querySelectorAll("main > .panel")), "panels");
for (const svg of document.querySelectorAll("svg")) pairs(svg.querySelectorAll("text"), svg.parentNode.id);
for (const p of visible(document.querySelectorAll(".panel")))
  for (const c of p.querySelectorAll("h2, .plot, .legend, .table-wrap"))
    { const a = box(c), b = box(p); if (a.left < b.left - 0.5 || a.right > b.right + 0.5) hits.push(p.id + ": " + name(c) + " sticks out"); }
if (document.documentElement.scrollWidth > window.innerWidth) hits.push("the page is wider than the window: " + document.documentElement.scrollWidth);
return hits;
"""


@pytest.mark.parametrize("kind", ["simulate", "winch", "plan", "ensemble", "fly"])
@pytest.mark.parametrize("size", SIZES, ids=["1280x800", "390x844"])
def test_report_draws_without_errors_or_overlaps(browser, reports, kind, size):
    load(browser, reports[kind], size)
    assert console_errors(browser) == []
    png = browser.get_screenshot_as_png()
    shot = os.path.join(reports[kind], "report-%dx%d.png" % size)
    with open(shot, "wb") as f:
        f.write(png)
    assert not_blank(png), shot
    from selenium.webdriver.common.by import By

    plots = ["plan-plot", "elevation-plot", "depth-plot", "tension-plot"] + (["scope-plot"] if kind == "winch" else [])
    for plot in plots:
        assert not_blank(browser.find_element(By.ID, plot).screenshot_as_png, 0.02), plot
    assert browser.execute_script(OVERLAPS) == []


@pytest.mark.parametrize("kind", ["simulate", "winch", "plan", "ensemble", "fly"])
def test_the_slider_moves_the_cable(browser, reports, kind):
    from selenium.webdriver.common.by import By
    from selenium.webdriver.common.keys import Keys

    load(browser, reports[kind], SIZES[0])
    drawn = lambda: [browser.find_element(By.ID, i).get_attribute("points") for i in ["plan-cable", "elevation-cable"]]
    cursor = lambda: browser.find_element(By.ID, "depth-cursor").get_attribute("x1")
    before, cursor_before = drawn(), cursor()
    assert all(len(p.split()) > 10 for p in before), "no cable drawn"
    slider = browser.find_element(By.ID, "slider")
    slider.send_keys(Keys.END)
    assert browser.execute_script("return document.body.dataset.frame") == slider.get_attribute("max")
    after = drawn()
    assert after[0] != before[0] and after[1] != before[1], "the cable did not move"
    assert cursor() != cursor_before, "the time cursor did not move"
    slider.send_keys(Keys.HOME)
    assert drawn() == before
    # Play runs the frames on; a worst moment's button jumps to it.
    browser.find_element(By.ID, "play").click()
    browser.implicitly_wait(0)
    import time

    time.sleep(0.5)
    assert int(browser.execute_script("return document.body.dataset.frame")) > 0
    worst = browser.find_elements(By.CSS_SELECTOR, "button.worst")
    assert worst, "no worst moment to click"
    worst[0].click()
    data = json.loads(browser.execute_script("return document.getElementById('report-data').textContent"))
    frame = int(browser.execute_script("return document.body.dataset.frame"))
    t = data["frames"]["t"]
    nearest = min(range(len(t)), key=lambda k: abs(t[k] - data["worst"][0]["t"]))
    assert frame == nearest
    assert browser.find_element(By.ID, "play").text == "Play"


def test_the_checks_table_lists_every_check(browser, reports):
    from selenium.webdriver.common.by import By

    load(browser, reports["plan"], SIZES[0])
    with open(os.path.join(reports["plan"], "verification.json")) as f:
        checks = json.load(f)["checks"]
    rows = browser.find_elements(By.CSS_SELECTOR, "#checks tbody tr")
    assert [r.get_attribute("data-check") for r in rows] == [c["name"] for c in checks]
    for r, c in zip(rows, checks):
        assert r.find_elements(By.TAG_NAME, "td")[-1].text == ("passed" if c["passed"] else "missed")


def test_the_ensemble_page_gives_the_pass_fraction(browser, reports):
    from selenium.webdriver.common.by import By

    with open(os.path.join(reports["ensemble"], "ensemble.json")) as f:
        summary = json.load(f)
    load(browser, reports["ensemble"], SIZES[0])
    text = browser.find_element(By.ID, "ensemble-summary").text
    assert text.startswith("%d of %d runs held every band" % (summary["passed"], summary["runs"]))
    lo, hi = summary["pass_fraction_95"]
    assert "95 %% interval %.1f to %.1f %%" % (100 * lo, 100 * hi) in text
    rows = browser.find_elements(By.CSS_SELECTOR, "#worst-runs tbody tr")
    failed = summary["runs"] - summary["passed"]
    assert len(rows) == max(1, min(10, failed))
    if summary["worst_run"] is not None:
        assert rows[0].find_elements(By.TAG_NAME, "td")[0].text == str(summary["worst_run"])


@pytest.mark.parametrize("size", SIZES, ids=["1280x800", "390x844"])
def test_the_survey_page_draws_its_chart_and_links_every_turn(browser, reports, size):
    from selenium.webdriver.common.by import By

    directory = reports["survey"]
    with open(os.path.join(directory, "survey.json")) as f:
        survey = json.load(f)
    load(browser, directory, size)
    assert console_errors(browser) == []
    png = browser.get_screenshot_as_png()
    with open(os.path.join(directory, "report-%dx%d.png" % size), "wb") as f:
        f.write(png)
    assert not_blank(png)
    assert not_blank(browser.find_element(By.CSS_SELECTOR, "#chart-panel svg").screenshot_as_png, 0.02)
    assert browser.execute_script(OVERLAPS) == []
    rows = browser.find_elements(By.CSS_SELECTOR, "#turns tbody tr")
    assert [r.get_attribute("data-turn") for r in rows] == ["%s to %s" % (t["from"], t["to"]) for t in survey["turns"]]
    # Each turn's link opens its own page, which animates its cable.
    links = [a.get_attribute("href") for a in browser.find_elements(By.CSS_SELECTOR, "#turns a")]
    assert len(links) == len(survey["turns"])
    for href in links:
        assert href.startswith("file://") and os.path.isfile(href[len("file://"):]), href
        page = os.path.relpath(href[len("file://"):], directory)
        load(browser, directory, size, page)
        assert console_errors(browser) == []
        assert len(browser.find_element(By.ID, "plan-cable").get_attribute("points").split()) > 10


def test_a_page_without_frames_hides_its_player(browser, reports, tmp_path):
    """A report with no frames (a run that kept none) has no cable to animate: its player and
    cable views are hidden, and the rest draws without an error or an overlap."""
    import re
    from selenium.webdriver.common.by import By

    with open(os.path.join(reports["ensemble"], "report.html")) as f:
        page = f.read()
    pattern = re.compile(r'(<script type="application/json" id="report-data">)(.*?)(</script>)', re.S)
    data = json.loads(pattern.search(page).group(2))
    data["frames"] = {k: [] for k in data["frames"]}
    data["worst"] = []
    page = pattern.sub(lambda m: m.group(1) + json.dumps(data).replace("<", "\\u003c") + m.group(3), page)
    (tmp_path / "report.html").write_text(page)
    load(browser, str(tmp_path), SIZES[1])
    assert console_errors(browser) == []
    assert browser.execute_script("return document.body.dataset.frame") == "none"
    for hidden in ["controls", "plan-panel", "elevation-panel"]:
        assert not browser.find_element(By.ID, hidden).is_displayed(), hidden
    assert not_blank(browser.find_element(By.ID, "depth-plot").screenshot_as_png, 0.02)
    assert browser.execute_script(OVERLAPS) == []
