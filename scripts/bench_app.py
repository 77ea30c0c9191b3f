#!/usr/bin/env python
"""Benchmark of ``optune app`` (issue 23): start-up, and the knob's re-tune latency.

1. Start-up: ``optune app --config configs/paper.yaml --no-browser`` in a fresh process
   until its page answers (import, the paper's tune, the server).
2. Re-tune over HTTP: the knob's callback posted to that server (the request the page
   sends on release) for ``--moves`` positions; the wall time until the answer (the new
   verified gains, the figures' data) is back.
3. With Playwright and Chromium installed: the same in a real browser, from the mouse's
   release on the knob to the new M_s on screen.

Target (the issue): the new verified response on screen <= 0.5 s after release for the
paper plant on 2 cores. The trade-off sweep runs once after the page opens (it takes the
session's lock); the moves start after it is done.

Usage::

    python scripts/bench_app.py [--moves 8]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import socket
import statistics
import subprocess
import sys
import time
import urllib.request
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

#: Knob positions of the moves (M_s limit 2.0 - 0.008 * position), back and forth.
POSITIONS = (50, 30, 60, 40, 70, 20, 55, 45, 65, 35, 75, 25)


def _port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _walk(node: Any) -> Any:
    if isinstance(node, dict):
        yield node
        for v in node.values():
            yield from _walk(v)
    elif isinstance(node, list):
        for v in node:
            yield from _walk(v)


def _knob_body(position: int, values: dict[str, str], sid: str) -> bytes:
    from optune.app.page import main_request

    return main_request(values, sid, trigger="knob.value", knob=position, rev=1)


def _post(url: str, body: bytes) -> dict[str, Any]:
    req = urllib.request.Request(url + "_dash-update-component", data=body, method="POST",
                                 headers={"Content-Type": "application/json"})
    with urllib.request.urlopen(req, timeout=120) as resp:
        return json.loads(resp.read())


def _tradeoff_body(sid: str) -> bytes:
    return json.dumps({"output": "tradeoff.figure",
                       "outputs": {"id": "tradeoff", "property": "figure"},
                       "inputs": [{"id": "rev", "property": "data", "value": 1}],
                       "changedPropIds": ["rev.data"],
                       "state": [{"id": "sid", "property": "data", "value": sid}]}).encode()


def _http(url: str, moves: int) -> list[float]:
    from optune.app.form import form_values
    from optune.io.config import load_config

    layout = json.loads(urllib.request.urlopen(url + "_dash-layout").read())
    (sid,) = [n["props"]["data"] for n in _walk(layout)
              if n.get("props", {}).get("id") == "sid"]
    t0 = time.perf_counter()
    _post(url, _tradeoff_body(sid))          # the sweep, as the page runs it on opening
    print(f"trade-off sweep (8 warm tunes): {time.perf_counter() - t0:.2f} s")
    values = form_values(load_config(ROOT / "configs" / "paper.yaml"))
    times = []
    for pos in POSITIONS[:moves]:
        t = time.perf_counter()
        resp = _post(url, _knob_body(pos, values, sid))["response"]
        times.append(time.perf_counter() - t)
        print(f"  knob {pos:3d}: {times[-1]:.3f} s  {resp['verdict']['children']}  "
              f"M_s {resp['ms-value']['children']}  kp {resp['gain-kp']['children']}  "
              f"({resp['tune-seconds']['children']})")
    return times


def _browser(url: str, moves: int) -> list[float] | None:
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        print("browser: Playwright not installed (pip install -e .[test,app]); skipped")
        return None
    chromium = shutil.which("chromium") or "/usr/bin/chromium"
    if not os.path.exists(chromium):
        print("browser: no Chromium (apt-get install chromium); skipped")
        return None
    times = []
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=chromium,
                              args=["--headless", "--no-sandbox", "--disable-gpu"])
        page = b.new_page(viewport={"width": 1400, "height": 1000})
        page.goto(url)
        page.wait_for_selector("#gain-kp")
        deadline = time.monotonic() + 120
        while "Trade-off" not in page.inner_text("#tradeoff") and time.monotonic() < deadline:
            time.sleep(0.1)   # the sweep done
        for i in range(moves):
            frac = (0.6, 0.35, 0.7, 0.45, 0.8, 0.5, 0.65, 0.4)[i % 8]   # M_s binding
            before = page.inner_text("#ms-value")
            page.locator("#knob").scroll_into_view_if_needed()
            thumb = page.locator("#knob [role=slider]").bounding_box()
            track = page.locator("#knob .dash-slider-track").bounding_box()
            page.mouse.move(thumb["x"] + thumb["width"] / 2, thumb["y"] + thumb["height"] / 2)
            page.mouse.down()
            page.mouse.move(track["x"] + track["width"] * frac,
                            track["y"] + track["height"] / 2, steps=5)
            t = time.perf_counter()
            page.mouse.up()
            page.wait_for_function(
                f"document.getElementById('ms-value').innerText !== '{before}'",
                timeout=30000, polling="raf")
            times.append(time.perf_counter() - t)
            print(f"  browser move {i + 1}: {times[-1]:.3f} s  M_s "
                  f"{page.inner_text('#ms-value')}  {page.inner_text('#verdict')}")
        b.close()
    return times


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--moves", type=int, default=8)
    args = ap.parse_args()
    port = _port()
    url = f"http://127.0.0.1:{port}/"
    t0 = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-m", "optune.cli", "app", "--config",
                             "configs/paper.yaml", "--no-browser", "--port", str(port), "-q"],
                            cwd=ROOT)
    try:
        while True:
            try:
                urllib.request.urlopen(url, timeout=2).read()
                break
            except OSError:
                if proc.poll() is not None:
                    raise SystemExit("optune app exited") from None
                time.sleep(0.05)
        print(f"start-up (process start to the page tuned and served): "
              f"{time.perf_counter() - t0:.2f} s")
        http = _http(url, args.moves)
        print(f"knob re-tune over HTTP: median {statistics.median(http):.3f} s, "
              f"max {max(http):.3f} s ({len(http)} moves)")
        shown = _browser(url, args.moves)
        if shown:
            print(f"knob release to the new M_s on screen (Chromium): median "
                  f"{statistics.median(shown):.3f} s, max {max(shown):.3f} s "
                  f"({len(shown)} moves)")
    finally:
        proc.terminate()
        proc.wait(10)
    print(f"cores: {os.cpu_count()}, load average {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
