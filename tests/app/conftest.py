"""Fixtures of the app's tests: a real ``optune app`` server (a subprocess of this tree's
CLI, one per test module) and a real browser (Debian's Chromium driven by Playwright,
no browser download). A test that needs what is not installed is skipped, saying what
is missing and how to install it."""

from __future__ import annotations

import json
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[2]
CHROMIUM = os.environ.get("OPTUNE_CHROMIUM") or shutil.which("chromium") or \
    shutil.which("chromium-browser") or "/usr/bin/chromium"
BROWSER_ARGS = ["--headless", "--no-sandbox", "--disable-gpu",
                "--disable-background-networking", "--disable-component-update",
                "--disable-sync", "--no-first-run"]


def need_extra() -> None:
    from optune.app import missing_extra

    missing = missing_extra()
    if missing:
        pytest.skip(f"the app extra is not installed ({', '.join(missing)}): "
                    "pip install -e .[app]")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class Server:
    """``python -m optune.cli app --no-browser`` on a free port, from this tree."""

    def __init__(self, *args: str, timeout: float = 120.0) -> None:
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}/"
        self.log = tempfile.NamedTemporaryFile("w+", suffix=".log", delete=False)
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "optune.cli", "app", "--no-browser", "--port",
             str(self.port), *args], cwd=ROOT, stdout=self.log, stderr=subprocess.STDOUT)
        self.started = time.perf_counter()
        deadline = time.monotonic() + timeout
        while True:
            if self.proc.poll() is not None:
                raise RuntimeError(f"optune app exited ({self.proc.returncode}): "
                                   f"{Path(self.log.name).read_text()}")
            try:
                urllib.request.urlopen(self.url, timeout=2).read()
                break
            except OSError:
                if time.monotonic() > deadline:
                    self.stop()
                    raise RuntimeError("optune app did not start in time") from None
                time.sleep(0.1)
        self.startup = time.perf_counter() - self.started

    def alive(self) -> bool:
        return self.proc.poll() is None

    def post(self, path: str, body: bytes, content_type: str = "application/json"
             ) -> tuple[int, Any]:
        req = urllib.request.Request(self.url.rstrip("/") + path, data=body, method="POST",
                                     headers={"Content-Type": content_type})
        try:
            with urllib.request.urlopen(req, timeout=60) as resp:
                return resp.status, resp.read()
        except urllib.error.HTTPError as exc:
            return exc.code, exc.read()

    def get_json(self, path: str) -> Any:
        with urllib.request.urlopen(self.url.rstrip("/") + path, timeout=30) as resp:
            return json.loads(resp.read())

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
        self.log.close()


@pytest.fixture(scope="session")
def server_class() -> type[Server]:
    """:class:`Server`, for a module that starts its own (the extra checked)."""
    need_extra()
    return Server


@pytest.fixture(scope="module")
def paper_server() -> Iterator[Server]:
    need_extra()
    server = Server("--config", "configs/paper.yaml")
    yield server
    server.stop()


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    need_extra()
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        pytest.skip("Playwright is not installed: pip install -e .[test,app]")
    if not os.path.exists(CHROMIUM):
        pytest.skip(f"no Chromium at {CHROMIUM}: apt-get install -y chromium "
                    "(.ci/run installs it)")
    with sync_playwright() as p:   # launch(): a fresh temporary profile each time
        b = p.chromium.launch(executable_path=CHROMIUM, args=BROWSER_ARGS)
        yield b
        b.close()
