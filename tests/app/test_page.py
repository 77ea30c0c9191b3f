"""The page in a real browser (issue 23): Debian's Chromium driven by Playwright against
``optune app --config configs/paper.yaml`` (one server for the module).

The reference gains are the library's own tune of the same config (``optune.tune``,
another process) and, for the paper, the paper's values (kp 2.598, ki 2.308,
kd 0.2870); the page must show them to 4 digits."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

from optune.io.config import load_config
from optune.tuning import tune

ROOT = Path(__file__).resolve().parents[2]


def _gains(page: Any) -> tuple[float, float, float]:
    return tuple(float(page.inner_text(f"#gain-{k}")) for k in ("kp", "ki", "kd"))  # type: ignore[return-value]


def _reference(*overrides: str) -> tuple[float, float, float]:
    r = tune(*_plant_spec(*overrides))
    return r.pid.kp, r.pid.ki, r.pid.kd


def _plant_spec(*overrides: str) -> tuple[Any, Any]:
    cfg = load_config(ROOT / "configs" / "paper.yaml", list(overrides))
    return cfg.plant, cfg.spec()


def _close(a: tuple[float, ...], b: tuple[float, ...], rel: float = 5e-4) -> bool:
    return all(abs(x - y) <= rel * max(abs(y), 1e-9) for x, y in zip(a, b, strict=True))


@pytest.fixture(scope="module")
def page(browser: Any, paper_server: Any) -> Any:
    ctx = browser.new_context(viewport={"width": 1400, "height": 1000},
                              accept_downloads=True)
    pg = ctx.new_page()
    pg.outside = []
    pg.on("request", lambda r: None if r.url.startswith(paper_server.url)
          else pg.outside.append(r.url))
    pg.goto(paper_server.url)
    pg.wait_for_selector("#gain-kp")
    yield pg
    ctx.close()


def _field(page: Any, path: str) -> Any:
    return page.locator(f'[id=\'{{"path":"{path}","type":"field"}}\']')


def _error(page: Any, path: str) -> Any:
    return page.locator(f'[id=\'{{"path":"{path}","type":"ferr"}}\']')


def _set(page: Any, path: str, text: str) -> None:
    box = _field(page, path)
    box.fill(text)
    box.press("Tab")   # debounce: the value is sent on blur


def _wait_text(page: Any, selector: str, changed_from: str, timeout: float = 30.0) -> str:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        text = page.inner_text(selector)
        if text and text != changed_from:
            return text
        time.sleep(0.05)
    raise AssertionError(f"{selector} stayed {changed_from!r}")


def test_opens_tuned_with_the_paper_config(page: Any) -> None:
    assert page.inner_text("#verdict") == "VERIFIED"
    kp, ki, kd = _gains(page)
    assert (round(kp, 3), round(ki, 3), round(kd, 4)) == (2.598, 2.308, 0.2870)   # paper
    assert _close((kp, ki, kd), _reference())
    assert page.locator("#step .main-svg").count() > 0     # the responses are drawn
    assert page.locator("#bode .main-svg").count() > 0
    assert "comparison on the exact delay" in page.inner_text("#summary")
    assert "ideal (ISA)" in page.inner_text("#faceplate")
    assert not page.outside, f"requests left the machine: {page.outside[:3]}"


def test_a_bad_value_shows_the_clis_one_line_message(page: Any) -> None:
    before = _gains(page)
    _set(page, "plant.delay", "-1")
    page.click("#tune-btn")
    msg = _wait_text(page, '[id=\'{"path":"plant.delay","type":"ferr"}\']', "")
    assert msg == "plant.delay: must be >= 0, got -1"   # as `optune tune --set` says it
    cli = subprocess.run([sys.executable, "-m", "optune.cli", "validate",
                          "configs/paper.yaml", "--set", "plant.delay=-1"],
                         cwd=ROOT, capture_output=True, text=True)
    assert msg in cli.stderr and cli.returncode == 2
    assert _gains(page) == before and _field(page, "plant.delay").input_value() == "-1"


def test_a_new_delay_is_tuned_and_verified(page: Any) -> None:
    old = page.inner_text("#gain-kp")
    _set(page, "plant.delay", "0.5")
    page.click("#tune-btn")
    _wait_text(page, "#gain-kp", old)
    assert _error(page, "plant.delay").inner_text() == ""
    assert page.inner_text("#verdict") == "VERIFIED"
    assert _close(_gains(page), _reference("plant.delay=0.5"))


def _drag_knob(page: Any, fraction: float) -> None:
    """Drag the knob's thumb to ``fraction`` of its track with the mouse (released there)."""
    page.locator("#knob").scroll_into_view_if_needed()
    thumb = page.locator("#knob [role=slider]").bounding_box()
    track = page.locator("#knob .dash-slider-track").bounding_box()
    page.mouse.move(thumb["x"] + thumb["width"] / 2, thumb["y"] + thumb["height"] / 2)
    page.mouse.down()
    page.mouse.move(track["x"] + track["width"] * fraction, track["y"] + track["height"] / 2,
                    steps=8)
    page.mouse.up()


