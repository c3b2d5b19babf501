#!/usr/bin/env python3
"""saa's pages in a real browser: Debian's chromium, driven headless by chromedriver (Debian's
chromium-driver) through Selenium (python3-selenium).

Writes a replay page (the paper scenario with guidance), a campaign report page, an estimate
report page, a falsification page and a sweep page with the saa under test, opens each, and checks numbers, not pictures:
no script errors, the plot elements with the series the data says (one path per object, a
mode band per mode interval of the replay's events, one CDF per avoider), the data behind each
plot against the JSON it came from, and a screenshot that is not blank.

Usage: browser_test.py SAA WORKDIR
"""

import base64
import io
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import xml.etree.ElementTree as ET

from PIL import Image, ImageChops
from selenium import webdriver
from selenium.webdriver.chrome.service import Service
from selenium.webdriver.support.ui import WebDriverWait

failures = []


def check(ok, what):
    print(("ok   " if ok else "FAIL ") + what)
    if not ok:
        failures.append(what)


def run(args):
    r = subprocess.run(args, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    if r.returncode != 0:
        sys.exit("command failed (exit %d): %s\n%s" % (r.returncode, " ".join(args), r.stdout))
    return r.stdout


def browser(profile):
    options = webdriver.ChromeOptions()
    options.binary_location = os.environ.get("SAA_CHROMIUM", "/usr/bin/chromium")
    for flag in ["--headless", "--disable-gpu", "--disable-quic", "--no-first-run", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--window-size=1280,2400", "--user-data-dir=" + profile]:
        options.add_argument(flag)
    if os.geteuid() == 0:
        options.add_argument("--no-sandbox")
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    return webdriver.Chrome(service=Service(os.environ.get("SAA_CHROMEDRIVER", "/usr/bin/chromedriver")), options=options)


def load(driver, path, name):
    """Opens a page, waits until every figure drew; checks no script error happened."""
    driver.get("file://" + os.path.abspath(path))
    WebDriverWait(driver, 120).until(lambda d: d.execute_script("return document.body.getAttribute('data-saa-ready')"))
    ready = driver.execute_script("return document.body.getAttribute('data-saa-ready')")
    errors = driver.execute_script("return window.saa.errors")
    severe = [e["message"] for e in driver.get_log("browser") if e["level"] == "SEVERE"]
    check(ready == "ok" and not errors, "%s: every figure drew (errors: %s)" % (name, errors))
    check(not severe, "%s: no script error in the console (%s)" % (name, severe[:3]))
    png = Image.open(io.BytesIO(driver.get_screenshot_as_png())).convert("RGB")
    colours = png.getcolors(maxcolors=1 << 20)
    check(colours is None or len(colours) > 50, "%s: the screenshot is not blank (%s colours)" % (name, "many" if colours is None else len(colours)))


def fits(driver, name, width, whole=()):
    """At a window `width` px wide: the page never scrolls sideways, and every table fits the
    page or scrolls inside a box that does; the tables of the classes in `whole` fit whole."""
    driver.set_window_size(width, 1000)
    driver.refresh()
    WebDriverWait(driver, 120).until(lambda d: d.execute_script("return document.body.getAttribute('data-saa-ready')"))
    r = driver.execute_script("""
        const de = document.documentElement, right = document.body.getBoundingClientRect().right;
        const tables = Array.from(document.querySelectorAll('table')).map(t => {
          let box = t.parentElement;
          while (box !== document.body && !['auto', 'scroll'].includes(getComputedStyle(box).overflowX)) box = box.parentElement;
          return {cls: t.className, right: t.getBoundingClientRect().right, box: box.getBoundingClientRect().right,
                  scrolls: box !== document.body};
        });
        return {scroll: de.scrollWidth, client: de.clientWidth, right: right, tables: tables};""")
    check(r["scroll"] <= r["client"], "%s at %d px: the page does not scroll sideways (%d > %d px)" % (name, width, r["scroll"], r["client"]))
    bad = [t["cls"] for t in r["tables"] if t["right"] > r["right"] + 0.5 and not (t["scrolls"] and t["box"] <= r["right"] + 0.5)]
    check(not bad, "%s at %d px: every table fits the page or scrolls within it (not: %s)" % (name, width, bad))
    cut = [t["cls"] for t in r["tables"] if t["cls"] in whole and t["right"] > r["right"] + 0.5]
    check(not cut, "%s at %d px: the %s tables fit whole (not: %s)" % (name, width, "/".join(whole), cut))


def signal_export(saa, work, sig):
    """Signals a figure export while Chromium draws: saa exits 128 + sig, and neither the
    browser nor its profile is left behind."""
    tmp = os.path.join(work, "tmp-%d" % sig)
    out = os.path.join(work, "figures-%d" % sig)
    os.makedirs(tmp), os.makedirs(out)
    env = dict(os.environ, TMPDIR=tmp)
    p = subprocess.Popen([saa, "replay", "--avoider", "guidance", "--figures", out], env=env,
                         stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    profile = None
    for _ in range(3000):  # until Chromium has made its profile
        dirs = [d for d in os.listdir(tmp) if d.startswith("saa-figures.")]
        if dirs and os.path.isdir(os.path.join(tmp, dirs[0], "profile")):
            profile = os.path.join(tmp, dirs[0])
            break
        time.sleep(0.01)
    check(profile is not None, "export signal %d: Chromium started" % sig)
    time.sleep(0.3)
    p.send_signal(sig)
    output = p.communicate(timeout=60)[0]
    said = [l for l in output.splitlines() if l.startswith("saa:")]
    check(p.returncode == 128 + sig, "export signal %d: saa exits %d (%d: %s)" % (sig, 128 + sig, p.returncode, said[:2]))
    check(os.listdir(tmp) == [], "export signal %d: no temporary profile is left (%s)" % (sig, os.listdir(tmp)))
    check(os.listdir(out) == [], "export signal %d: no figure is half written (%s)" % (sig, os.listdir(out)))
    alive = []
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            with open("/proc/%s/cmdline" % pid, "rb") as f:
                if tmp.encode() in f.read():
                    alive.append(pid)
        except OSError:
            pass
    check(not alive, "export signal %d: no browser process is left (%s)" % (sig, alive))


def interpolate(points, x):
    """The plotted line's value at x (straight between points, flat beyond them)."""
    if x <= points[0]["x"]:
        return points[0]["f"]
    for a, b in zip(points, points[1:]):
        if x <= b["x"]:
            return a["f"] + (b["f"] - a["f"]) * (x - a["x"]) / (b["x"] - a["x"])
    return points[-1]["f"]


def count(driver, selector):
    return driver.execute_script("return document.querySelectorAll(arguments[0]).length", selector)


def data(driver, view, name):
    return driver.execute_script("return window.saa.views[arguments[0]].data(arguments[1])", view, name)


def main():
    saa, work = sys.argv[1], sys.argv[2]
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    profile = tempfile.mkdtemp(prefix="saa-chromium-", dir=work)
    replay_html, replay_json = os.path.join(work, "paper.html"), os.path.join(work, "paper.json")
    run([saa, "replay", "--avoider", "guidance", "--html", replay_html, "--json", replay_json])
    report, records, report_html = (os.path.join(work, n) for n in ("report.json", "records.jsonl", "report.html"))
    run([saa, "campaign", "--encounters", "64", "--threads", "2", "--out", report, "--records", records])
    run([saa, "report", report, "--records", records, "--html", report_html, "--replays", "1"])
    estimate, estimate_html = os.path.join(work, "estimate.json"), os.path.join(work, "estimate.html")
    run([saa, "estimate", "--avoider", "none", "--method", "mc", "--max-runs", "64", "--relative-error", "0.5",
         "--threads", "2", "--keep", "2", "--out", estimate])
    run([saa, "report", estimate, "--html", estimate_html, "--replays", "1"])
    search, search_html = os.path.join(work, "falsify.json"), os.path.join(work, "falsify.html")
    run([saa, "falsify", "--avoider", "guidance", "--budget", "90", "--starts", "3", "--keep", "3", "--threads", "2",
         "--out", search, "--html", search_html, "--replays", "1"])

    sweep_file, sweep_report, sweep_html = (os.path.join(work, n) for n in ("sweep.json", "sweep_report.json", "sweep.html"))
    with open(sweep_file, "w") as f:
        json.dump({"sweep": {"avoiders": ["guidance", "vo"], "encounters": 24, "axes": [
            {"name": "tau", "pointer": "/zones/ttc_threshold_s", "values": [2, 4, 6]},
            {"name": "range", "pointer": "/perception/lidar/range_max_m", "values": [12, 30]}]}}, f)
    run([saa, "sweep", sweep_file, "--threads", "2", "--out", sweep_report])
    run([saa, "report", sweep_report, "--html", sweep_html])

    # Static figures: the same plots as PNG and SVG, from the command line.
    figures = os.path.join(work, "figures")
    os.makedirs(figures)
    run([saa, "replay", "--avoider", "guidance", "--figures", figures, "--scale", "2"])
    for fig in ("replay_flight", "replay_timeseries"):
        svg = ET.parse(os.path.join(figures, fig + ".svg")).getroot()
        paths = sum(1 for e in svg.iter() if e.tag.endswith("path"))
        check(svg.tag.endswith("svg") and paths > 10, "figures: %s.svg is an SVG drawing (%d paths)" % (fig, paths))
        png = Image.open(os.path.join(figures, fig + ".png")).convert("RGB")
        check(png.width == round(2 * float(svg.get("width"))) and png.height == round(2 * float(svg.get("height"))),
              "figures: %s.png is the SVG at scale 2 (%dx%d)" % (fig, png.width, png.height))
        colours = png.getcolors(maxcolors=1 << 20)
        check(colours is None or len(colours) > 50, "figures: %s.png is not blank" % fig)
    # A static SVG leaves out the hover read-outs (a rule per sample), which draw nothing.
    size = os.path.getsize(os.path.join(figures, "replay_timeseries.svg"))
    check(size < 1 << 20, "figures: the time series SVG is under 1 MiB (%d bytes)" % size)
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal_export(saa, work, sig)

    driver = browser(profile)
    try:
        # The replay page: Fig. 6 and Fig. 7 of the paper scenario.
        summary = json.load(open(replay_json))
        load(driver, replay_html, "replay page")
        objects = len(summary["objects"])
        check(count(driver, "#replay_flight g.object_paths_marks path") == objects,
              "replay: one truth path per object (%d)" % objects)
        check(count(driver, "#replay_timeseries g.rd_lines_marks path") == objects, "replay: one R_d line per object")
        mode_events = [e for e in summary["events"] if e["type"] == "mode"]
        bands = data(driver, "replay_timeseries", "replay_modes")
        check(count(driver, "#replay_timeseries g.mode_bands_marks path") == len(mode_events) + 1 == len(bands),
              "replay: a mode band per mode interval of the events (%d)" % (len(mode_events) + 1))
        check([b["t0"] for b in bands[1:]] == [e["t_s"] for e in mode_events] and
              [b["mode"] for b in bands[1:]] == [e["mode"] for e in mode_events],
              "replay: the bands start at the mode events, in the modes entered")
        rows = data(driver, "replay_timeseries", "replay_objects")
        for i, o in enumerate(summary["objects"]):
            name = "object %d" % (i + 1)
            plotted = min(r["rd"] for r in rows if r["object"].startswith(name))
            check(plotted == o["min_rd_m"], "replay: the plotted minimum of %s's R_d is the reported min R_d (%r, %r)"
                  % (name, plotted, o["min_rd_m"]))
        threats = data(driver, "replay_timeseries", "replay_threats")
        first = min(t["t0"] for t in threats if t["object"].startswith("object 1"))
        check(first == summary["objects"][0]["first_threat_s"],
              "replay: object 1's first threat window opens at the replay's first threat (%r s)" % first)
        options = driver.execute_script(
            "return Array.from(document.querySelectorAll('#replay_flight select option')).map(o => o.textContent)")
        check(any(o.endswith("first threat, object 1") and o.startswith("%g s" % first) for o in options),
              "replay: the top-down view offers object 1's first threat as an instant (%s)" % options[:3])
        check(count(driver, "#replay_flight g.zones_marks path") == 4 + objects,
              "replay: at the instant, the four zone circles and each object's footprint")
        check(count(driver, "#replay_flight g.sectors_marks path") == 2,
              "replay: at the instant, the LIDAR's field of view and its blind sector")
        # A zone circle is drawn to scale: γ1's symbol is 2 γ1 wide in the x axis's pixels.
        width = driver.execute_script("""
            const v = window.saa.views.replay_flight, g = v.data('replay_circles').find(c => c.ring.startsWith('γ1'));
            const sx = v.scale('x');
            return Math.abs(sx(g.y + g.r) - sx(g.y - g.r));""")
        boxes = driver.execute_script("""
            return Array.from(document.querySelectorAll('#replay_flight g.zones_marks path'))
              .map(p => p.getBBox().width).sort((a, b) => b - a);""")
        check(abs(boxes[0] - width) < 1.5, "replay: γ1's circle is %.1f px wide, 2 γ1 on the axis is %.1f px" % (boxes[0], width))
        table = driver.execute_script(
            "return Array.from(document.querySelectorAll('table.events tr')).slice(1).map(r => r.cells[1].textContent)")
        check(table == [e["type"] for e in summary["events"]], "replay: the event table lists the replay's events")
        # The exported figures are the page's, drawn identically without the hover read-outs'
        # thousands of invisible marks: the page's own view at the same scale gives the same pixels.
        for fig in ("replay_flight", "replay_timeseries"):
            url = driver.execute_script("return window.saa.views[arguments[0]].toImageURL('png', 2)", fig)
            page_png = Image.open(io.BytesIO(base64.b64decode(url.split(",", 1)[1]))).convert("RGB")
            static = Image.open(os.path.join(figures, fig + ".png")).convert("RGB")
            same = page_png.size == static.size and ImageChops.difference(page_png, static).getbbox() is None
            check(same, "figures: %s.png is drawn as the page draws it (%dx%d, %dx%d)"
                  % (fig, page_png.width, page_png.height, static.width, static.height))
        for width in (1240, 800):
            fits(driver, "replay page", width)

        # The campaign report page.
        r = json.load(open(report))
        load(driver, report_html, "report page")
        avoiders = list(r["avoiders"])
        check(count(driver, "#min_rd_cdf g.min_rd_cdf_marks path") == len(avoiders), "report: one min R_d CDF per avoider")
        check(count(driver, "#collision_rate g.collision_rates_marks path") == len(avoiders), "report: a rate per avoider")
        cdf = data(driver, "min_rd_cdf", "report_min_rd_cdf")
        for name, a in r["avoiders"].items():
            points = [p for p in cdf if p["avoider"] == name]
            expected = a["collisions"] / a["runs"]
            check(a["errors"] > 0 or abs(interpolate(points, 0.0) - expected) < 1e-12,
                  "report: %s's plotted CDF of min R_d at 0 is its collision rate %g" % (name, expected))
            check(points[-1]["f"] == 1.0, "report: %s's CDF ends at 1" % name)
        rates = {p["avoider"]: p for p in data(driver, "collision_rate", "report_rates")}
        check(all(rates[n]["value"] == a["collision_rate"] and [rates[n]["lo"], rates[n]["hi"]] == a["collision_rate_ci95"]
                  for n, a in r["avoiders"].items()), "report: the plotted rates and intervals are the report's")
        embedded = count(driver, "div.plot[id^='worst_'][id$='_flight']")
        expected_embedded = sum(1 for a in r["avoiders"].values() if a["runs"] > 0)
        check(embedded == expected_embedded, "report: the worst encounter of each avoider is drawn (%d)" % embedded)
        fits(driver, "report page", 1240, whole=("summary", "worst"))
        fits(driver, "report page", 800)

        # The estimate report page.
        load(driver, estimate_html, "estimate page")
        e = json.load(open(estimate))
        check(count(driver, "#estimate_interval g.estimate_point_marks path") == (1 if e["ci95"] else 0),
              "estimate: the estimate's point is drawn")
        check(data(driver, "estimate_interval", "estimate_interval")[0]["value"] == e["p"], "estimate: the plotted p is the report's")

        # The falsification report page.
        load(driver, search_html, "falsification page")
        f = json.load(open(search))
        check(count(driver, "#falsify_search g.search_curve_marks path") == 1, "falsify: the search's convergence curve is drawn")
        check(count(driver, "#falsify_instances g.instance_curves_marks path") == f["starts"],
              "falsify: one convergence curve per instance (%d)" % f["starts"])
        plotted = data(driver, "falsify_search", "falsify_search")
        check([p["best"] for p in plotted] == f["curve"]["best_objective"], "falsify: the plotted curve is the report's")
        check(count(driver, "div.plot[id^='worst_1_'][id$='_flight']") == 1, "falsify: the worst encounter is flown again and drawn")
        rows = driver.execute_script("return document.querySelectorAll('table.worst tr').length")
        check(rows == 1 + len(f["worst"]), "falsify: a row per kept encounter (%d)" % (rows - 1))
        fits(driver, "falsification page", 1240, whole=("summary", "worst"))

        # The sweep report page: every plot drawn with a mark per point the data says.
        load(driver, sweep_html, "sweep page")
        sw = json.load(open(sweep_report))
        avoiders = sw["sweep"]["avoiders"]
        points = sw["points"]
        soc = [(p["index"], a) for p in points for a in avoiders if a != "none"
               and p["metrics"][a]["risk_ratio"] is not None and p["metrics"][a]["unnecessary_intervention_rate"] is not None]
        check(count(driver, "#sweep_soc g.soc_points_marks path") == len(soc) == len(points) * (len(avoiders) - 1),
              "sweep: a SOC point per point and avoider but none (%d)" % len(soc))
        plotted = data(driver, "sweep_soc", "sweep_soc")
        check(all(r["x"] == points[r["point"]]["metrics"][r["avoider"]]["unnecessary_intervention_rate"] and
                  r["y"] == points[r["point"]]["metrics"][r["avoider"]]["risk_ratio"] for r in plotted),
              "sweep: the SOC points are the report's unnecessary-intervention rates and risk ratios")
        check(count(driver, "#sweep_soc g.soc_lines_marks path") == 2 * (len(avoiders) - 1),
              "sweep: a SOC curve per avoider and value of the other axis")
        check(count(driver, "#sweep_soc g.soc_labels_marks text") == len(soc), "sweep: every SOC point labelled")
        for a in range(2):
            check(count(driver, "#sweep_axis_%d g.axis%d_points_marks path" % (a, a)) == len(points) * len(avoiders),
                  "sweep: the collision rate against axis %d, a point per point and avoider" % a)
        check(count(driver, "#sweep_heat g.heat_cells_marks path") == len(points) * len(avoiders),
              "sweep: a heat-map cell per point and avoider")
        pareto = data(driver, "sweep_pareto", "sweep_pareto")
        front = {a: sorted(f) for a, f in sw["pareto"]["front"].items()}
        check({a: sorted(r["point"] for r in pareto if r["front"] and r["avoider"] == a) for a in front} == front,
              "sweep: the Pareto front drawn is the report's")
        check(count(driver, "#sweep_pareto g.pareto_points_marks path") == len(pareto) > 0, "sweep: every point on the Pareto plot")
        rows = driver.execute_script("return document.querySelectorAll('table.points tr').length")
        check(rows == 1 + len(points) * len(avoiders), "sweep: a table row per point and avoider (%d)" % (rows - 1))
        fits(driver, "sweep page", 1240)
    finally:
        driver.quit()
    if failures:
        sys.exit("%d check(s) failed" % len(failures))
    print("all checks passed")


if __name__ == "__main__":
    main()
