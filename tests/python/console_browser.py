#!/usr/bin/env python3
"""Drives the shoal console in headless Chromium (Debian's chromium and chromium-driver, through
Selenium; no browser download), as an operator would.

    console_browser.py live URL VEHICLE[,VEHICLE...] HOLD_VEHICLE SCREENSHOT.png
    console_browser.py replay URL VEHICLE[,VEHICLE...] SCREENSHOT.png

live: every vehicle's row appears; each one's depth and the fleet time change; the API refuses a
request without the token; a click on HOLD_VEHICLE's "hold" makes its failsafe column read
`hold` (the agent's own failsafe state, as the shore heard it); a screenshot; a click on
"resume" brings it back to `nominal`.

replay: every vehicle's row appears, the fleet time advances, the tracking-error series of every
vehicle are loaded; a screenshot.

Prints one JSON object per step on stdout; exits 0, or explains on stderr and exits 1. Every
wait is bounded (no timing thresholds: the bounds only stop a stuck run).
"""

import json
import sys
import urllib.error
import urllib.parse
import urllib.request

from selenium import webdriver
from selenium.webdriver.chrome.service import Service
from selenium.webdriver.common.by import By
from selenium.webdriver.support.ui import WebDriverWait

WAIT_S = 90


def say(**kv):
    print(json.dumps(kv), flush=True)


def fail(why):
    print(f"console_browser: {why}", file=sys.stderr, flush=True)
    sys.exit(1)


def browser():
    options = webdriver.ChromeOptions()
    options.binary_location = "/usr/bin/chromium"
    for arg in ["--headless=new", "--no-sandbox", "--disable-dev-shm-usage", "--disable-gpu",
                "--window-size=1500,1250", "--hide-scrollbars"]:
        options.add_argument(arg)
    return webdriver.Chrome(service=Service(executable_path="/usr/bin/chromedriver"), options=options)


def cell(d, vehicle, col):
    return d.find_element(By.CSS_SELECTOR, f'tr[data-vehicle="{vehicle}"] td[data-col="{col}"]').text


def wait(d, what, pred):
    try:
        return WebDriverWait(d, WAIT_S, poll_frequency=0.2).until(lambda d: pred(d))
    except Exception as e:  # TimeoutException, or the page went away
        rows = d.find_element(By.ID, "rows").text if d else ""
        fail(f"waiting for {what}: {type(e).__name__}; the table shows:\n{rows}")


def refused_without_token(url):
    parts = urllib.parse.urlsplit(url)
    base = f"{parts.scheme}://{parts.netloc}"
    out = {}
    for path, data in [("/api/info", None), ("/api/command", b'{"target":"all","command":"abort"}')]:
        req = urllib.request.Request(base + path, data=data, method="POST" if data else "GET",
                                     headers={"content-type": "application/json"})
        try:
            urllib.request.urlopen(req, timeout=10)
            out[path] = 200
        except urllib.error.HTTPError as e:
            out[path] = e.code
    return out


def rows_appear(d, vehicles):
    wait(d, f"a row for each of {vehicles}",
         lambda d: all(d.find_elements(By.CSS_SELECTOR, f'tr[data-vehicle="{v}"]') for v in vehicles))


def live(url, vehicles, hold, shot):
    refused = refused_without_token(url)
    say(step="refused_without_token", status=refused)
    if any(code != 401 for code in refused.values()):
        fail(f"a request without the token was not refused: {refused}")
    d = browser()
    try:
        d.get(url)
        rows_appear(d, vehicles)
        wait(d, "the first depth of every vehicle",
             lambda d: all(cell(d, v, "depth") not in ("", "–") for v in vehicles))
        first = {v: cell(d, v, "depth") for v in vehicles}
        t_first = d.find_element(By.ID, "fleet-time").text
        say(step="rows", vehicles=vehicles, depth=first, fleet_time=t_first)
        # Each vehicle's first depth that differs from its first one (kept when seen: a
        # vehicle may come back to the same reading).
        changed = {}

        def all_changed(d):
            for v in vehicles:
                now = cell(d, v, "depth")
                if v not in changed and now not in ("", "–", first[v]):
                    changed[v] = now
            return len(changed) == len(vehicles) and d.find_element(By.ID, "fleet-time").text != t_first

        wait(d, "every vehicle's depth and the fleet time to change", all_changed)
        say(step="numbers_change", depth=changed, fleet_time=d.find_element(By.ID, "fleet-time").text)
        wait(d, f"{hold} tracking", lambda d: cell(d, hold, "mode") == "tracking")
        d.find_element(By.CSS_SELECTOR, f'button[data-action="hold"][data-vehicle="{hold}"]').click()
        say(step="hold_clicked", vehicle=hold)
        wait(d, f"{hold}'s failsafe to read hold", lambda d: cell(d, hold, "failsafe") == "hold")
        say(step="held", vehicle=hold, failsafe=cell(d, hold, "failsafe"),
            operator=cell(d, hold, "operator"),
            others={v: cell(d, v, "failsafe") for v in vehicles if v != hold})
        # Let the plots and the event list show the hold before the picture.
        wait(d, "the hold in the event list",
             lambda d: d.find_elements(By.CSS_SELECTOR,
                                       f'#events li[data-vehicle="{hold}"][data-event="command_accepted"]'))
        d.save_screenshot(shot)
        say(step="screenshot", file=shot)
        d.find_element(By.CSS_SELECTOR, f'button[data-action="resume"][data-vehicle="{hold}"]').click()
        wait(d, f"{hold}'s failsafe back to nominal", lambda d: cell(d, hold, "failsafe") == "nominal")
        say(step="resumed", vehicle=hold, failsafe=cell(d, hold, "failsafe"))
    finally:
        d.quit()


def replay(url, vehicles, shot):
    d = browser()
    try:
        d.get(url)
        rows_appear(d, vehicles)
        wait(d, "the replay badge", lambda d: d.find_element(By.ID, "mode").text == "REPLAY")
        t_first = d.find_element(By.ID, "fleet-time").text
        wait(d, "the fleet time to advance", lambda d: d.find_element(By.ID, "fleet-time").text != t_first)
        series = d.execute_script(
            "return Object.fromEntries([...S.series].map(([k, v]) => [k, v.filter(p => p[3] !== null).length]));")
        say(step="replay", fleet_time=d.find_element(By.ID, "fleet-time").text, error_points=series,
            command_buttons=sum(b.is_displayed() for b in d.find_elements(By.CSS_SELECTOR, "button[data-action]")),
            events=len(d.find_elements(By.CSS_SELECTOR, "#events li")))
        d.save_screenshot(shot)
        say(step="screenshot", file=shot)
    finally:
        d.quit()


def main():
    mode = sys.argv[1]
    if mode == "live":
        live(sys.argv[2], sys.argv[3].split(","), sys.argv[4], sys.argv[5])
    elif mode == "replay":
        replay(sys.argv[2], sys.argv[3].split(","), sys.argv[4])
    else:
        fail(f"unknown mode {mode!r}")
    say(step="done")


if __name__ == "__main__":
    main()
