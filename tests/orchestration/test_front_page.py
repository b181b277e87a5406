"""results/pareto/front.html, the page for choosing a design, in a real headless browser
(Debian's chromium and chromium-driver through selenium; `make setup` installs them).

The front comes from a small Pareto run through the study itself (population 30, 8
generations: ~30 designs, knee points and the pseudo-weight pick; the matplotlib figures are
skipped, test_pareto checks them), and a second page from that front.csv rewritten by the
study's CSV writer with columns other work adds (tau_peak, an estimated error with a NaN).
Every expected number is computed here from the CSV, not read back from the page.
"""

from __future__ import annotations

import json
import math
import re
import shutil
import time
import tomllib
from pathlib import Path
from urllib.parse import urlparse

import numpy as np
import pandas as pd
import pytest

from pipeline import toml_write
from pipeline.config import load_config
from pipeline.files import write_csv_atomic
from pipeline.paths import CONFIGS
from pipeline.report import front_page
from pipeline.studies import pareto, stabilize

CHROMIUM = Path("/usr/bin/chromium")
CHROMEDRIVER = Path("/usr/bin/chromedriver")
NAMES = ["k_b", "k_t", "delta_b", "delta_t"]
OBJ = ["accuracy", "energy", "mass"]
AXES = {  # view -> the columns on its x, y (and z) axes
    "view-3d": ("accuracy", "energy", "mass"),
    "view-accuracy-energy": ("accuracy", "energy"),
    "view-accuracy-mass": ("accuracy", "mass"),
    "view-energy-mass": ("energy", "mass"),
}
VIEWS = list(AXES)
LOAD_LIMIT_S = 15.0  # page load to all four views drawn; measured 1.5-3 s here


# ----------------------------------------------------------------------------- fixtures


def small_pareto_config(path: Path, out: Path) -> Path:
    """configs/pareto.toml with population 30, 8 generations, no refinement, serial, no
    checkpoint."""
    config = tomllib.loads((CONFIGS / "pareto.toml").read_text())
    config.update(output=str(out), progress=False, workers=1)
    config["nsga2"]["pop_size"] = 30
    config["termination"]["n_gen"] = 8
    config["checkpoint"]["every"] = 0
    config["refine"]["rounds"] = 0  # NSGA-II alone: a front of a few dozen designs
    config["criticality"]["enabled"] = False
    return toml_write.write(path, config)


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """A small Pareto run through the study (which writes front.html)."""
    root = tmp_path_factory.mktemp("front_page")
    out = root / "pareto"
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(pareto, "_figures", lambda *a, **k: [], raising=False)  # 6 s of matplotlib
        summary = pareto.run(small_pareto_config(root / "pareto.toml", out))
    front = pd.read_csv(out / "front.csv", comment="#")
    picks = json.loads((out / "picks.json").read_text())
    assert len(front) == summary["front_size"] >= 15
    return {"root": root, "out": out, "front": front, "picks": picks, "page": out / "front.html"}


@pytest.fixture(scope="module")
def extended(run):
    """The run's front.csv with more columns (written by the study's writer), and its page."""
    front = run["front"]
    cols = {c: front[c].to_numpy() for c in front.columns}
    cols["tau_peak"] = np.sqrt(front["energy"].to_numpy()) * 3.0 + 0.01 * np.arange(len(front))
    err = np.linspace(1e-9, 1e-6, len(front))
    err[3] = math.nan
    cols["rel_error"] = err
    path = run["root"] / "extended" / "front.csv"
    header = [
        ln[2:] for ln in (run["out"] / "front.csv").read_text().splitlines() if ln[:2] == "# "
    ]
    write_csv_atomic(path, cols, header)
    shutil.copy(run["out"] / "picks.json", path.parent / "picks.json")
    page = front_page.write_front_page(
        path, path.parent / "picks.json", path.parent / "front.html",
        objectives=OBJ, design_variables=NAMES,
    )  # fmt: skip
    return {"front": pd.read_csv(path, comment="#"), "page": page, "csv": path}


