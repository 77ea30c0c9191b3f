"""The server under bad requests (issue 23): malformed JSON, huge numbers, NaN, wrong
types, a 50 MB upload, a binary file as CSV, an unknown session. Each gets an error
message (never a traceback), the server keeps serving, and nothing is written outside
its temporary folder (the server runs with TMPDIR set to a folder of the test's)."""

from __future__ import annotations

import base64
import json
import os
import random
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[2]
UPDATE = "/_dash-update-component"


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory, server_class: Any) -> Iterator[Any]:
    tmp = tmp_path_factory.mktemp("server-tmp")
    old = os.environ.get("TMPDIR")
    os.environ["TMPDIR"] = str(tmp)
    try:
        srv = server_class()   # no config: starts without a tune
    finally:
        if old is None:
            del os.environ["TMPDIR"]
        else:
            os.environ["TMPDIR"] = old
    srv.tmp = tmp
    yield srv
    srv.stop()


def _sid(server: Any) -> str:
    """A new session: the id the layout carries (as a page load makes one)."""
    def walk(node: Any) -> Iterator[Any]:
        if isinstance(node, Mapping):
            yield node
            for v in node.values():
                yield from walk(v)
        elif isinstance(node, list):
            for v in node:
                yield from walk(v)

    layout = server.get_json("/_dash-layout")
    (sid,) = [n["props"]["data"] for n in walk(layout)
              if n.get("props", {}).get("id") == "sid"]
    return sid


def _main(values: Mapping[str, Any], sid: Any, trigger: str = "tune-btn.n_clicks") -> bytes:
    """The body the page posts for its main callback (the Tune button)."""
    from optune.app.page import main_request

    return main_request(values, sid, trigger=trigger)


def _upload(contents: str, filename: str, sid: Any) -> bytes:
    outs = ["upload-status.children", "col-time.options", "col-input.options",
            "col-output.options", "col-time.value", "col-input.value", "col-output.value"]
    body = {"output": ".." + "...".join(outs) + "..",
            "outputs": [{"id": o.split(".")[0], "property": o.split(".")[1]} for o in outs],
            "inputs": [{"id": "upload", "property": "contents", "value": contents}],
            "changedPropIds": ["upload.contents"], "parsedChangedPropsIds": ["upload.contents"],
            "state": [{"id": "upload", "property": "filename", "value": filename},
                      {"id": "sid", "property": "data", "value": sid}]}
    return json.dumps(body).encode()


PAPER = {"plant.type": "foptd", "plant.gain": "1", "plant.time_constant": "1",
         "plant.delay": "0.3", "controller.type": "pid",
         "controller.derivative_filter": "0.01", "objective.criterion": "itae",
         "objective.horizon": "10", "constraints.max_overshoot_pct": "0"}


def _messages(raw: bytes) -> str:
    """Every text the response sets (the field errors and the form's error line), a line
    each."""
    return "\n".join(_texts(raw))


def _texts(raw: bytes) -> list[str]:
    """Every non-empty text the response sets."""
    resp = json.loads(raw)["response"]
    texts = []
    for comp in resp.values():
        for key in ("children",):
            v = comp.get(key)
            if isinstance(v, str):
                texts.append(v)
            elif isinstance(v, list):
                texts += [x for x in v if isinstance(x, str) and x]
    return [t for t in texts if t]


def _serving(server: Any) -> None:
    assert server.alive()
    assert server.get_json("/_dash-dependencies")   # still answering


@pytest.mark.parametrize("body", [b"{bad", b"", b"[]", b"null", b'{"output": 3}',
                                  b'{"output": "..x..", "outputs": [], "inputs": []}',
                                  "\udcff".encode("utf-8", "surrogatepass"), b"\x00" * 1000])
def test_malformed_requests_get_an_error_message(server: Any, body: bytes) -> None:
    status, raw = server.post(UPDATE, body)
    assert 400 <= status < 600
    assert b"Traceback" not in raw
    assert json.loads(raw)["error"]
    _serving(server)


@pytest.mark.parametrize("path, value, expected", [
    ("plant.delay", ".nan", "plant.delay: must be a finite number, got nan"),
    ("plant.delay", "1e400", "plant.delay: must be a finite number, got inf"),
    ("objective.horizon", "1e300", "objective.horizon:"),
    ("plant.time_constant", "-5", "plant.time_constant: must be > 0"),
    ("constraints.max_sensitivity", "[1, 2]", "constraints.max_sensitivity:"),
    ("controller.type", "pidd", "controller.type:"),
    ("plant.delay", "x" * 100_000, "plant.delay:"),
    ("plant.delay", "{a: [1", "--set: VALUE must be a YAML scalar or flow value"),
])
def test_bad_values_get_the_one_line_message(server: Any, path: str, value: str,
                                             expected: str) -> None:
    sid = _sid(server)
    status, raw = server.post(UPDATE, _main({**PAPER, path: value}, sid))
    assert status == 200
    text = _messages(raw)
    assert expected in text and "Traceback" not in text
    assert "\n" not in text.strip()          # one line
    _serving(server)


def test_nan_and_wrong_types_in_the_json_itself(server: Any) -> None:
    sid = _sid(server)
    for value in (float("nan"), float("inf"), 1e308, -0.0, [1, 2], {"a": 1}, True, None):
        status, raw = server.post(UPDATE, _main({**PAPER, "plant.delay": value}, sid))
        assert status in (200, 204, 400), raw[:200]
        assert b"Traceback" not in raw
    _serving(server)


