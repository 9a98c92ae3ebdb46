"""Shared by the console tests (tests/console/*_test.py): the real system on
the standard synthetic scenario as separate processes (cameras on Cyclone DDS,
trackers, fusion and alarms on Fast DDS, the console on Cyclone DDS), every
participant on loopback through the built-in profiles, in a DDS partition of
its own; HTTP helpers for the console. Standard library only (Debian's
/usr/bin/python3).

Every server a test starts listens on 127.0.0.1; nothing is sent anywhere
else.
"""
import datetime
import http.client
import json
import os
import signal
import socket
import ssl
import subprocess
import sys
import time
import urllib.parse

CAMERAS = ["cam1", "cam2", "cam3", "cam4"]
USER = "ann"
PASSWORD = "correct horse battery"


def log(*args):
    print(time.strftime("%H:%M:%S"), *args, flush=True)


def free_port():
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_until(pred, timeout, step=0.1):
    """Calls pred() until it returns something true, up to `timeout` seconds; returns its last value."""
    end = time.monotonic() + timeout
    while True:
        v = pred()
        if v or time.monotonic() >= end:
            return v
        time.sleep(step)


class Failures:
    """Checks that fail the test without stopping it, and the closing line ctest's log shows."""

    def __init__(self):
        self.passed = 0
        self.failed = []

    def check(self, ok, what):
        if ok:
            self.passed += 1
            log("ok:", what)
        else:
            self.failed.append(what)
            log("FAIL:", what)
        return ok

    def finish(self):
        for f in self.failed:
            log("FAILED CHECK:", f)
        print(f"{self.passed} passed, {len(self.failed)} failed", flush=True)
        return 1 if self.failed else 0


class Http:
    """A small client for the console: cookies of its own, JSON, TLS with a given CA."""

    def __init__(self, port, tls_ca=None, host="127.0.0.1"):
        self.host, self.port, self.tls_ca = host, port, tls_ca
        self.cookie = None
        self.csrf = None

    def request(self, method, path, body=None, headers=None, timeout=10):
        h = dict(headers or {})
        if self.cookie and "Cookie" not in h:
            h["Cookie"] = self.cookie
        data = None
        if body is not None:
            data = body if isinstance(body, (bytes, str)) else json.dumps(body)
            h.setdefault("Content-Type", "application/json")
        if self.tls_ca:
            ctx = ssl.create_default_context(cafile=self.tls_ca)
            conn = http.client.HTTPSConnection(self.host, self.port, timeout=timeout, context=ctx)
        else:
            conn = http.client.HTTPConnection(self.host, self.port, timeout=timeout)
        try:
            conn.request(method, path, body=data, headers=h)
            r = conn.getresponse()
            payload = r.read()
            for k, v in r.getheaders():
                if k.lower() == "set-cookie" and v.startswith("panoptes_session="):
                    self.cookie = v.split(";", 1)[0]
            return r.status, dict((k.lower(), v) for k, v in r.getheaders()), payload
        finally:
            conn.close()

    def json(self, method, path, body=None, headers=None):
        status, hdrs, payload = self.request(method, path, body, headers)
        try:
            return status, json.loads(payload.decode() or "null")
        except ValueError:
            return status, None

    def login(self, user=USER, password=PASSWORD):
        """The HTTP status of the login (0 when the console cannot be reached)."""
        try:
            status, _ = self.json("POST", "/api/login", {"user": user, "password": password})
        except OSError:
            return 0
        if status == 200:
            _, site = self.json("GET", "/api/site")
            self.csrf = site["csrf"]
        return status

    def post(self, path, body):
        return self.json("POST", path, body, {"X-Panoptes-Csrf": self.csrf or ""})


def password_hash(password):
    """A crypt(3) SHA-512 hash, as an operator makes one with `openssl passwd -6`."""
    r = subprocess.run(["openssl", "passwd", "-6", "-stdin"], input=password + "\n", capture_output=True,
                       text=True, check=True)
    return r.stdout.strip()