@pytest.fixture(scope="module")
def browser(tmp_path_factory):
    if not (CHROMIUM.exists() and CHROMEDRIVER.exists()):
        pytest.skip(
            f"needs {CHROMIUM} and {CHROMEDRIVER} (Debian packages chromium and "
            "chromium-driver, installed by `make setup`)"
        )
    from selenium import webdriver

    downloads = tmp_path_factory.mktemp("downloads")
    options = webdriver.ChromeOptions()
    options.binary_location = str(CHROMIUM)
    for arg in (
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--enable-unsafe-swiftshader",  # software WebGL for the 3-D view, without a warning
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        f"--user-data-dir={tmp_path_factory.mktemp('chromium-profile')}",
        "--window-size=1600,1000",
    ):
        options.add_argument(arg)
    options.add_experimental_option(
        "prefs",
        {"download.default_directory": str(downloads), "download.prompt_for_download": False},
    )
    options.set_capability("goog:loggingPrefs", {"browser": "ALL", "performance": "ALL"})
    service = webdriver.ChromeService(executable_path=str(CHROMEDRIVER))
    driver = webdriver.Chrome(service=service, options=options)
    driver.execute_cdp_cmd(
        "Browser.setDownloadBehavior", {"behavior": "allow", "downloadPath": str(downloads)}
    )
    driver.set_script_timeout(30)
    try:
        yield {"driver": driver, "downloads": downloads}
    finally:
        driver.quit()


def open_page(driver, page: Path) -> float:
    """Load the page and wait until every view is drawn; returns the wall time [s]."""
    driver.get_log("browser")  # drop what an earlier page left
    driver.get_log("performance")
    t = time.perf_counter()
    driver.get(page.as_uri())
    driver.execute_async_script(
        "const done = arguments[arguments.length - 1];"
        "const wait = () => window.frontPage && window.frontPage.ready ? done() "
        ": setTimeout(wait, 20); wait();"
    )
    return time.perf_counter() - t


def idle(driver) -> None:
    driver.execute_async_script(
        "const done = arguments[arguments.length - 1]; frontPage.idle().then(() => done());"
    )


def severe(driver) -> list[dict]:
    return [e for e in driver.get_log("browser") if e["level"] == "SEVERE"]


def traces(driver, view: str) -> list[dict]:
    return driver.execute_script(
        "return document.getElementById(arguments[0]).data.map(t => ({name: t.name, "
        "x: Array.from(t.x), y: Array.from(t.y), z: t.z ? Array.from(t.z) : null, "
        "customdata: Array.from(t.customdata)}));",
        view,
    )


def shown_count_text(driver) -> str:
    return driver.execute_script("return document.getElementById('count').textContent")


@pytest.fixture(scope="module")
def loaded(run, browser):
    """The run's page open in the browser (tests below share it, in file order)."""
    driver = browser["driver"]
    wall = open_page(driver, run["page"])
    return {**browser, "wall": wall, "logs": severe(driver)}


# ----------------------------------------------------------------------------- the file


def test_the_study_writes_a_self_contained_page(run):
    html = run["page"].read_text()
    assert 4_000_000 < len(html.encode()) < 8_000_000  # plotly.js (~4.8 MB) is inside
    assert "plotly.js v" in html[:20_000]
    # nothing to fetch: no external script, stylesheet, image or frame
    tags = re.findall(r"<(?:script|link|img|iframe)\b[^>]*>", html)
    assert not [t for t in tags if re.search(r"\b(?:src|href)\s*=", t)], tags
    data = json.loads(
        re.search(r'<script type="application/json" id="front-data">(.*?)</script>', html, re.S)
        .group(1)
        .replace("<\\/", "</")
    )
    front = run["front"]
    assert data["n"] == len(front) and [c["name"] for c in data["columns"]] == list(front)
    for name in front.columns:  # the exact doubles of front.csv
        assert data["values"][name] == front[name].tolist(), name
    assert data["filterable"] == [*OBJ, "tau_peak"]  # tau_peak is a column of front.csv
    log = {c["name"]: c["log"] for c in data["columns"]}
    assert log["energy"] and not log["mass"] and not log["delta_b"]
    assert log["accuracy"] == (front["accuracy"].max() / front["accuracy"].min() >= 100)


def test_csv_reader_reads_what_pandas_reads(run):
    comments, names, columns = front_page.read_front_csv(run["out"] / "front.csv")
    front = run["front"]
    assert names == list(front.columns)
    for name in names:
        assert columns[name] == front[name].tolist()
    assert comments[0].startswith("Pareto front of (accuracy, energy, mass)")
    assert any(c.startswith("ZeroDynamics FMU SHA-256 = ") for c in comments)


