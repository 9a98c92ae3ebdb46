#!/usr/bin/python3
"""Console.Prometheus: a real Prometheus server (Debian's) scrapes the
console of the running system on loopback, over TLS with the site's
certificate and the scrapers' bearer token, and a PromQL query returns each
camera's frame rate.

  - /metrics without the token, or with a wrong one, is refused (401);
    /healthz answers without one;
  - `promtool check metrics` finds nothing to say about the console's text
    (names, units, types, help);
  - Prometheus's target is up, and rate(panoptes_camera_frames_received_total[10s])
    gives 7..20 frames per second for each of the four cameras (the
    scenario's 15 fps); panoptes_camera_up is 1 for each.
Prometheus listens on 127.0.0.1 with its storage in --out; both are removed
or stopped at the end.
"""
import json
import os
import shutil
import subprocess
import sys
import time
import urllib.parse

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import console_support as cs  # noqa: E402


def main():
    a, out, f = cs.begin()
    system = cs.System(a.bin, out, start_in=6.0, tls=True)
    prom = None
    prom_port = cs.free_port()
    try:
        system.start_all()
        f.check(system.wait_ready(25), "the console reports ready (/readyz)")
        h = system.http()
        status, _, _ = h.request("GET", "/healthz")
        f.check(status == 200, f"/healthz answers without a login ({status})")
        status, hdrs, _ = h.request("GET", "/metrics")
        f.check(status == 401 and "bearer" in hdrs.get("www-authenticate", "").lower(),
                f"/metrics without the token: 401 ({status})")
        status, _, _ = h.request("GET", "/metrics", headers={"Authorization": "Bearer " + "x" * 24})
        f.check(status == 401, f"/metrics with a wrong token: 401 ({status})")
        status, hdrs, text = h.request("GET", "/metrics", headers={"Authorization": "Bearer " + system.token})
        f.check(status == 200 and hdrs.get("content-type", "").startswith("text/plain; version=0.0.4"),
                f"/metrics with the token: 200, text format 0.0.4 ({status}, {hdrs.get('content-type')})")
        lint = subprocess.run(["promtool", "check", "metrics"], input=text, capture_output=True, timeout=30)
        f.check(lint.returncode == 0 and not lint.stdout.strip() and not lint.stderr.strip(),
                "promtool check metrics: no problem " + (lint.stdout + lint.stderr).decode()[:2000])

        # ---- Prometheus, scraping every second
        cfg = os.path.join(out, "prometheus.yml")
        with open(cfg, "w") as fh:
            fh.write(f"""global:
  scrape_interval: 1s
  evaluation_interval: 1s
scrape_configs:
  - job_name: panoptes
    scheme: https
    tls_config:
      ca_file: {system.tls_ca}
    authorization:
      type: Bearer
      credentials_file: {os.path.join(out, 'scrape.token')}
    static_configs:
      - targets: ['127.0.0.1:{system.port}']
""")
        check = subprocess.run(["promtool", "check", "config", cfg], capture_output=True, text=True, timeout=30)
        f.check(check.returncode == 0, "promtool check config: " + check.stdout.strip()[-200:] + check.stderr.strip()[-500:])
        prom_log = open(os.path.join(out, "prometheus.log"), "w")
        prom = subprocess.Popen(["prometheus", "--config.file=" + cfg, "--storage.tsdb.path=" + os.path.join(out, "tsdb"),
                                 "--web.listen-address=127.0.0.1:" + str(prom_port), "--log.level=warn"],
                                stdout=prom_log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
        api = cs.Http(prom_port)

        def query(q):
            try:
                status, body = api.json("GET", "/api/v1/query?query=" + urllib.parse.quote(q))
            except OSError:
                return None
            if status != 200 or not body or body.get("status") != "success":
                return None
            return {tuple(sorted(r["metric"].items())): float(r["value"][1]) for r in body["data"]["result"]}

        up = cs.wait_until(lambda: (query('up{job="panoptes"}') or {}), 30, 0.5)
        f.check(bool(up) and all(v == 1 for v in up.values()), f"Prometheus scrapes the console: up = {up}")

        def rates():
            r = query("rate(panoptes_camera_frames_received_total[10s])") or {}
            by_cam = {dict(k).get("camera"): v for k, v in r.items()}
            return by_cam if len(by_cam) == 4 and all(7 <= v <= 20 for v in by_cam.values()) else None
        got = cs.wait_until(rates, 40, 1.0)
        last = query("rate(panoptes_camera_frames_received_total[10s])")
        cs.log("frame rates:", last)
        f.check(bool(got), f"rate(panoptes_camera_frames_received_total[10s]) is 7..20 fps for each camera (15 fps nominal): {got or last}")
        cams_up = query("panoptes_camera_up") or {}
        cams_up = {dict(k).get("camera"): v for k, v in cams_up.items()}
        f.check(sorted(cams_up) == cs.CAMERAS and all(v == 1 for v in cams_up.values()), f"panoptes_camera_up: {cams_up}")
        hist = query("histogram_quantile(0.5, rate(panoptes_camera_frame_processing_duration_seconds_bucket[10s]))") or {}
        f.check(len(hist) == 4 and all(0 < v < 1 for v in hist.values()),
                f"the trackers' median time per frame from the histogram: {hist}")
        cpu = query('panoptes_node_cpu_usage_ratio{node="console"}') or {}
        with open(os.path.join(out, "figures.json"), "w") as fh:
            json.dump({"frame_rates": {dict(k).get("camera"): v for k, v in (last or {}).items()},
                       "processing_p50_s": {dict(k).get("camera"): v for k, v in hist.items()},
                       "console_cpu_ratio": list(cpu.values())}, fh, indent=2)
    finally:
        if prom is not None:
            prom.terminate()
            try:
                prom.wait(10)
            except subprocess.TimeoutExpired:
                prom.kill()
                prom.wait()
        bad = system.stop_all()
        f.check(not bad, f"every process stops cleanly on SIGTERM: {bad}")
        shutil.rmtree(os.path.join(out, "tsdb"), ignore_errors=True)
    return f.finish()


if __name__ == "__main__":
    sys.exit(main())