def self_signed_certificate(folder):
    """A certificate for 127.0.0.1 and its key (PEM), as a site's would be."""
    cert, key = os.path.join(folder, "console.crt"), os.path.join(folder, "console.key")
    subprocess.run(["openssl", "req", "-x509", "-newkey", "rsa:2048", "-nodes", "-keyout", key, "-out", cert,
                    "-days", "2", "-subj", "/CN=127.0.0.1", "-addext", "subjectAltName=IP:127.0.0.1"],
                   check=True, capture_output=True)
    return cert, key


class System:
    """The ten nodes of the standard pipeline and a console, as processes."""

    def __init__(self, bin_dir, out, start_in=8.0, tls=False, camera_timeout_s=None, extra_console=""):
        self.bin = bin_dir
        self.out = out
        os.makedirs(out, exist_ok=True)
        self.partition = f"console-test-{os.getpid()}"
        self.domain = os.environ.get("PANOPTES_TEST_DOMAIN", "42")
        self.port = free_port()
        self.procs = {}
        self.site = os.path.join(out, "site.pbtxt")
        self.token = "scraper-" + os.urandom(12).hex()
        with open(os.path.join(out, "console.passwd"), "w") as f:
            f.write("# console users (openssl passwd -6)\n" + USER + ":" + password_hash(PASSWORD) + "\n")
        with open(os.path.join(out, "scrape.token"), "w") as f:
            f.write(self.token + "\n")
        self.tls_ca = None
        tls_lines = ""
        if tls:
            cert, key = self_signed_certificate(out)
            self.tls_ca = cert
            tls_lines = f'  tls_certificate_file: "{cert}"\n  tls_key_file: "{key}"\n'
        self.run([os.path.join(bin_dir, "panoptes_site"), "--standard", "--out", self.site, "--start-in",
                  str(start_in), "--snapshots", "--sink-jsonl", os.path.join(out, "alarms.jsonl")])
        self.scenario_start = time.time() + start_in
        timeout_line = f"  camera_timeout_s: {camera_timeout_s}\n" if camera_timeout_s else ""
        with open(self.site, "a") as f:
            f.write("console {\n"
                    f"  port: {self.port}\n"
                    '  password_file: "console.passwd"\n'
                    '  token_file: "scrape.token"\n'
                    + tls_lines + timeout_line + extra_console + "}\n")
        self.run([os.path.join(bin_dir, "panoptes"), "config", "check", self.site])

    def run(self, argv):
        r = subprocess.run(argv, capture_output=True, text=True, timeout=60)
        if r.returncode != 0:
            raise RuntimeError(f"{' '.join(argv)} failed ({r.returncode}): {r.stdout}{r.stderr}")
        return r.stdout

    def common(self, dds):
        return ["--dds", dds, "--domain", self.domain, "--partition", self.partition]

    def start(self, node_id, argv):
        logf = open(os.path.join(self.out, node_id + ".log"), "w")
        self.procs[node_id] = (subprocess.Popen(argv, stdout=logf, stderr=subprocess.STDOUT,
                                                stdin=subprocess.DEVNULL), logf)

    def start_node(self, node_id):
        role, _, cam = node_id.partition("-")
        dds = "cyclonedds" if role in ("camera", "console") else "fastdds"
        argv = [os.path.join(self.bin, role + "_node"), "--config", self.site] + self.common(dds)
        if cam and role != "console":
            argv += ["--camera", cam]
        self.start(node_id, argv)

    def start_console(self, node_id="console", port=None):
        argv = [os.path.join(self.bin, "console_node"), "--config", self.site, "--node-id", node_id] + \
            self.common("cyclonedds")
        if port is not None:
            argv += ["--port", str(port)]
        self.start(node_id, argv)

    def start_all(self):
        self.start_console()
        self.start_pipeline()

    def start_pipeline(self):
        """The ten nodes of the standard pipeline (the console apart)."""
        self.start_node("fusion")
        self.start_node("alarm")
        for c in CAMERAS:
            self.start_node("tracker-" + c)
            self.start_node("camera-" + c)

    def start_monitor(self, record):
        self.start("monitor", [os.path.join(self.bin, "panoptes"), "monitor", "--record", record] +
                   self.common("fastdds"))

    def http(self, port=None):
        return Http(port or self.port, self.tls_ca)

    def wait_up(self, timeout):
        """Until the console answers /healthz."""
        h = self.http()

        def up():
            try:
                return h.request("GET", "/healthz", timeout=2)[0] == 200
            except OSError:
                return False
        return wait_until(up, timeout, 0.1)

    def wait_ready(self, timeout):
        """Until /readyz says every expected node reports (the console is on the bus and sees them)."""
        h = self.http()

        def ready():
            try:
                status, _, _ = h.request("GET", "/readyz", timeout=2)
                return status == 200
            except OSError:
                return False
        return wait_until(ready, timeout, 0.25)

    def alive(self, node_id):
        return self.procs[node_id][0].poll() is None

    def kill(self, node_id, sig=signal.SIGKILL):
        p = self.procs[node_id][0]
        p.send_signal(sig)
        try:
            p.wait(5)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()

    def stop_all(self, timeout=6):
        """SIGTERM to every process still running; what is left after `timeout` s is killed. Returns the
        ids of those that did not exit 0."""
        bad = []
        live = [(i, p) for i, (p, _) in self.procs.items() if p.poll() is None]
        for _, p in live:
            p.send_signal(signal.SIGTERM)
        end = time.monotonic() + timeout
        for i, p in live:
            try:
                code = p.wait(max(0.1, end - time.monotonic()))
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
                code = -9
            if code != 0:
                bad.append(f"{i} ({code})")
        for _, (_, f) in self.procs.items():
            f.close()
        return bad

    def scenario_seconds(self):
        return time.time() - self.scenario_start

    def logged_at(self, node_id, text, after):
        """Wall time (s) of the first line of node_id's log after `after` (s) that holds `text`, or None.
        The nodes' spdlog lines begin with an ISO time in UTC to the millisecond."""
        with open(os.path.join(self.out, node_id + ".log"), errors="replace") as f:
            for line in f:
                if text not in line:
                    continue
                try:
                    t = datetime.datetime.strptime(line[:23], "%Y-%m-%dT%H:%M:%S.%f")
                except ValueError:
                    continue
                s = t.replace(tzinfo=datetime.timezone.utc).timestamp()
                if s > after:
                    return s
        return None