def test_page_data_takes_any_columns_and_names_what_is_missing(extended, tmp_path):
    csv = extended["csv"]
    data = front_page.page_data(
        csv, None, objectives=OBJ, design_variables=NAMES, filterable=["tau_peak", "nope"]
    )
    assert data["filterable"] == [*OBJ, "tau_peak"]
    assert data["values"]["rel_error"][3] == "NaN" and data["picks"] == []
    roles = {c["name"]: c["role"] for c in data["columns"]}
    assert roles["tau_peak"] == roles["Omega"] == "output" and roles["k_b"] == "design"
    with pytest.raises(front_page.FrontPageError, match=r"no column \['tau_max'\]"):
        front_page.page_data(
            extended["csv"], None, objectives=[*OBJ, "tau_max"], design_variables=NAMES
        )
    with pytest.raises(front_page.FrontPageError, match="cannot colour by 'colour'"):
        front_page.page_data(
            extended["csv"], None, objectives=OBJ, design_variables=NAMES, colour="colour"
        )


def test_the_snippet_names_the_stabilize_config_it_is_for(extended):
    """Another mechanism's front (configs/pendubot_pareto.toml's [front] stabilize_config,
    stabilize_table) points its snippet at that mechanism's stabilize config and table, and
    at the command that runs it; the default stays configs/stabilize.toml's [design_4p]."""
    default = front_page.page_data(extended["csv"], None, objectives=OBJ, design_variables=NAMES)
    assert default["snippet"] == {
        "table": "design_4p",
        "config": "configs/stabilize.toml",
        "command": "make stabilize",
    }
    other = front_page.page_data(
        extended["csv"],
        None,
        objectives=OBJ,
        design_variables=NAMES,
        config_file="configs/pendubot_stabilize.toml",
        config_table="design_J1",
    )
    assert other["snippet"] == {
        "table": "design_J1",
        "config": "configs/pendubot_stabilize.toml",
        "command": "make stabilize CONFIG=configs/pendubot_stabilize.toml",
    }


# ----------------------------------------------------------------------------- the browser


def test_page_loads_without_console_errors_and_without_network(loaded):
    driver = loaded["driver"]
    assert loaded["logs"] == []
    assert loaded["wall"] < LOAD_LIMIT_S
    assert 0 < driver.execute_script("return frontPage.loadMs") < 1000 * LOAD_LIMIT_S
    urls = []
    for entry in driver.get_log("performance"):
        msg = json.loads(entry["message"])["message"]
        if msg["method"] == "Network.requestWillBeSent":
            urls.append(msg["params"]["request"]["url"])
    assert urls, "no request seen at all: the performance log is not working"
    assert {urlparse(u).scheme for u in urls} <= {"file", "data", "blob"}, urls


def test_every_view_plots_every_row_of_front_csv(run, loaded):
    driver, front = loaded["driver"], run["front"]
    n = len(front)
    assert driver.execute_script("return frontPage.views") == VIEWS
    assert shown_count_text(driver) == f"{n} of {n} designs shown"
    for view in VIEWS:
        designs = traces(driver, view)[0]
        assert designs["name"] == "front designs"
        assert designs["customdata"] == list(range(n))
        for coord, name in zip("xyz", AXES[view], strict=False):
            assert designs[coord] == front[name].tolist(), (view, coord)
        if view != "view-3d":  # the SVG markers actually drawn
            drawn = driver.execute_script(
                "return document.getElementById(arguments[0])"
                ".querySelector('.scatterlayer .trace').querySelectorAll('path.point').length",
                view,
            )
            assert drawn == n, view


