#!/usr/bin/env python3
"""Measures how fast the shoal console's page updates, and how responsive it stays, in headless
Chromium (Debian's chromium and chromium-driver, through Selenium, as console_browser.py). A
measurement, not a test: it prints numbers and asserts nothing about them.

    console_rate.py URL VEHICLES SECONDS [CLICKS]

URL: the console's URL with its token (`shoal shore --console ...` or `shoal replay FILE.mcap
--console ...` print it); VEHICLES: how many rows to wait for before measuring; SECONDS: how
long to measure, after a warm-up (3 s, or RATE_WARMUP_S: the live page keeps the last
6000 points of each vehicle's series, about 11 minutes at the shore's rate, so a long warm-up
measures a page that has been open long); CLICKS: clicks on vehicle rows spread over the window
(default 20). For example, a 32-vehicle recording at 1x (docs/console.md, "Rate with 32
vehicles"):

    shoal run /tmp/fleet32.toml --transport zenoh --out /tmp/run32   # writes shore.mcap
    shoal replay /tmp/run32/shore.mcap --console 127.0.0.1:8090 --speed 1 \
        --console-token-file TOKEN_FILE &
    target/python-venv/bin/python tests/python/console_rate.py \
        "http://127.0.0.1:8090/?token=$(cat TOKEN_FILE)" 32 30

The page is not changed: a script injected before the page's own (CDP
Page.addScriptToEvaluateOnNewDocument) wraps the WebSocket's onmessage handler, so each message's
handling (JSON.parse and the page's apply: table, trails, series, header) is timed with
performance.now(); after load, the page's global draw() (the canvases, run from
requestAnimationFrame after each frame) is wrapped the same way. In the window it counts:

- view frames received and handled per second, and the time to handle one (p50, p99, max);
- fleet-time changes on the page (a MutationObserver on #fleet-time): updates the operator sees;
- draw() calls per second and their time (p50, p99, max), and animation frames per second;
- the share of the window the renderer's main thread was busy, in all tasks, script, layout
  and style (CDP Performance.getMetrics: TaskDuration, ScriptDuration, ... before and after);
- long tasks (PerformanceObserver "longtask": main-thread tasks over 50 ms), count and longest,
  and long animation frames ("long-animation-frame": frames over 50 ms, with their script,
  style-and-layout and render parts);
- clicks: a real click (WebDriver, through Chromium's input pipeline) on a vehicle's name cell;
  input delay = when the page's click listener ran minus the event's timeStamp (when the
  browser got it), and click-to-next-frame = until the next requestAnimationFrame callback
  (when a reaction could be painted).

With RATE_PAGE_JS=FILE, the page runs FILE instead of its own console.js (the served one is
blocked through CDP, FILE run as an inline script when the DOM is parsed): to
compare two versions of the page's script on one binary, e.g. `git show
HEAD~1:crates/shoal-console/assets/console.js > /tmp/old.js`. With RATE_RAW=FILE, every timing the page collected is also written to FILE (JSON).

Prints one JSON object on stdout; exits 0, or explains on stderr and exits 1. Every wait is
bounded.
"""

import json
import os
import sys
import time

from selenium import webdriver
from selenium.webdriver.chrome.service import Service
from selenium.webdriver.common.action_chains import ActionChains
from selenium.webdriver.common.by import By
from selenium.webdriver.support.ui import WebDriverWait

WAIT_S = 90
WARMUP_S = float(os.environ.get("RATE_WARMUP_S", "3"))

# Runs before the page's script: wraps every WebSocket's onmessage handler with a timer.
INJECT = r"""
(() => {
  const R = window.__rate = {
    on: false, msgs: [], infos: [], draws: [], rafs: 0, fleetTimeChanges: 0,
    longtasks: [], loafs: [], clicks: [],
  };
  const desc = Object.getOwnPropertyDescriptor(WebSocket.prototype, "onmessage");
  Object.defineProperty(WebSocket.prototype, "onmessage", {
    configurable: true,
    get() { return desc.get.call(this); },
    set(f) {
      desc.set.call(this, (e) => {
        const t0 = performance.now();
        f(e);
        const t1 = performance.now();
        const d = e.data;
        const kind = d.startsWith('{"type":"view"') ? "view" : d.startsWith('{"type":"info"') ? "info" : "other";
        if (kind === "info") R.infos.push([t1 - t0, d.length]);
        else if (R.on) R.msgs.push([kind, t0, t1 - t0, d.length]);
      });
    },
  });
  try {
    new PerformanceObserver((l) => {
      if (R.on) for (const e of l.getEntries()) R.longtasks.push([e.duration, e.name, e.startTime, (e.attribution[0] || {}).containerType]);
    }).observe({ type: "longtask" });
  } catch (_) { R.noLongtask = true; }
  // Long animation frames (over 50 ms, Chromium 123+): where the time went.
  try {
    new PerformanceObserver((l) => {
      if (!R.on) return;
      for (const e of l.getEntries()) {
        const end = e.startTime + e.duration;
        R.loafs.push({
          duration: e.duration,
          blocking: e.blockingDuration,
          render: e.renderStart ? end - e.renderStart : 0,
          styleLayout: e.styleAndLayoutStart ? end - e.styleAndLayoutStart : 0,
          scripts: e.scripts.map((s) => [s.invoker || s.invokerType, s.duration, s.forcedStyleAndLayoutDuration]),
        });
      }
    }).observe({ type: "long-animation-frame" });
  } catch (_) { R.noLoaf = true; }
  const raf = () => { if (R.on) R.rafs += 1; requestAnimationFrame(raf); };
  requestAnimationFrame(raf);
  document.addEventListener("click", (e) => {
    const start = performance.now();
    requestAnimationFrame(() => {
      if (R.on) R.clicks.push([start - e.timeStamp, performance.now() - e.timeStamp]);
    });
  }, true);
})();
"""