def test_the_knob_sets_the_ms_limit_and_retunes(page: Any) -> None:
    ms_before = page.inner_text("#ms-value")
    _drag_knob(page, 0.5)
    text = _wait_text(page, "#ms-value", ms_before)
    label = page.inner_text("#knob-label")
    limit = float(label.split("M_s limit: ")[1])
    pos = float(page.locator("#knob [role=slider]").get_attribute("aria-valuenow"))
    assert limit == pytest.approx(2.0 - 0.008 * pos)     # the documented mapping
    assert 1.4 < limit < 1.8
    assert float(text) <= limit + 1e-3 < float(ms_before)
    assert page.inner_text("#verdict") == "VERIFIED"
    assert _close(_gains(page), _reference("plant.delay=0.5",
                                           f"constraints.max_sensitivity={limit}"), rel=2e-3)
    assert _field(page, "constraints.max_sensitivity").input_value() == f"{limit:g}"


def test_the_downloaded_config_tunes_to_the_same_gains_with_the_cli(page: Any,
                                                                    tmp_path: Path) -> None:
    shown = _gains(page)
    with page.expect_download() as info:
        page.click("#dl-config")
    path = tmp_path / "config.yaml"
    info.value.save_as(path)
    out = subprocess.run([sys.executable, "-m", "optune.cli", "tune", str(path), "-q",
                          "--no-figures", "--out", str(tmp_path / "out")], cwd=ROOT,
                         capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    import json

    res = json.loads((tmp_path / "out" / "result.json").read_text())
    g = res["optimum"]["pid"] if "pid" in res["optimum"] else res["optimum"]
    assert _close((g["kp"], g["ki"], g["kd"]), shown, rel=2e-3)
    for name in ("dl-json", "dl-report"):
        with page.expect_download() as info:
            page.click(f"#{name}")
        assert info.value.suggested_filename in ("result.json", "report.md")


def _wait_job(page: Any, word: str, timeout: float) -> str:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        text = page.inner_text("#job-status")
        if word in text or "failed" in text:
            return text
        time.sleep(0.2)
    raise AssertionError(f"job status stayed {page.inner_text('#job-status')!r}")


def test_upload_fit_and_robust_tune(page: Any, tmp_path: Path) -> None:
    page.click("text=Step-test data (CSV/TSV upload, fit)")
    page.set_input_files("#upload input[type=file]", str(ROOT / "examples" / "thermal_lab.csv"))
    _wait_text(page, "#upload-status", "")
    assert "3 columns" in page.inner_text("#upload-status")
    page.click("#fit-btn")
    status = _wait_job(page, "fit done", 60)
    assert "identified" in status, status
    _wait_text(page, "#fit-summary", "fitting ...")
    fit = page.inner_text("#fit-summary")
    cli = subprocess.run([sys.executable, "-m", "optune.cli", "fit",
                          str(ROOT / "examples" / "thermal_lab.csv"), "--time", "time",
                          "--input", "heater", "--output", "temperature", "--out",
                          str(tmp_path / "fit")], cwd=ROOT, capture_output=True, text=True)
    assert fit.splitlines()[0] == cli.stdout.splitlines()[0]   # the CLI's fit line
    page.click("#use-fit-btn")
    page.wait_for_function("document.querySelector(\"[id='{\\\"path\\\":\\\"plant.uncertainty"
                           ".gain\\\",\\\"type\\\":\\\"field\\\"}']\").value !== ''")
    # a job can be cancelled, and the page keeps working
    page.click("#robust-btn")
    _wait_job(page, "started", 10)
    page.click("#robust-btn")          # one job at a time per session
    assert "one job at a time" in _wait_text(page, "#form-error", "")
    page.click("#cancel-btn")
    assert "cancelled" in _wait_job(page, "cancelled", 10)
    old = page.inner_text("#gain-kp")
    page.click("#robust-btn")
    status = _wait_job(page, "tuned in", 240)
    assert "tuned in" in status, status
    _wait_text(page, "#gain-kp", old)
    assert page.inner_text("#verdict") == "VERIFIED"
    assert "VERIFIED (robust)" in page.inner_text("#summary")
    page.wait_for_selector("#envelope .main-svg")    # the band over the set is drawn
    assert "band over" in page.inner_text("#envelope")
    with page.expect_download() as info:
        page.click("#dl-config")
    info.value.save_as(tmp_path / "config.yaml")
    pytest.robust_config = (tmp_path / "config.yaml").read_text(), _gains(page)


@pytest.mark.slow
def test_the_robust_config_tunes_to_the_same_gains_with_the_cli(tmp_path: Path) -> None:
    held = getattr(pytest, "robust_config", None)
    if held is None:
        pytest.skip("needs test_upload_fit_and_robust_tune first (same module)")
    text, shown = held
    (tmp_path / "config.yaml").write_text(text)
    out = subprocess.run([sys.executable, "-m", "optune.cli", "tune",
                          str(tmp_path / "config.yaml"), "-q", "--no-figures", "--out",
                          str(tmp_path / "out")], cwd=ROOT, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    line = next(ln for ln in out.stdout.splitlines() if ln.startswith("parallel:"))
    kp = float(line.split("kp = ")[1].split(",")[0])
    assert abs(kp - shown[0]) <= 2e-3 * shown[0]