def test_knees_and_the_pseudo_weight_pick_are_marked_in_every_view(run, loaded):
    driver, picks = loaded["driver"], run["picks"]
    knees = picks["knees"]
    pw = picks["pseudo_weights"]["design"]
    assert knees, "the small run has no knee point: the test needs one"
    for view in VIEWS:
        by_name = {t["name"]: t for t in traces(driver, view)}
        knee = by_name[f"knee points ({len(knees)})" if len(knees) > 1 else "knee points"]
        w = ", ".join(f"{v:.2g}" for v in picks["pseudo_weights"]["requested"])
        pseudo = by_name[f"pseudo-weights ({w})"]
        assert len(knee["x"]) == len(knees) and len(pseudo["x"]) == 1
        for coord, name in zip("xyz", AXES[view], strict=False):
            assert knee[coord] == [k[name] for k in knees], (view, name)
            assert pseudo[coord] == [pw[name]], (view, name)
        # a pick is a front row: its point carries the row number
        rows = run["front"][NAMES].to_numpy().tolist()
        assert pseudo["customdata"] == [rows.index([pw["p"][n] for n in NAMES])]
        assert knee["customdata"] == [rows.index([k["p"][n] for n in NAMES]) for k in knees]
    # the page selects the pseudo-weight pick first
    assert driver.execute_script("return frontPage.selected()") == pseudo["customdata"][0]


def type_into(driver, element_id: str, text: str) -> None:
    from selenium.webdriver.common.by import By

    box = driver.find_element(By.ID, element_id)
    box.clear()
    if text:
        box.send_keys(text)
    else:  # clear() sends no input event
        driver.execute_script("arguments[0].dispatchEvent(new Event('input'))", box)
    idle(driver)