def test_an_unknown_session_is_told_to_reload(server: Any) -> None:
    status, raw = server.post(UPDATE, _main(PAPER, "no-such-session"))
    assert status == 200 and "session: unknown or expired; reload the page" in _messages(raw)
    status, raw = server.post(UPDATE, _main(PAPER, 12345))
    assert status == 200 and "session:" in _messages(raw)


def test_a_good_request_still_tunes(server: Any) -> None:
    sid = _sid(server)
    status, raw = server.post(UPDATE, _main(PAPER, sid))
    assert status == 200
    resp = json.loads(raw)["response"]
    assert resp["verdict"]["children"] == "VERIFIED"
    assert resp["gain-kp"]["children"].startswith("2.598")


def test_a_50_mb_upload_is_refused_with_the_limit(server: Any) -> None:
    sid = _sid(server)
    big = "data:text/csv;base64," + base64.b64encode(b"t,u,y\n" + b"1,2,3\n" * 9_000_000).decode()
    assert len(big) > 50e6
    status, raw = server.post(UPDATE, _upload(big, "big.csv", sid))
    assert status == 413
    assert "request too large: the limit is 10 MB" in json.loads(raw)["error"]
    _serving(server)


def test_uploads_stay_in_the_temporary_folder(server: Any) -> None:
    sid = _sid(server)
    rng = random.Random(1)
    binary = bytes(rng.randrange(256) for _ in range(20_000))
    cases = [
        (binary, "data.csv", "not a CSV/TSV text file (binary data)"),
        (b"\xff\xfe\x00garbage", "x.csv", "not a CSV/TSV text file"),
        ("é".encode("latin-1") * 50 + b"\n1,2", "latin.csv", "not a UTF-8 text file"),
        (b"time,heater,temperature\n0,0,1\n", "../../../escape.csv", "read 3 columns"),
        (b"", "empty.csv", "empty; expected a header row"),
    ]
    for data, name, expected in cases:
        url = "data:text/csv;base64," + base64.b64encode(data).decode()
        status, raw = server.post(UPDATE, _upload(url, name, sid))
        assert status == 200
        assert expected in _messages(raw), _messages(raw)
    for url in ("not a data url", "data:text/csv,plain", "data:text/csv;base64,***"):
        status, raw = server.post(UPDATE, _upload(url, "x.csv", sid))
        assert status == 200 and "upload:" in _messages(raw)
    written = sorted(p.relative_to(server.tmp).as_posix() for p in server.tmp.rglob("*")
                     if p.is_file())
    assert written and all(w.startswith("optune-app-") and w.endswith("/upload.csv")
                           for w in written), written
    assert not (ROOT / "escape.csv").exists() and not Path("/escape.csv").exists()
    _serving(server)


def test_random_values_in_random_fields(server: Any) -> None:
    """30 requests with random texts in random fields: each an answer (gains or a
    message), never a traceback; the server keeps serving."""
    from optune.app.form import FORM

    rng = random.Random(23)
    texts = ["-1", "0", "1e9", "-1e-300", ".inf", "-.inf", ".nan", "null", "[]", "{}",
             "[1, 2, 3]", "abc", "'", "\x00", "1" * 400, "{n: -1}", "[.nan, 1]", "true"]
    sid = _sid(server)
    for _ in range(30):
        values = dict(PAPER)
        for f in rng.sample(FORM, 3):
            values[f.path] = rng.choice(texts)
        status, raw = server.post(UPDATE, _main(values, sid))
        assert status == 200, raw[:300]
        texts = _texts(raw)
        assert texts, raw[:300]
        for text in texts:
            assert "Traceback" not in text and "\n" not in text, text
            if "internal error" in text:   # the core's bugs, one line (test_core_bugs)
                assert text.startswith("internal error: "), text
    _serving(server)


@pytest.mark.parametrize("path, value", [("controller.setpoint_weights.b", "1" * 400),
                                         ("plant.gain", "1e308")])
def test_numbers_beyond_the_floats_get_the_fields_message(server: Any, path: str,
                                                          value: str) -> None:
    """A 400-digit weight (was an OverflowError) and a gain of 1e308 (validated, then a
    ValueError in the tuner) are refused beside their field."""
    sid = _sid(server)
    status, raw = server.post(UPDATE, _main({**PAPER, path: value}, sid))
    assert status == 200
    text = _messages(raw)
    assert text.startswith(path) and "internal error" not in text, text


@pytest.mark.parametrize("path", [
    "/_dash-component-suites/dash/..%2f..%2f..%2f..%2fetc%2fpasswd",
    "/_dash-component-suites/dash/../../../../etc/passwd",
    "/_dash-component-suites/optune/cli.py", "/_dash-component-suites/dash/__init__.py",
    "/assets/../../../../etc/passwd", "/assets/..%2f..%2f..%2fetc%2fpasswd",
    "/%2e%2e/%2e%2e/etc/passwd", "/_dash-layout/../../etc/passwd",
])
def test_no_endpoint_reads_an_arbitrary_path(server: Any, path: str) -> None:
    """Only the packages' registered scripts are served; any other path is the page or
    an error, never a file's content."""
    import http.client

    conn = http.client.HTTPConnection("127.0.0.1", server.port, timeout=30)
    conn.request("GET", path)   # sent as written: no client-side normalisation
    resp = conn.getresponse()
    body = resp.read()
    conn.close()
    assert b"root:" not in body and b"def main(" not in body and b"__version__" not in body
    assert resp.status in (200, 400, 404)
    if resp.status == 200:   # the page's catch-all route: the app's HTML
        assert body.startswith(b"<!DOCTYPE html>")
    else:
        assert json.loads(body)["error"]
    _serving(server)
