#!/usr/bin/python3
"""Console.Browser: headless Chromium, driven by Selenium, uses the console of
the running system on the standard scenario as an operator would.

  - requests without a login are refused (401, a redirect to the login page)
    and a POST without the session's CSRF token too (403);
  - logs in; the map shows targets that move;
  - an alarm the scenario must raise (the gate's tripwire or the restricted
    zone) appears with its snapshot; acknowledged on the page, the
    acknowledgement shows, reaches `panoptes monitor --record` over the bus,
    and a console started afterwards shows it too while the alarm is active
    (once cleared, the alarm is disposed: a console started then does not
    list it);
  - the camera grid shows every camera live, with pictures paced per viewer;
    a click shows one large;
  - camera-cam2 killed shows as down within its timeout;
  - screenshots (map with alarms, camera grid, camera down) are kept in --out
    (and copied into --docs when given); figures in --out/figures.json.

Chromium runs with no network beyond loopback: no proxy, every host name but
127.0.0.1 unresolvable, background networking, updates and sync off.
"""
import json
import os
import shutil
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import console_support as cs  # noqa: E402

from selenium import webdriver  # noqa: E402
from selenium.webdriver.chrome.service import Service  # noqa: E402
from selenium.webdriver.common.by import By  # noqa: E402

# s: the console starts and the browser logs in, then the pipeline starts,
# all before frame 0 (on a busy machine each step takes seconds).
SCENARIO_START_IN = 25.0
CAMERA_TIMEOUT_S = 3.0     # the standard site's default (no camera-health rule)


def chromium(out):
    o = webdriver.ChromeOptions()
    o.binary_location = "/usr/bin/chromium"
    for a in ["--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
              "--window-size=1500,1250", "--hide-scrollbars", "--force-device-scale-factor=1",
              "--no-proxy-server", "--host-resolver-rules=MAP * ~NOTFOUND, EXCLUDE 127.0.0.1",
              "--disable-background-networking", "--disable-component-update", "--disable-sync",
              "--disable-default-apps", "--disable-extensions", "--no-first-run", "--no-default-browser-check",
              "--disable-client-side-phishing-detection", "--disable-domain-reliability",
              "--metrics-recording-only", "--safebrowsing-disable-auto-update", "--password-store=basic",
              "--disable-features=Translate,OptimizationHints,MediaRouter,AutofillServerCommunication,"
              "CertificateTransparencyComponentUpdater,InterestFeedContentSuggestions,DialMediaRouteProvider",
              "--user-data-dir=" + os.path.join(out, "chromium-profile")]:
        o.add_argument(a)
    service = Service("/usr/bin/chromedriver", log_output=os.path.join(out, "chromedriver.log"))
    d = webdriver.Chrome(service=service, options=o)
    d.set_page_load_timeout(20)
    return d


def js(d, script):
    return d.execute_script("return " + script)