def metric_values(text, name):
    """{labels string: value} of a metric in Prometheus text."""
    out = {}
    for line in text.splitlines():
        if line.startswith(name + "{") or line.startswith(name + " "):
            head, _, value = line.rpartition(" ")
            out[head[len(name):]] = float(value)
    return out


def begin():
    """The command line (--bin, --out, --docs), --out emptied, and the checks: (args, out, Failures)."""
    import argparse
    import shutil
    p = argparse.ArgumentParser()
    p.add_argument("--bin", required=True, help="the build's bin folder")
    p.add_argument("--out", required=True, help="where logs, screenshots and figures go")
    p.add_argument("--docs", help="also copy the screenshots into this folder (docs/)")
    a = p.parse_args()
    out = os.path.abspath(a.out)
    shutil.rmtree(out, ignore_errors=True)
    os.makedirs(out)
    return a, out, Failures()


def percentile(values, p):
    if not values:
        return float("nan")
    v = sorted(values)
    k = (len(v) - 1) * p / 100.0
    lo, hi = int(k), min(int(k) + 1, len(v) - 1)
    return v[lo] + (v[hi] - v[lo]) * (k - lo)


def urlquote(s):
    return urllib.parse.quote(s, safe="")


if __name__ == "__main__":
    sys.exit("console_support.py is a module for the console tests")
