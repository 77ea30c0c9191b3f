"""The server of ``optune app``: the start-up tune, the Flask/Dash app, the bind address.

Security (issue 23): the server binds 127.0.0.1 unless told otherwise (``--host
0.0.0.0`` is warned about by the CLI); a request body is limited to
:data:`REQUEST_LIMIT` (10 MB: an upload of at most
:data:`optune.app.page.UPLOAD_LIMIT` = 7 MB, base64-encoded), larger ones get a 413 and a
one-line message; uploads are written only into the session's temporary folder, under a
fixed name; no endpoint takes a path. Every error a request causes is answered with a
one-line message (JSON ``{"error": ...}``), never a traceback, and the server keeps
serving. Every script and style is served from the installed packages (Dash's
``serve_locally``): the page works offline.
"""

from __future__ import annotations

import os
import sys
import threading
import webbrowser
from collections.abc import Callable
from pathlib import Path
from typing import Any

from flask import jsonify
from werkzeug.exceptions import HTTPException
from werkzeug.serving import make_server

from ..io.config import load_config
from .page import Sessions, build_app
from .session import Session

__all__ = ["REQUEST_LIMIT", "create_app", "serve"]

#: The largest request body, bytes.
REQUEST_LIMIT: int = 10 * 1024 * 1024


def create_app(config: str | os.PathLike[str] | None = None,
               say: Callable[[str], None] = lambda _m: None) -> Any:
    """The Dash app; with ``config`` (a YAML file, read and checked as ``optune tune``
    reads it) the page opens with it loaded and tuned.

    Raises
    ------
    ConfigError
        If the config is not valid (the CLI's one-line message).
    """
    session = Session()
    title = "optune app"
    if config is not None:
        cfg = load_config(config)
        from ..analysis import check_spec_work

        check_spec_work(cfg.plant, cfg.spec())
        title = f"optune app: {cfg.name or Path(config).stem}"
        robust = " (robust: this takes a while)" if cfg.spec().is_robust else ""
        say(f"tuning {cfg.name or Path(config).stem}: {cfg.plant.describe()}{robust}")
        session.tune(cfg)
    app = build_app(Sessions(session), title=title)
    server = app.server
    server.config["MAX_CONTENT_LENGTH"] = REQUEST_LIMIT

    @server.errorhandler(HTTPException)
    def http_error(exc: HTTPException) -> Any:
        text = " ".join(str(exc.description or exc.name).split())
        if exc.code == 413:
            text = (f"request too large: the limit is {REQUEST_LIMIT // 2**20} MB (uploads "
                    "at most 7 MB)")
        return jsonify(error=text), exc.code

    @server.errorhandler(Exception)
    def any_error(exc: Exception) -> Any:   # a malformed request Dash did not expect
        return jsonify(error=" ".join(f"bad request: {type(exc).__name__}: {exc}".split())
                       [:300]), 400

    return app


def serve(app: Any, *, host: str = "127.0.0.1", port: int = 8050, open_browser: bool = True,
          say: Callable[[str], None] = lambda _m: None, log_requests: bool = False) -> None:
    """Serve ``app`` until interrupted (threads: a long callback never blocks another);
    ``log_requests``: werkzeug's line per request on stderr (by default its warnings and
    errors only: the page posts a request per knob move and poll)."""
    import logging

    logging.getLogger("werkzeug").setLevel(logging.INFO if log_requests else logging.WARNING)
    httpd = make_server(host, port, app.server, threaded=True)
    url = f"http://{'127.0.0.1' if host in ('0.0.0.0', '::') else host}:{httpd.port}/"
    say(f"serving on {url} (Ctrl-C stops)")
    sys.stdout.flush()
    if open_browser:
        threading.Timer(0.5, webbrowser.open, args=(url,)).start()
    try:
        httpd.serve_forever()
    finally:
        httpd.server_close()