def main():
    a, out, f = cs.begin()
    figures = {}
    # Chromium first: on a busy machine it takes seconds to start, which
    # would come out of the scenario's time.
    driver = chromium(out)
    system = cs.System(a.bin, out, start_in=SCENARIO_START_IN)
    record = os.path.join(out, "record.jsonl")
    system.start_monitor(record)
    system.start_console()
    recorded_ack = None
    try:
        f.check(system.wait_up(15), "the console answers")
        h = system.http()
        status, _, _ = h.request("GET", "/readyz")
        f.check(status == 503, f"/readyz: 503 while no node reports ({status})")

        # ---- refused without a login
        status, hdrs, _ = h.request("GET", "/")
        f.check(status == 303 and hdrs.get("location") == "/login.html", f"GET / without a login: 303 to the login page ({status})")
        for path in ["/api/alarms", "/api/events", "/metrics", "/api/cameras/cam1/frame.jpg"]:
            status, _, _ = h.request("GET", path)
            f.check(status == 401, f"GET {path} without a login: 401 ({status})")
        status, _, _ = h.request("GET", "/metrics", headers={"Authorization": "Bearer wrong-token-0123456789"})
        f.check(status == 401, f"GET /metrics with a wrong token: 401 ({status})")
        f.check(h.login(cs.USER, "not the password") == 401, "a wrong password is refused")
        f.check(h.login() == 200, "the right password logs in")
        status, _ = h.json("POST", "/api/alarms/none/ack", {"comment": ""})
        f.check(status == 403, f"a POST without the CSRF header: 403 ({status})")
        status, body = h.post("/api/alarms/none/ack", {"comment": ""})
        f.check(status == 404, f"acknowledging an alarm that does not exist: 404 ({status})")
        status, body = h.json("POST", "/api/login", "{not json")
        f.check(status == 400 and "login" in (body or {}).get("error", ""), f"a malformed login body: 400 ({status})")

        # ---- the browser logs in
        base = f"http://127.0.0.1:{system.port}"
        driver.get(base + "/")
        f.check(cs.wait_until(lambda: driver.current_url.endswith("/login.html"), 10), "the browser is sent to the login page")
        driver.find_element(By.ID, "user").send_keys(cs.USER)
        driver.find_element(By.ID, "password").send_keys(cs.PASSWORD)
        driver.find_element(By.ID, "submit").click()
        f.check(cs.wait_until(lambda: driver.current_url.rstrip("/") == base, 10), "logged in, the console page opens")
        f.check(cs.wait_until(lambda: driver.find_element(By.ID, "link").text == "live", 10), "the event stream is live")

        # ---- now the pipeline
        system.start_pipeline()
        f.check(system.wait_ready(SCENARIO_START_IN + 10), "the console reports ready (/readyz): every node seen")
        nodes = cs.wait_until(lambda: len(driver.find_elements(
            By.CSS_SELECTOR, "#nodes tbody tr[data-state='RUNNING'], #nodes tbody tr[data-state='DEGRADED']")) >= 11, 10)
        f.check(bool(nodes), "the page lists the ten nodes and the console, running")

        # ---- targets move on the map
        canvas = driver.find_element(By.ID, "map")
        got = cs.wait_until(lambda: int(canvas.get_attribute("data-targets") or 0) >= 1, SCENARIO_START_IN + 15)
        f.check(got, f"targets on the map ({canvas.get_attribute('data-targets')}) at scenario "
                     f"{system.scenario_seconds():.1f} s")

        def positions():
            out_ = {}
            for item in (canvas.get_attribute("data-positions") or "").split():
                tid, _, xy = item.partition(":")
                x, _, y = xy.partition(",")
                out_[tid] = (float(x), float(y))
            return out_
        before, step_before = positions(), int(canvas.get_attribute("data-step"))
        time.sleep(2.0)
        after, step_after = positions(), int(canvas.get_attribute("data-step"))
        moved = [t for t in before if t in after and
                 ((after[t][0] - before[t][0]) ** 2 + (after[t][1] - before[t][1]) ** 2) ** 0.5 > 0.5]
        f.check(step_after - step_before >= 20, f"the map follows fusion's steps ({step_after - step_before} in 2 s)")
        f.check(len(moved) >= 1, f"targets moved on the map in 2 s: {moved} (before {before}, after {after})")

        # ---- the camera grid
        driver.execute_script("document.getElementById('cameras-panel').scrollIntoView()")
        t0 = time.monotonic()
        counts0 = js(driver, "Object.assign({}, window.panoptes.pictures)")
        time.sleep(5.0)
        counts1 = js(driver, "Object.assign({}, window.panoptes.pictures)")
        dt = time.monotonic() - t0
        rates = {c: (counts1.get(c, 0) - counts0.get(c, 0)) / dt for c in cs.CAMERAS}
        figures["jpeg_per_s_per_camera"] = rates
        # At most the pace (5/s, and a little for the window's edges); at least
        # some, on a machine that may be busy.
        f.check(all(1.5 <= r <= 5.5 for r in rates.values()),
                f"every camera's picture comes live and at most at the viewer's pace, 1.5..5.5/s "
                f"(console.jpeg_max_fps 5): {rates}")
        health = {c: driver.find_element(By.CSS_SELECTOR, f".camera[data-camera='{c}']").get_attribute("data-health")
                  for c in cs.CAMERAS}
        f.check(all(v == "CAMERA_UP" for v in health.values()), f"every camera is up: {health}")
        driver.find_element(By.ID, "cameras-panel").screenshot(os.path.join(out, "console-camera-grid.png"))
        driver.execute_script("window.scrollTo(0, 0)")

        # The console's CPU while it serves the grid (its own NodeStatus, in /metrics).
        cpu = []
        for _ in range(3):
            _, _, m = h.request("GET", "/metrics")
            v = cs.metric_values(m.decode(), "panoptes_node_cpu_usage_ratio").get('{node="console"}')
            if v is not None:
                cpu.append(v)
            time.sleep(1.0)
        figures["console_cpu_ratio_while_grid"] = cpu

        # One camera large.
        driver.find_element(By.CSS_SELECTOR, ".camera[data-camera='cam1']").click()
        big = cs.wait_until(lambda: js(driver, "document.getElementById('big-img').naturalWidth") >= 640, 5)
        f.check(bool(big), "a click opens the camera large, at its full width")
        driver.find_element(By.ID, "big-close").click()

        # ---- a camera killed: down within its timeout
        system.kill("camera-cam2")
        killed = time.monotonic()
        killed_wall = time.time()
        down = cs.wait_until(lambda: driver.find_element(By.CSS_SELECTOR, ".camera[data-camera='cam2']")
                             .get_attribute("data-health") == "CAMERA_DOWN", CAMERA_TIMEOUT_S + 5, 0.05)
        took = time.monotonic() - killed
        figures["camera_down_shown_after_s"] = took
        # Where the time went, when it is long: the console's decision (its
        # log) and the page's showing of it.
        decided = system.logged_at("console", "camera cam2: CAMERA_DOWN", killed_wall)
        figures["camera_down_decided_after_s"] = decided - killed_wall if decided else None
        # Down means no frame for its timeout: it shows that long after the kill,
        # plus the health check (4 per second), the event and the page.
        f.check(bool(down) and took <= CAMERA_TIMEOUT_S + 1.5,
                f"camera-cam2 killed shows as down on the page after {took:.2f} s (timeout {CAMERA_TIMEOUT_S} s; "
                f"the console decided after " + (f"{decided - killed_wall:.2f} s)" if decided else "? s)"))
        # (cam4 has an outage in the scenario from 44 s on: this comes before.)
        cs.log(f"scenario at {system.scenario_seconds():.1f} s")
        others = {c: driver.find_element(By.CSS_SELECTOR, f".camera[data-camera='{c}']").get_attribute("data-health")
                  for c in cs.CAMERAS if c != "cam2" and (c != "cam4" or system.scenario_seconds() < 43)}
        f.check(all(v == "CAMERA_UP" for v in others.values()), f"the other cameras stay up: {others}")
        _, _, m = h.request("GET", "/metrics")
        up = cs.metric_values(m.decode(), "panoptes_camera_up")
        f.check(up.get('{camera="cam2"}') == 0 and up.get('{camera="cam1"}') == 1, f"panoptes_camera_up: {up}")
        time.sleep(0.3)
        driver.save_screenshot(os.path.join(out, "console-camera-down.png"))

        # ---- an expected alarm, with its snapshot
        # The restricted zone's alarm stays active while its walker is inside
        # (the gate's clears at once): it is the one shown when it comes.
        driver.execute_script("window.scrollTo(0, 0)")
        sel = "#alarms li.alarm[data-rule='r_restricted'], #alarms li.alarm[data-rule='r_gate']"
        alarm = cs.wait_until(lambda: driver.find_elements(By.CSS_SELECTOR, "#alarms li.alarm[data-rule='r_restricted']"), 25) \
            or driver.find_elements(By.CSS_SELECTOR, sel)
        f.check(bool(alarm), f"an expected alarm (r_gate or r_restricted) appears, scenario {system.scenario_seconds():.1f} s")
        if alarm:
            snap_sel = sel.replace("']", "'][data-snapshot='true']")
            with_snap = cs.wait_until(lambda: driver.find_elements(By.CSS_SELECTOR, snap_sel), 10)
            item = (with_snap or alarm)[0]
            alarm_id = item.get_attribute("data-alarm-id")
            f.check(bool(with_snap), f"alarm {alarm_id} has a snapshot")
            item.click()
            img = driver.find_element(By.ID, "detail-snapshot")
            loaded = cs.wait_until(lambda: js(driver, "document.getElementById('detail-snapshot').naturalWidth") > 0, 10)
            f.check(loaded and img.is_displayed(), "the alarm's snapshot is shown")
            facts = driver.find_element(By.ID, "detail-facts").text
            f.check("rule" in facts and "cameras" in facts, "the explanation shows the rule and the cameras")
            time.sleep(0.5)  # the map redraws with the selected alarm
            # The map and the alarms only (the grid has its own picture).
            driver.execute_script("for (const id of ['cameras-panel', 'nodes-panel']) document.getElementById(id).hidden = true")
            driver.find_element(By.TAG_NAME, "main").screenshot(os.path.join(out, "console-map-alarms.png"))
            driver.execute_script("for (const id of ['cameras-panel', 'nodes-panel']) document.getElementById(id).hidden = false")
            driver.find_element(By.ID, "comment").send_keys("guard sent")
            driver.find_element(By.ID, "ack").click()
            acked = cs.wait_until(lambda: driver.find_elements(
                By.CSS_SELECTOR, f"#alarms li.alarm[data-alarm-id='{alarm_id}'][data-acked='true']"), 5)
            f.check(bool(acked), "the acknowledgement shows in the alarm list")
            acks = driver.find_element(By.ID, "detail-acks").text
            f.check(cs.USER in acks and "acknowledged" in acks and "guard sent" in acks,
                    f"the detail lists who acknowledged, with the comment: {acks!r}")
            driver.save_screenshot(os.path.join(out, "console-alarm-acknowledged.png"))

            # Every console and the record see it: a console started now, and the monitor's record.
            # The alarms topic holds only active alarms (a cleared one is disposed): a console
            # started while the alarm is active shows it acknowledged; one started after its
            # clear does not list it at all.
            def still_active():
                return any(x["alarm"]["alarm_id"] == alarm_id and x.get("active")
                           for x in (h.json("GET", "/api/alarms")[1] or {}).get("alarms", []))
            active_at_start = still_active()
            port2 = cs.free_port()
            system.start_console("console2", port2)
            h2 = system.http(port2)

            def listed():
                return [x for x in (h2.json("GET", "/api/alarms")[1] or {}).get("alarms", [])
                        if x["alarm"]["alarm_id"] == alarm_id]
            def acked_there():
                return h2.login() == 200 and any(x["acknowledged"] and x["acknowledged_by"] == cs.USER for x in listed())
            if active_at_start:
                cs.wait_until(lambda: acked_there() or not still_active(), 15, 0.5)
                if acked_there() or still_active():
                    f.check(acked_there(), "a console started after the acknowledgement shows it (transient-local)")
                else:  # cleared while the second console came up: it may or may not have seen it
                    print(f"{time.strftime('%H:%M:%S')} alarm {alarm_id} cleared while the second console started; "
                          "its acknowledgement there not checked", flush=True)
            else:
                up = cs.wait_until(lambda: h2.login() == 200, 15, 0.5)
                time.sleep(3)  # discovery, then what the topic still holds arrives at once
                f.check(bool(up) and not listed(),
                        "a console started after the alarm's clear does not list it (only active alarms)")

            recorded_ack = alarm_id  # checked in the record once the monitor has stopped (and flushed it)
            driver.find_element(By.ID, "detail-close").click()

        # ---- figures: page update latency
        lat = js(driver, "window.panoptes.latency")
        figures["targets_events"] = js(driver, "window.panoptes.events.targets")
        figures["capture_to_page_ms_p50"] = cs.percentile(lat["capture"], 50)
        figures["capture_to_page_ms_p99"] = cs.percentile(lat["capture"], 99)
        figures["console_to_page_ms_p50"] = cs.percentile(lat["console"], 50)
        figures["console_to_page_ms_p99"] = cs.percentile(lat["console"], 99)
        f.check(figures["console_to_page_ms_p50"] < 100,
                f"an event reaches the page within 100 ms of the console sending it (p50 {figures['console_to_page_ms_p50']:.1f} ms)")
        logs = [e for e in driver.get_log("browser") if e.get("level") == "SEVERE"]
        f.check(not logs, f"no error in the browser's console: {logs[:3]}")
    finally:
        if driver is not None:
            driver.quit()
        bad = system.stop_all()
        f.check(not [b for b in bad if not b.startswith("camera-cam2")], f"every process stops cleanly on SIGTERM: {bad}")
    if recorded_ack:
        try:
            with open(record) as fh:
                rec = [json.loads(line)["alarm_ack"] for line in fh if line.startswith('{"alarm_ack"')]
        except OSError:
            rec = []
        rec = [r for r in rec if r.get("alarm_id") == recorded_ack]
        f.check(bool(rec) and rec[0].get("kind") == "ACKNOWLEDGE" and rec[0].get("user") == cs.USER
                and rec[0].get("comment") == "guard sent", f"panoptes monitor --record has the acknowledgement: {rec[:1]}")
    with open(os.path.join(out, "figures.json"), "w") as fh:
        json.dump(figures, fh, indent=2)
    cs.log("figures:", json.dumps(figures))
    if a.docs:  # by hand, for docs/: in fewer colours where Pillow is there, to keep the repository small
        for name in ["console-map-alarms.png", "console-camera-grid.png"]:
            src = os.path.join(out, name)
            if not os.path.exists(src):
                continue
            try:
                from PIL import Image
                Image.open(src).convert("RGB").quantize(colors=128).save(os.path.join(a.docs, name), optimize=True)
            except ImportError:
                shutil.copy(src, os.path.join(a.docs, name))
    return f.finish()


if __name__ == "__main__":
    sys.exit(main())
