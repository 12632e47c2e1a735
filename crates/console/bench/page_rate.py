#!/usr/bin/env python3
"""The console's page in a real browser: frames shown, state events and masks a second.

Starts nothing but a browser session: run the console and chromedriver first, e.g.

    target/release/hephaestus console --listen 127.0.0.1:8000 &
    chromedriver --port=9515 &
    python3 crates/console/bench/page_rate.py http://127.0.0.1:8000/ http://127.0.0.1:9515

Only the standard library: WebDriver is plain JSON over HTTP.
"""
import json
import sys
import time
import urllib.request

page = sys.argv[1] if len(sys.argv) > 1 else "http://127.0.0.1:8000/"
driver = sys.argv[2] if len(sys.argv) > 2 else "http://127.0.0.1:9515"
seconds = 10


def call(method, path, body=None):
    req = urllib.request.Request(
        driver + path,
        method=method,
        data=json.dumps(body).encode() if body is not None else None,
        headers={"Content-Type": "application/json"},
    )
    return json.load(urllib.request.urlopen(req))


args = ["--headless=new", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync",
        "--disable-dev-shm-usage"]
caps = {"capabilities": {"alwaysMatch": {"goog:chromeOptions": {"binary": "/usr/bin/chromium", "args": args}}}}
session = call("POST", "/session", caps)["value"]["sessionId"]
try:
    call("POST", f"/session/{session}/url", {"url": page})
    time.sleep(3)
    script = "return [window.hephaestus.framesShown, window.hephaestus.events, window.hephaestus.masksShown]"
    read = lambda: call("POST", f"/session/{session}/execute/sync", {"script": script, "args": []})["value"]
    before, t = read(), time.time()
    time.sleep(seconds)
    after, dt = read(), time.time() - t
    rates = [(after[i] - before[i]) / dt for i in range(3)]
    print("frames shown %.1f/s, state events %.1f/s, masks %.1f/s" % tuple(rates))
finally:
    call("DELETE", f"/session/{session}")