# After load: wraps the page's global draw() (a classic script's function declaration is a
# property of window, and requestAnimationFrame(draw) looks it up at each call) and watches the
# fleet time.
AFTER_LOAD = r"""
const R = window.__rate;
const inner = window.draw;
window.draw = function () {
  const t0 = performance.now();
  inner();
  if (R.on) R.draws.push([t0, performance.now() - t0]);
};
new MutationObserver(() => { if (R.on) R.fleetTimeChanges += 1; })
  .observe(document.getElementById("fleet-time"), { childList: true, characterData: true, subtree: true });
"""


def fail(why):
    print(f"console_rate: {why}", file=sys.stderr, flush=True)
    sys.exit(1)


def browser():
    options = webdriver.ChromeOptions()
    options.binary_location = "/usr/bin/chromium"
    for arg in ["--headless=new", "--no-sandbox", "--disable-dev-shm-usage", "--disable-gpu",
                "--window-size=1500,1250", "--hide-scrollbars"]:
        options.add_argument(arg)
    return webdriver.Chrome(service=Service(executable_path="/usr/bin/chromedriver"), options=options)


def quantiles(xs):
    if not xs:
        return None
    s = sorted(xs)
    q = lambda p: s[min(len(s) - 1, int(p * len(s)))]
    return {"n": len(s), "p50_ms": round(q(0.5), 3), "p99_ms": round(q(0.99), 3),
            "max_ms": round(s[-1], 3), "mean_ms": round(sum(s) / len(s), 3)}


def substitute_page_js(d, path):
    """Runs the page script in `path` instead of the served console.js: the served one is
    blocked and `path` runs as an inline classic script appended to the body once the DOM is
    parsed, as the page's own script at the end of the body would."""
    with open(path) as f:
        code = f.read()
    d.execute_cdp_cmd("Page.setBypassCSP", {"enabled": True})  # for the inline script
    d.execute_cdp_cmd("Network.enable", {})
    d.execute_cdp_cmd("Network.setBlockedURLs", {"urls": ["*/console.js*"]})
    d.execute_cdp_cmd("Page.addScriptToEvaluateOnNewDocument", {
        "source": "document.addEventListener('DOMContentLoaded', () => {"
                  " const el = document.createElement('script'); el.textContent = %s;"
                  " document.body.appendChild(el); });" % json.dumps(code)})


def metrics(d):
    """The renderer's cumulative main-thread times, s (CDP Performance.getMetrics)."""
    got = d.execute_cdp_cmd("Performance.getMetrics", {})["metrics"]
    return {m["name"]: m["value"] for m in got}


def loaf_summary(loafs, missing):
    by_invoker = {}
    for f in loafs:
        for inv, dur, forced in f["scripts"]:
            by_invoker[inv] = by_invoker.get(inv, 0) + dur
    return {"observed": not missing, "n": len(loafs),
            "duration": quantiles([f["duration"] for f in loafs]),
            "total_ms": round(sum(f["duration"] for f in loafs), 1),
            "render_ms": round(sum(f["render"] for f in loafs), 1),
            "style_layout_ms": round(sum(f["styleLayout"] for f in loafs), 1),
            "script_ms_by_invoker": {k: round(v, 1) for k, v in
                                     sorted(by_invoker.items(), key=lambda kv: -kv[1])[:6]}}