def test_filter_boxes_change_the_count_and_the_points(run, loaded):
    driver, front = loaded["driver"], run["front"]
    n = len(front)
    mass_limit = float(front["mass"].sort_values().iloc[n // 2])  # a value on the front
    type_into(driver, "filter-mass-max", repr(mass_limit))
    expected = int((front["mass"] <= mass_limit).sum())  # inclusive
    assert 0 < expected < n
    assert shown_count_text(driver) == f"{expected} of {n} designs shown"
    for view in VIEWS:
        designs = traces(driver, view)[0]
        assert designs["customdata"] == front.index[front["mass"] <= mass_limit].tolist()
    # a second limit, written the way a person would
    type_into(driver, "filter-energy-min", "2e-4")
    keep = (front["mass"] <= mass_limit) & (front["energy"] >= 2e-4)
    assert shown_count_text(driver) == f"{int(keep.sum())} of {n} designs shown"
    assert traces(driver, "view-energy-mass")[0]["customdata"] == front.index[keep].tolist()
    # text that is not a number is ignored (and marked), not taken as 0
    type_into(driver, "filter-energy-min", "2e-")
    assert shown_count_text(driver) == f"{expected} of {n} designs shown"
    from selenium.webdriver.common.by import By

    driver.find_element(By.ID, "reset-filters").click()
    idle(driver)
    assert shown_count_text(driver) == f"{n} of {n} designs shown"
    assert severe(driver) == []


ISOLATED_POINT = """
const gd = document.getElementById(arguments[0]);
const mine = Array.from(gd.querySelector('.scatterlayer .trace').querySelectorAll('path.point'));
const all = Array.from(gd.querySelectorAll('.scatterlayer path.point'));
const centre = (p) => {
  const r = p.getBoundingClientRect();
  return [r.x + r.width / 2, r.y + r.height / 2];
};
let best = null, gap = -1;
for (const p of mine) {
  const [x, y] = centre(p);
  let d = Infinity;
  for (const q of all) {
    if (q === p) continue;
    const [u, v] = centre(q);
    d = Math.min(d, Math.hypot(x - u, y - v));
  }
  if (d > gap) { gap = d; best = p; }
}
return [best, gd.data[0].customdata[best.__data__.i], gap];
"""


def test_hover_and_click_select_a_design_whose_snippet_is_its_row(run, loaded):
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.by import By

    driver, front = loaded["driver"], run["front"]
    point, row, gap = driver.execute_script(ISOLATED_POINT, "view-accuracy-mass")
    assert gap > 20  # plotly's hover distance: the click cannot land on a neighbour
    ActionChains(driver).move_to_element(point).pause(0.3).perform()
    lines = driver.execute_script(
        "const h = document.querySelector('#view-accuracy-mass .hoverlayer .hovertext');"
        "return Array.from(h.querySelectorAll('tspan.line')).map(t => t.textContent);"
    )
    assert lines[0] == f"front.csv row {row}"
    assert [ln.split(" = ")[0] for ln in lines[1:]] == list(front.columns)  # all, in order
    for ln in lines[1:]:  # six digits
        name, value = ln.split(" = ")
        assert float(value.split()[0]) == pytest.approx(front.loc[row, name], rel=1e-5)
    ActionChains(driver).click().perform()
    idle(driver)
    assert driver.execute_script("return frontPage.selected()") == row
    title = driver.find_element(By.ID, "selected-title").text
    assert title.startswith(f"front.csv row {row}")
    snippet = driver.execute_script("return frontPage.snippet()")
    assert driver.find_element(By.ID, "snippet").text.strip() == snippet.strip()
    table = tomllib.loads(snippet)["design_4p"]
    assert set(table) == {"label", *NAMES}
    for name in NAMES:
        assert table[name] == front.loc[row, name], name  # the same double: full precision
    assert table["label"].startswith(f"Pareto front row {row}")
    for name in OBJ:  # the objectives in a comment, also to full precision
        value = re.search(rf"^#\s+{name} = (\S+)", snippet, re.M).group(1)
        assert float(value) == front.loc[row, name], name
    # the selected design is ringed in every view
    for view in VIEWS:
        assert traces(driver, view)[-1]["customdata"] == [row]
    assert severe(driver) == []


def test_download_button_saves_a_snippet_that_make_stabilize_accepts(run, loaded, tmp_path):
    from selenium.webdriver.common.by import By

    driver, downloads = loaded["driver"], loaded["downloads"]
    row = driver.execute_script("return frontPage.selected()")
    name = driver.execute_script("return frontPage.snippetFilename()")
    assert name == f"design_4p_row{row}.toml"
    driver.find_element(By.ID, "download").click()
    target = downloads / name
    for _ in range(100):
        if target.exists() and not list(downloads.glob("*.crdownload")):
            break
        time.sleep(0.05)
    text = target.read_text()
    assert text == driver.execute_script("return frontPage.snippet()")
    # put it in place of [design_4p] of configs/stabilize.toml and load that config
    original = (CONFIGS / "stabilize.toml").read_text()
    config = re.sub(r"^\[design_4p\]\n(?:(?!\[).*\n)*", text, original, flags=re.M)
    path = tmp_path / "stabilize.toml"
    path.write_text(config)
    loaded_config = load_config(path, stabilize.SCHEMA, stabilize._check)
    design = loaded_config["design_4p"]
    for n in NAMES:
        assert design[n] == run["front"].loc[row, n], n
    # every row's snippet, not only this one's, holds its exact doubles
    snippets = driver.execute_script("return frontPage.shownRows().map(i => frontPage.snippet(i))")
    assert len(snippets) == len(run["front"])
    for i, text in enumerate(snippets):
        table = tomllib.loads(text)["design_4p"]
        assert [table[n] for n in NAMES] == run["front"].loc[i, NAMES].tolist(), i
    assert (
        loaded_config["design_2p"]
        == load_config(CONFIGS / "stabilize.toml", stabilize.SCHEMA, stabilize._check)["design_2p"]
    )


def test_colour_by_any_column(run, loaded):
    driver, front = loaded["driver"], run["front"]
    options = driver.execute_script(
        "return Array.from(document.getElementById('colour').options).map(o => o.value)"
    )
    assert options[:3] == OBJ and set(options) == set(front.columns)
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support.ui import Select

    Select(driver.find_element(By.ID, "colour")).select_by_value("energy")
    idle(driver)
    marker = driver.execute_script(
        "const t = document.getElementById('view-3d').data[0];"
        "return [Array.from(t.marker.color), t.marker.colorbar.title.text];"
    )
    np.testing.assert_allclose(marker[0], np.log10(front["energy"]), rtol=1e-12)  # log scale
    assert marker[1] == "energy [N² m² s]"
    assert severe(driver) == []


def test_extra_columns_are_shown_and_tau_peak_is_filterable(extended, browser):
    driver, front = browser["driver"], extended["front"]
    open_page(driver, extended["page"])
    assert severe(driver) == []
    n = len(front)
    limit = float(front["tau_peak"].median())
    type_into(driver, "filter-tau_peak-max", repr(limit))
    assert (
        shown_count_text(driver)
        == f"{int((front['tau_peak'] <= limit).sum())} of {n} designs shown"
    )
    hover = driver.execute_script("return document.getElementById('view-3d').data[0].text[3]")
    assert "tau_peak = " in hover and "rel_error = NaN" in hover
    assert severe(driver) == []
