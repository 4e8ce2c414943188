#!/usr/bin/env python3
"""Renders a `ridesweep report` page in a real headless browser (Debian's chromium, driven through the
DevTools protocol over --remote-debugging-pipe; standard library only) and fails unless

- the page loads with zero console errors, exceptions or failed requests (log entries of level error),
- every chart the run folder holds (each SVG under OUT/plots/ and OUT/study_*/) is a figure of the page
  with a rendered SVG of non-zero size, as is every figure the page names,
- the comfort-per-design table counts every design point and shows a row for each, or the best and
  worst ten of a larger design.

A full-page screenshot is kept (--screenshot). Usage:
    report_check.py OUT/report.html OUT [--screenshot FILE.png] [--expect-figure ID ...]
"""

import argparse
import base64
import json
import os
import pathlib
import shutil
import subprocess
import sys
import tempfile
import time


class Browser:
    """One headless chromium, spoken to through the DevTools pipe (fd 3 in, fd 4 out; messages end in NUL)."""

    def __init__(self, binary):
        self.profile = tempfile.mkdtemp(prefix="report-check-")
        to_browser_r, self.to_browser = os.pipe()
        self.from_browser, from_browser_w = os.pipe()
        # The child's fds 3 and 4 are these pipe ends; dup2 in preexec keeps the numbering exact.
        def fds():
            os.dup2(to_browser_r, 3)
            os.dup2(from_browser_w, 4)

        self.proc = subprocess.Popen(
            [binary, "--headless=new", "--no-sandbox", "--disable-gpu", "--remote-debugging-pipe",
             "--no-first-run", "--no-default-browser-check", f"--user-data-dir={self.profile}",
             "--window-size=1280,900", "about:blank"],
            pass_fds=(3, 4, to_browser_r, from_browser_w), preexec_fn=fds,
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        os.close(to_browser_r)
        os.close(from_browser_w)
        self.buffer = b""
        self.next_id = 0
        self.events = []

    def send(self, method, params=None, session=None):
        self.next_id += 1
        message = {"id": self.next_id, "method": method, "params": params or {}}
        if session:
            message["sessionId"] = session
        os.write(self.to_browser, json.dumps(message).encode() + b"\0")
        while True:
            reply = self.receive()
            if reply.get("id") == self.next_id:
                if "error" in reply:
                    raise RuntimeError(f"{method}: {reply['error']}")
                return reply.get("result", {})
            self.events.append(reply)

    def receive(self):
        while b"\0" not in self.buffer:
            chunk = os.read(self.from_browser, 1 << 20)
            if not chunk:
                raise RuntimeError("chromium closed the DevTools pipe")
            self.buffer += chunk
        message, self.buffer = self.buffer.split(b"\0", 1)
        return json.loads(message)

    def wait_for(self, method, timeout_s=30):
        end = time.time() + timeout_s
        while time.time() < end:
            if any(e.get("method") == method for e in self.events):
                return
            self.events.append(self.receive())
        raise RuntimeError(f"no {method} within {timeout_s} s")

    def close(self):
        try:
            self.send("Browser.close")
        except Exception:
            pass
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
        shutil.rmtree(self.profile, ignore_errors=True)


def errors_of(events):
    """Console errors, uncaught exceptions and error-level log entries (failed loads among them)."""
    found = []
    for e in events:
        method, p = e.get("method"), e.get("params", {})
        if method == "Runtime.consoleAPICalled" and p.get("type") in ("error", "assert"):
            found.append("console: " + " ".join(str(a.get("value", a.get("description", ""))) for a in p.get("args", [])))
        elif method == "Runtime.exceptionThrown":
            found.append("exception: " + json.dumps(p.get("exceptionDetails", {}))[:300])
        elif method == "Log.entryAdded" and p.get("entry", {}).get("level") == "error":
            entry = p["entry"]
            found.append(f"log: {entry.get('text')} {entry.get('url', '')}")
    return found


def expected_figures(out):
    """Every chart of the run folder, as the report names it (`<folder>__<stem>`)."""
    folders = [out / "plots"] + sorted(p for p in out.glob("study_*") if p.is_dir())
    return [f"{folder.name}__{svg.stem}" for folder in folders if folder.is_dir() for svg in sorted(folder.glob("*.svg"))]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("page")
    ap.add_argument("out")
    ap.add_argument("--screenshot")
    ap.add_argument("--expect-figure", action="append", default=[])
    ap.add_argument("--chromium", default=shutil.which("chromium") or shutil.which("chromium-browser"))
    args = ap.parse_args()
    if not args.chromium:
        sys.exit("report_check: no chromium on PATH (Debian: apt-get install chromium)")
    page = pathlib.Path(args.page).resolve()
    out = pathlib.Path(args.out)
    browser = Browser(args.chromium)
    try:
        target = browser.send("Target.createTarget", {"url": "about:blank"})["targetId"]
        session = browser.send("Target.attachToTarget", {"targetId": target, "flatten": True})["sessionId"]
        for domain in ("Runtime.enable", "Log.enable", "Page.enable"):
            browser.send(domain, session=session)
        browser.send("Page.navigate", {"url": page.as_uri()}, session=session)
        browser.wait_for("Page.loadEventFired")
        time.sleep(0.5)
        probe = """JSON.stringify({
            figures: [...document.querySelectorAll('figure.chart')].map(f => {
                const svg = f.querySelector('svg'); const r = svg ? svg.getBoundingClientRect() : null;
                return {id: f.id, width: r ? r.width : 0, height: r ? r.height : 0,
                        marks: svg ? svg.querySelectorAll('path,polyline,polygon,rect,circle,line').length : 0};
            }),
            designRows: document.querySelectorAll('table.designs tr').length - 1,
            designs: Number(document.querySelector('table.designs')?.dataset.designs ?? -1),
            designsShown: Number(document.querySelector('table.designs')?.dataset.shown ?? -1),
        })"""
        result = browser.send("Runtime.evaluate", {"expression": probe, "returnByValue": True}, session=session)
        dom = json.loads(result["result"]["value"])
        if args.screenshot:
            shot = browser.send("Page.captureScreenshot", {"format": "png", "captureBeyondViewport": True}, session=session)
            pathlib.Path(args.screenshot).write_bytes(base64.b64decode(shot["data"]))
        problems = errors_of(browser.events)
    finally:
        browser.close()
    rendered = {f["id"]: f for f in dom["figures"]}
    for fid in expected_figures(out) + args.expect_figure:
        if fid not in rendered:
            problems.append(f"chart {fid} is not in the page")
    for f in dom["figures"]:
        if f["width"] <= 0 or f["height"] <= 0 or f["marks"] < 3:
            problems.append(f"chart {f['id']} did not render (size {f['width']}x{f['height']}, {f['marks']} marks)")
    designs = out / "variants.parquet"
    if designs.exists():
        try:
            import pyarrow.parquet as pq
            points = len(set(pq.read_table(designs, columns=["design_point"]).column(0).to_pylist()))
            if dom["designs"] != points:
                problems.append(f"the comfort table counts {dom['designs']} designs; the run has {points} design points")
            if dom["designRows"] != min(points, 20) or dom["designRows"] != dom["designsShown"]:
                problems.append(f"the comfort table shows {dom['designRows']} design rows of {points} (at most 20 one by one)")
        except ImportError:
            pass
    for p in problems:
        print("report_check:", p)
    print(f"report_check: {len(dom['figures'])} charts rendered, {dom['designRows']} design rows, "
          f"{len(problems)} problem(s){', screenshot ' + args.screenshot if args.screenshot else ''}")
    sys.exit(1 if problems else 0)


if __name__ == "__main__":
    main()