def main():
    if len(sys.argv) < 4:
        fail(__doc__)
    url, vehicles, seconds = sys.argv[1], int(sys.argv[2]), float(sys.argv[3])
    n_clicks = int(sys.argv[4]) if len(sys.argv) > 4 else 20
    d = browser()
    try:
        d.execute_cdp_cmd("Page.addScriptToEvaluateOnNewDocument", {"source": INJECT})
        if os.environ.get("RATE_PAGE_JS"):
            substitute_page_js(d, os.environ["RATE_PAGE_JS"])
        d.execute_cdp_cmd("Performance.enable", {})
        d.get(url)
        try:
            WebDriverWait(d, WAIT_S, poll_frequency=0.2).until(
                lambda d: len(d.find_elements(By.CSS_SELECTOR, "tr[data-vehicle]")) >= vehicles)
        except Exception as e:
            fail(f"waiting for {vehicles} rows: {type(e).__name__}; "
                 f"{len(d.find_elements(By.CSS_SELECTOR, 'tr[data-vehicle]'))} shown")
        d.execute_script(AFTER_LOAD)
        time.sleep(WARMUP_S)
        names = [tr.get_attribute("data-vehicle") for tr in d.find_elements(By.CSS_SELECTOR, "tr[data-vehicle]")]
        t_start = d.find_element(By.ID, "fleet-time").text
        m0 = metrics(d)
        d.execute_script("window.__rate.on = true; window.__rate.t0 = performance.now();")
        wall0 = time.monotonic()
        for k in range(n_clicks):
            # Spread over the window; each on a different vehicle's name cell.
            target = wall0 + (k + 0.5) * seconds / n_clicks
            time.sleep(max(0.0, target - time.monotonic()))
            v = names[(k * 7) % len(names)]
            cell = d.find_element(By.CSS_SELECTOR, f'tr[data-vehicle="{v}"] td[data-col="vehicle"]')
            ActionChains(d).move_to_element(cell).click().perform()
        time.sleep(max(0.0, wall0 + seconds - time.monotonic()))
        r = d.execute_script(
            "const R = window.__rate; R.on = false; R.t1 = performance.now(); return R;")
        m1 = metrics(d)
        t_end = d.find_element(By.ID, "fleet-time").text
        rows = len(d.find_elements(By.CSS_SELECTOR, "tr[data-vehicle]"))
        version = d.capabilities.get("browserVersion")
    finally:
        d.quit()
    window_s = (r["t1"] - r["t0"]) / 1000
    views = [m for m in r["msgs"] if m[0] == "view"]
    gaps = [b[1] - a[1] for a, b in zip(views, views[1:])]
    out = {
        "url": url.split("?")[0],
        "chromium": version,
        "rows": rows,
        "window_s": round(window_s, 2),
        "fleet_time_s": [t_start, t_end],
        "view_frames_per_s": round(len(views) / window_s, 2),
        "view_frame_bytes": round(sum(m[3] for m in views) / max(1, len(views))),
        "view_handle": quantiles([m[2] for m in views]),
        "view_gap": quantiles(gaps),
        "other_messages": sum(1 for m in r["msgs"] if m[0] == "other"),
        "fleet_time_changes_per_s": round(r["fleetTimeChanges"] / window_s, 2),
        "draws_per_s": round(len(r["draws"]) / window_s, 2),
        "draw": quantiles([t[1] for t in r["draws"]]),
        "animation_frames_per_s": round(r["rafs"] / window_s, 2),
        # Share of the window the renderer's main thread was busy (tasks), and in what.
        "main_thread_busy": {k: round((m1[n] - m0[n]) / window_s, 3) for k, n in
                             [("tasks", "TaskDuration"), ("script", "ScriptDuration"),
                              ("layout", "LayoutDuration"), ("style", "RecalcStyleDuration")]},
        "longtasks": {"n": len(r["longtasks"]),
                      "max_ms": round(max(t[0] for t in r["longtasks"]), 1) if r["longtasks"] else 0,
                      "total_ms": round(sum(t[0] for t in r["longtasks"]), 1),
                      "by_name": {n: sum(1 for t in r["longtasks"] if t[1] == n)
                                  for n in sorted({t[1] for t in r["longtasks"]})},
                      "observed": not r.get("noLongtask", False)},
        "long_animation_frames": loaf_summary(r["loafs"], r.get("noLoaf", False)),
        "click_input_delay": quantiles([c[0] for c in r["clicks"]]),
        "click_to_next_frame": quantiles([c[1] for c in r["clicks"]]),
        "info": [{"handle_ms": round(i[0], 1), "bytes": i[1]} for i in r["infos"]],
    }
    if os.environ.get("RATE_RAW"):
        with open(os.environ["RATE_RAW"], "w") as f:
            json.dump(r, f)
    print(json.dumps(out), flush=True)


if __name__ == "__main__":
    main()
