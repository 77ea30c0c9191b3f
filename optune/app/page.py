"""The page of ``optune app``: the Dash layout and its callbacks.

One page per browser session (a session id made when the page is served); its state is
a :class:`~optune.app.session.Session` on the server. The form's fields are
:data:`optune.app.form.FORM`; the results are optune's own text (the CLI's summary, the
faceplate forms) and Plotly figures of optune's responses. Every callback catches
optune's errors and shows their one-line message; an unexpected error is shown as one
line too (``internal error: ...``), never as a traceback.
"""

from __future__ import annotations

import base64
import threading
import time
import uuid
from collections import OrderedDict
from collections.abc import Callable, Mapping
from typing import Any

from dash import ALL, Dash, Input, Output, State, ctx, dcc, html, no_update

from ..errors import ConfigError, DataError, InfeasibleSpecError, ParameterError, SolverError
from ..io.config import parse_config
from ..io.measurements import read_header
from .figures import (
    bode_plot,
    empty_plot,
    envelope_plot,
    fit_plot,
    nyquist_plot,
    step_plot,
    tradeoff_plot,
)
from .form import FORM, SECTIONS, FormField, check_form, field_of_message, form_values
from .jobs import Job
from .session import (
    KNOB_STEPS,
    Design,
    Session,
    config_yaml,
    knob_of_ms,
    ms_of_knob,
    verdict_word,
)

__all__ = ["UPLOAD_LIMIT", "MAX_SESSIONS", "Sessions", "build_app", "main_request"]

#: The largest file the page uploads, bytes (the request limit of the server is larger:
#: the upload travels base64-encoded).
UPLOAD_LIMIT: int = 7 * 1024 * 1024
#: Sessions kept on the server (the oldest is dropped beyond it).
MAX_SESSIONS: int = 8
#: optune's errors: their message is shown as it is (anything else is a bug: shown as
#: ``internal error: <type>: <message>``, one line, as the CLI says it).
_USER_ERRORS = (ConfigError, ParameterError, DataError, InfeasibleSpecError, SolverError)
_PATHS = [f.path for f in FORM]


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    if isinstance(exc, _USER_ERRORS):
        return text
    return f"internal error: {type(exc).__name__}: {text}"


class Sessions:
    """The server's sessions by id; the first page served gets the start-up session (its
    solvers warm), later ones a fresh session with the start-up design."""

    def __init__(self, first: Session) -> None:
        self._first: Session | None = first
        self._initial = first.design
        self._held: OrderedDict[str, Session] = OrderedDict()
        self._lock = threading.Lock()

    def new(self) -> str:
        sid = uuid.uuid4().hex
        with self._lock:
            if self._first is not None:
                s, self._first = self._first, None
            else:
                s = Session()
                s.design = self._initial
            self._held[sid] = s
            while len(self._held) > MAX_SESSIONS:
                self._held.popitem(last=False)
        return sid

    def get(self, sid: Any) -> Session:
        with self._lock:
            if not isinstance(sid, str) or sid not in self._held:
                raise ParameterError("session: unknown or expired; reload the page")
            return self._held[sid]


# ============================================================================ layout
def _input(f: FormField, value: str) -> Any:
    ident = {"type": "field", "path": f.path}
    if f.choices:
        return dcc.Dropdown(id=ident, options=list(f.choices), value=value or None,
                            clearable=not f.path.endswith("type"), className="dd")
    return dcc.Input(id=ident, type="text", value=value, debounce=True, className="txt")


def _form(values: Mapping[str, str]) -> list[Any]:
    kind = values.get("plant.type", "foptd") or "foptd"
    out: list[Any] = []
    for key, heading in SECTIONS:
        rows = []
        for f in FORM:
            if f.section != key:
                continue
            rows.append(html.Div(
                [html.Label(f.label, htmlFor=f.dom_id, className="lbl"),
                 _input(f, values.get(f.path, "")),
                 html.Div("", id={"type": "ferr", "path": f.path}, className="ferr")],
                id={"type": "frow", "path": f.path}, className="frow",
                style=None if f.applies(kind) else {"display": "none"}))
        out.append(html.Details([html.Summary(heading), *rows],
                                open=key in ("plant", "controller", "objective",
                                             "constraints")))
    return out


_CSS = """
body{font-family:system-ui,sans-serif;margin:0;background:#fafafa;color:#222}
.top{display:flex;gap:1.5em;align-items:center;padding:.6em 1em;background:#fff;
 border-bottom:1px solid #ddd;flex-wrap:wrap}
.verdict{font-weight:700;padding:.2em .6em;border-radius:4px}
.VERIFIED{background:#d9f2d9;color:#185c18}.UNVERIFIED{background:#fbd9d9;color:#8a1010}
.gain{font-family:monospace;font-size:1.1em}
.main{display:grid;grid-template-columns:minmax(300px,380px) 1fr;gap:1em;padding:1em}
.frow{display:grid;grid-template-columns:11em 1fr;gap:.2em .5em;margin:.25em 0}
.ferr{grid-column:1/3;color:#b00;font-size:.85em}
.txt{width:100%;box-sizing:border-box}
pre{background:#fff;border:1px solid #ddd;padding:.6em;overflow-x:auto;font-size:12px}
details{background:#fff;border:1px solid #ddd;margin-bottom:.5em;padding:.3em .6em}
summary{font-weight:600;cursor:pointer}
.err{color:#b00}.busy{color:#555}
button{margin:.2em .3em .2em 0}
"""


def _index(title: str) -> str:
    return ("<!DOCTYPE html><html><head>{%metas%}<title>" + title + "</title>{%favicon%}"
            "{%css%}<style>" + _CSS + "</style></head><body>{%app_entry%}<footer>"
            "{%config%}{%scripts%}{%renderer%}</footer></body></html>")


def _results(design: Design | None, *, frequency: bool = True) -> dict[str, Any]:
    """The result's outputs (verdict, gains, text, figures) of ``design`` (``frequency``:
    with Bode and Nyquist)."""
    if design is None:
        blank = empty_plot("no design yet: enter a plant and press Tune")
        return {"verdict": "", "verdict_class": "verdict", "kp": "", "ki": "", "kd": "",
                "ms": "", "summary": "", "faceplate": "", "step": blank, "bode": blank,
                "nyquist": blank, "seconds": "", "envelope": blank,
                "envelope_style": {"display": "none"}}
    r = design.result
    g = design.gains()
    word = verdict_word(r)
    spec = r.spec
    from ..spec import TIME_UNITS

    return {
        "verdict": word, "verdict_class": f"verdict {word}",
        "kp": g["kp"], "ki": g["ki"], "kd": g.get("kd", "0"),
        "ms": f"{design.ms():.4f}",
        "summary": design.summary(), "faceplate": "\n".join(design.faceplate()),
        "step": step_plot(design.responses, time_unit=spec.time_unit,
                          scale=TIME_UNITS[spec.time_unit]),
        **({"bode": bode_plot(design.loops),
            "nyquist": nyquist_plot(design.loops, spec.constraints.max_sensitivity),
            "envelope": envelope_plot(design.envelopes, time_unit=spec.time_unit,
                                      scale=TIME_UNITS[spec.time_unit])
            if design.envelopes else empty_plot(""),
            "envelope_style": None if design.envelopes else {"display": "none"}}
           if frequency else {}),
        "seconds": f"{'re-tuned (warm) ' if design.quick else 'tuned '}in "
                   f"{design.seconds:.2f} s",
    }


def _layout(sessions: Sessions) -> Callable[[], Any]:
    def layout() -> Any:
        sid = sessions.new()
        s = sessions.get(sid)
        d = s.design
        values = form_values(d.config) if d is not None else {"plant.type": "foptd"}
        res = _results(d)
        ms_limit = None if d is None else d.config.constraints.max_sensitivity
        knob = html.Div([
            html.Div(["fast ", html.Span(id="knob-label", children=_knob_text(ms_limit)),
                      " robust"]),
            dcc.Slider(id="knob", min=0, max=KNOB_STEPS, step=1, value=knob_of_ms(ms_limit),
                       updatemode="mouseup", marks={0: "fast", KNOB_STEPS: "robust"},
                       tooltip={"always_visible": False})])
        return html.Div([
            dcc.Store(id="sid", data=sid), dcc.Store(id="rev", data=0),
            dcc.Interval(id="job-poll", interval=500, disabled=True),
            dcc.Download(id="download"),
            html.Div(className="top", children=[
                html.B("optune app"),
                html.Span(res["verdict"], id="verdict", className=res["verdict_class"]),
                html.Span(["kp = ", html.Span(res["kp"], id="gain-kp", className="gain")]),
                html.Span(["ki = ", html.Span(res["ki"], id="gain-ki", className="gain")]),
                html.Span(["kd = ", html.Span(res["kd"], id="gain-kd", className="gain")]),
                html.Span(["M_s = ", html.Span(res["ms"], id="ms-value", className="gain")]),
                html.Span(res["seconds"], id="tune-seconds", className="busy"),
            ]),
            html.Div(className="main", children=[
                html.Div([
                    *_form(values),
                    html.Button("Tune", id="tune-btn"),
                    html.Button("Robust tune (background job)", id="robust-btn"),
                    html.Button("Cancel job", id="cancel-btn"),
                    html.Div("", id="form-error", className="err"),
                    html.Div("", id="job-status", className="busy"),
                    html.Details([
                        html.Summary("Step-test data (CSV/TSV upload, fit)"),
                        dcc.Upload(id="upload", max_size=UPLOAD_LIMIT, multiple=False,
                                   children=html.Div(["Drop or ", html.A("choose"),
                                                      " a CSV/TSV file (at most "
                                                      f"{UPLOAD_LIMIT // 2**20} MB)"]),
                                   style={"border": "1px dashed #888", "padding": "1em"}),
                        html.Div("", id="upload-status"),
                        html.Div([html.Label("time"), dcc.Dropdown(id="col-time"),
                                  html.Label("input"), dcc.Dropdown(id="col-input"),
                                  html.Label("output"), dcc.Dropdown(id="col-output"),
                                  html.Label("model"),
                                  dcc.Dropdown(id="fit-model", value="foptd",
                                               options=["foptd", "soptd", "iptd"],
                                               clearable=False)]),
                        html.Button("Fit", id="fit-btn"),
                        html.Button("Use the fit (its box as the uncertainty)",
                                    id="use-fit-btn"),
                        html.Pre("", id="fit-summary"),
                        dcc.Graph(id="fit-graph", figure=empty_plot("no fit yet")),
                    ], open=False),
                    html.H4("Export"),
                    html.Button("config.yaml", id="dl-config"),
                    html.Button("result.json", id="dl-json"),
                    html.Button("report.md", id="dl-report"),
                ]),
                html.Div([
                    knob,
                    dcc.Graph(id="tradeoff", figure=empty_plot("trade-off: sweeping ...")),
                    dcc.Graph(id="step", figure=res["step"]),
                    dcc.Graph(id="envelope", figure=res["envelope"],
                              style=res["envelope_style"]),
                    html.Pre(res["faceplate"], id="faceplate"),
                    html.Pre(res["summary"], id="summary"),
                    dcc.Graph(id="bode", figure=res["bode"]),
                    dcc.Graph(id="nyquist", figure=res["nyquist"]),
                ]),
            ]),
        ])
    return layout


def _knob_text(ms_limit: float | None) -> str:
    return "M_s limit: none" if ms_limit is None else f"M_s limit: {ms_limit:g}"


# ============================================================================ callbacks
_RESULT_OUTPUTS = [
    Output("verdict", "children"), Output("verdict", "className"),
    Output("gain-kp", "children"), Output("gain-ki", "children"),
    Output("gain-kd", "children"), Output("ms-value", "children"),
    Output("summary", "children"), Output("faceplate", "children"),
    Output("step", "figure"), Output("tune-seconds", "children"),
]
#: The outputs of a new design (Bode and Nyquist follow, :func:`build_app`'s ``loops``:
#: the step response is on screen first).
_RESULT_KEYS = ("verdict", "verdict_class", "kp", "ki", "kd", "ms", "summary", "faceplate",
                "step", "seconds")


def main_request(values: Mapping[str, Any], sid: Any, *, trigger: str = "tune-btn.n_clicks",
                 knob: float = 0.0, rev: int = 0) -> bytes:
    """The body the page posts to ``/_dash-update-component`` for its main callback
    (:func:`build_app`'s ``main``: the Tune button, the knob, the jobs), the form's fields
    at ``values`` (path -> text); for the tests and ``scripts/bench_app.py``, which drive
    the server without a browser."""
    import json

    pattern = '{"path":["ALL"],"type":"%s"}'
    results = [f"{o.component_id}.{o.component_property}" for o in _RESULT_OUTPUTS]
    singles = ["form-error.children", "knob.value", "knob-label.children"]
    tail = ["rev.data", "job-status.children", "job-poll.disabled"]
    output = "...".join(results + [pattern % "ferr" + ".children", *singles,
                                   pattern % "field" + ".value", *tail])

    def out(ident: str) -> dict[str, str]:
        i, _, prop = ident.partition(".")
        return {"id": i, "property": prop}

    def each(kind: str, prop: str) -> list[dict[str, Any]]:
        return [{"id": {"path": f.path, "type": kind}, "property": prop} for f in FORM]

    outputs: list[Any] = [out(r) for r in results]
    outputs += [each("ferr", "children"), *map(out, singles), each("field", "value"),
                *map(out, tail)]
    inputs = [{"id": "tune-btn", "property": "n_clicks", "value": 1},
              {"id": "knob", "property": "value", "value": knob},
              {"id": "job-poll", "property": "n_intervals"},
              {"id": "use-fit-btn", "property": "n_clicks"},
              {"id": "robust-btn", "property": "n_clicks"},
              {"id": "cancel-btn", "property": "n_clicks"}]
    state = [[{**f, "value": values.get(f["id"]["path"], "")} for f in each("field", "value")],
             {"id": "sid", "property": "data", "value": sid},
             {"id": "rev", "property": "data", "value": rev}]
    return json.dumps({"output": ".." + output + "..", "outputs": outputs, "inputs": inputs,
                       "changedPropIds": [trigger], "parsedChangedPropsIds": [trigger],
                       "state": state}).encode()


def _values(states: list[Any]) -> dict[str, str]:
    return {f.path: "" if v is None else str(v) for f, v in zip(FORM, states, strict=False)}


def build_app(sessions: Sessions, *, title: str = "optune app") -> Dash:
    """The Dash app of the page (its Flask server is ``app.server``)."""
    app = Dash(__name__, title=title, serve_locally=True, update_title="",
               suppress_callback_exceptions=False)
    app.index_string = _index(title)
    app.layout = _layout(sessions)

    @app.callback(Output({"type": "frow", "path": ALL}, "style"),
                  Input({"type": "field", "path": "plant.type"}, "value"))
    def show_plant_fields(kind: Any) -> list[Any]:
        k = kind if isinstance(kind, str) else "foptd"
        return [None if f.applies(k) else {"display": "none"} for f in FORM]

    @app.callback(
        *_RESULT_OUTPUTS,
        Output({"type": "ferr", "path": ALL}, "children"),
        Output("form-error", "children"),
        Output("knob", "value"), Output("knob-label", "children"),
        Output({"type": "field", "path": ALL}, "value"),
        Output("rev", "data"),
        Output("job-status", "children"),
        Output("job-poll", "disabled"),
        Input("tune-btn", "n_clicks"), Input("knob", "value"),
        Input("job-poll", "n_intervals"), Input("use-fit-btn", "n_clicks"),
        Input("robust-btn", "n_clicks"), Input("cancel-btn", "n_clicks"),
        State({"type": "field", "path": ALL}, "value"),
        State("sid", "data"), State("rev", "data"),
        prevent_initial_call=True)
    def main(_tune: Any, knob: Any, _poll: Any, _use: Any, _robust: Any, _cancel: Any,
             states: list[Any], sid: Any, rev: Any) -> tuple[Any, ...]:
        trigger = ctx.triggered_id
        n = len(FORM)
        keep = [no_update] * len(_RESULT_KEYS)
        errs: list[Any] = [""] * n
        values = _values(states)

        def answer(design: Design | None = None, *, message: str = "",
                   field_errors: Mapping[str, str] | None = None,
                   new_values: Mapping[str, str] | None = None, job: Any = no_update,
                   poll_off: Any = no_update, knob_pos: Any = no_update,
                   knob_text: Any = no_update) -> tuple[Any, ...]:
            if design is None:
                res = keep
            else:
                shown = _results(design, frequency=False)
                res = [shown[k] for k in _RESULT_KEYS]
            fe = list(errs)
            for path, msg in (field_errors or {}).items():
                if path in _PATHS:
                    fe[_PATHS.index(path)] = msg
                else:
                    message = msg
            if design is not None:
                ms_limit = design.config.constraints.max_sensitivity
                knob_pos = knob_of_ms(ms_limit) if knob_pos is no_update else knob_pos
                knob_text = _knob_text(ms_limit)
            # the fields given in new_values (the others as they are: no re-render)
            nv = new_values or {}
            vals = [no_update if f.path not in nv else
                    (nv[f.path] or None) if f.choices else nv[f.path] for f in FORM]
            new_rev = (rev or 0) + 1 if design is not None else no_update
            return (*res, fe, message, knob_pos, knob_text, vals, new_rev, job, poll_off)

        try:
            s = _session(sessions, sid)
            if trigger == "tune-btn":
                checked = check_form(values, _base(s))
                if checked.config is None:
                    return answer(field_errors=checked.errors)
                if not checked.config.spec().is_robust:
                    return answer(s.tune(checked.config))
                trigger = "robust-btn"   # a robust config: tuned as a background job
            if trigger == "knob":
                if s.design is None:
                    return answer(message="tune a design first")
                if s.design.config.spec().is_robust:
                    return answer(message="the knob re-tunes a nominal design; a robust "
                                  "one is a background job")
                pos = float(knob)
                ms_limit = ms_of_knob(pos)
                s.retune_ms(ms_limit)
                d = s.with_rules()
                return answer(d, new_values={"constraints.max_sensitivity": f"{ms_limit:g}"},
                              knob_pos=pos)
            if trigger == "use-fit-btn":
                if s.fit is None or s.fit.get("raw") is None:
                    return answer(message="no identified fit yet: upload a file and fit it")
                cfg = parse_config(s.fit["raw"])
                s.base = dict(s.fit["raw"])
                return answer(new_values={f.path: form_values(cfg).get(f.path, "")
                                          for f in FORM},
                              message="the fitted plant and its box are in the form: "
                                      "'Robust tune (background job)' tunes for the box")
            if trigger == "robust-btn":
                if s.job is not None and s.job.running:
                    return answer(message="a job is running: one job at a time (cancel it "
                                          "first)")
                checked = check_form(values, _base(s))
                if checked.config is None:
                    return answer(field_errors=checked.errors)
                s.job = Job("tune", "tune", checked.raw)
                s.job_config = checked.config
                return answer(job=f"job {s.job.state.id}: started", poll_off=False)
            if trigger == "cancel-btn":
                if s.job is None or not s.job.running:
                    return answer(message="no job is running")
                st = s.job.cancel()
                return answer(job=f"job {st.id}: cancelled after {st.seconds:.1f} s",
                              poll_off=True)
            if trigger == "job-poll":
                return _poll_job(s, answer)
        except Exception as exc:   # one line beside the form, never a traceback
            message = _one_line(exc)
            return answer(field_errors={field_of_message(message, _PATHS): message})
        return answer()

    @app.callback(Output("bode", "figure"), Output("nyquist", "figure"),
                  Output("envelope", "figure"), Output("envelope", "style"),
                  Input("rev", "data"), State("sid", "data"), prevent_initial_call=True)
    def loops(_rev: Any, sid: Any) -> tuple[Any, ...]:
        try:
            d = _session(sessions, sid).design
        except Exception:
            return no_update, no_update, no_update, no_update
        if d is None:
            return no_update, no_update, no_update, no_update
        res = _results(d, frequency=True)
        return res["bode"], res["nyquist"], res["envelope"], res["envelope_style"]

    @app.callback(Output("tradeoff", "figure"), Input("rev", "data"), State("sid", "data"))
    def tradeoff(_rev: Any, sid: Any) -> Any:
        try:
            s = _session(sessions, sid)
            d = s.design
            if d is None or d.config.spec().is_robust:
                return empty_plot("the trade-off curve is for a nominal design")
            key = _sweep_key(d)
            if s.tradeoff is None or s.sweep_key != key:
                s.sweep()
                s.sweep_key = key
            to = s.tradeoff
            assert to is not None
            return tradeoff_plot(to.ms, to.objective, to.criterion,
                                 current=(d.ms(), float(d.result.objective_exact)))
        except Exception as exc:
            return empty_plot(_one_line(exc))

    @app.callback(Output("upload-status", "children"), Output("col-time", "options"),
                  Output("col-input", "options"), Output("col-output", "options"),
                  Output("col-time", "value"), Output("col-input", "value"),
                  Output("col-output", "value"),
                  Input("upload", "contents"), State("upload", "filename"),
                  State("sid", "data"), prevent_initial_call=True)
    def upload(contents: Any, filename: Any, sid: Any) -> tuple[Any, ...]:
        none: tuple[Any, ...] = ([], [], [], None, None, None)
        try:
            s = _session(sessions, sid)
            path = _save_upload(s, contents, filename)
            header = read_header(path)
            pick = (header + [None, None, None])[:3]
            s.upload = path
            return (f"read {len(header)} columns from {_plain_name(filename)}", header,
                    header, header, *pick)
        except Exception as exc:
            return (_one_line(exc), *none)

    @app.callback(Output("fit-summary", "children"), Output("fit-graph", "figure"),
                  Output("job-status", "children", allow_duplicate=True),
                  Output("job-poll", "disabled", allow_duplicate=True),
                  Input("fit-btn", "n_clicks"),
                  State("col-time", "value"), State("col-input", "value"),
                  State("col-output", "value"), State("fit-model", "value"),
                  State("sid", "data"), prevent_initial_call=True)
    def fit(_n: Any, ct: Any, ci: Any, co: Any, model: Any, sid: Any) -> tuple[Any, ...]:
        try:
            s = _session(sessions, sid)
            if s.upload is None:
                return "upload a step-test file first", no_update, no_update, no_update
            if s.job is not None and s.job.running:
                return ("a job is running: one job at a time (cancel it first)", no_update,
                        no_update, no_update)
            if model not in ("foptd", "soptd", "iptd"):
                return f"model: foptd, soptd or iptd, got {model!r}", no_update, no_update, \
                    no_update
            cols = {"time": ct, "input": ci, "output": co}
            bad = [k for k, v in cols.items() if not isinstance(v, str) or not v]
            if bad:
                return f"pick the {', '.join(bad)} column(s)", no_update, no_update, no_update
            s.job = Job("fit", "fit", str(s.upload), cols, model)
            return "fitting ...", no_update, f"job {s.job.state.id}: fitting", False
        except Exception as exc:
            return _one_line(exc), no_update, no_update, no_update

    @app.callback(Output("fit-summary", "children", allow_duplicate=True),
                  Output("fit-graph", "figure", allow_duplicate=True),
                  Input("job-status", "children"), State("sid", "data"),
                  prevent_initial_call=True)
    def fit_result(_status: Any, sid: Any) -> tuple[Any, Any]:
        try:
            s = _session(sessions, sid)
        except Exception:
            return no_update, no_update
        f = s.fit
        if f is None or s.fit_shown is f:
            return no_update, no_update
        s.fit_shown = f
        text = f["summary"]
        if not f["identified"]:
            text += "\nNOT IDENTIFIED: no config made; repeat the test longer or fit " \
                    "another model"
        return text, fit_plot(f, (f["columns"]["output"], f["columns"]["input"]))

    @app.callback(Output("download", "data"),
                  Output("form-error", "children", allow_duplicate=True),
                  Input("dl-config", "n_clicks"), Input("dl-json", "n_clicks"),
                  Input("dl-report", "n_clicks"), State("sid", "data"),
                  prevent_initial_call=True)
    def download(_a: Any, _b: Any, _c: Any, sid: Any) -> Any:
        try:
            s = _session(sessions, sid)
            d = s.design
            if d is None:
                return no_update, "nothing to export yet: tune a design first"
            which = ctx.triggered_id
            if which == "dl-config":
                return {"content": config_yaml(d.config), "filename": "config.yaml"}, ""
            if which == "dl-json":
                return {"content": d.result_json(), "filename": "result.json"}, ""
            return {"content": d.report_md(), "filename": "report.md"}, ""
        except Exception as exc:
            return no_update, _one_line(exc)

    return app


def _session(sessions: Sessions, sid: Any) -> Session:
    return sessions.get(sid)


def _base(s: Session) -> Mapping[str, Any]:
    """The keys the form has no field for: from the last fit taken over, else the
    design's config."""
    if s.base is not None:
        return s.base
    return {} if s.design is None else (s.design.config.raw or s.design.config.to_dict())


def _sweep_key(d: Design) -> str:
    data = d.config.to_dict()
    data["constraints"] = {k: v for k, v in data["constraints"].items()
                           if k != "max_sensitivity"}
    return repr(data)


def _poll_job(s: Session, answer: Callable[..., tuple[Any, ...]]) -> tuple[Any, ...]:
    job = s.job
    if job is None or s.job_taken == job.state.id:
        return answer(poll_off=True)   # a late tick: the job's end is already shown
    st = job.poll()
    last = st.messages[-1] if st.messages else "starting"
    if st.status == "running":
        return answer(job=f"job {st.id} ({st.kind}, "
                          f"{_elapsed(st)}): {last}")
    if st.status != "running":
        s.job_taken = st.id
    if st.status == "failed":
        return answer(job=f"job {st.id}: failed: {st.error}", poll_off=True,
                      message=st.error or "")
    if st.status == "cancelled":
        return answer(job=f"job {st.id}: cancelled", poll_off=True)
    if st.kind == "fit":
        s.fit = st.result
        verdict = "identified" if st.result["identified"] else "NOT IDENTIFIED"
        return answer(job=f"job {st.id}: fit done in {st.seconds:.1f} s ({verdict})",
                      poll_off=True)
    if s.job_config is None:
        return answer(job=f"job {st.id}: done, but its config is gone", poll_off=True)
    design = s.adopt(s.job_config, st.result, st.seconds)
    return answer(design, job=f"job {st.id}: tuned in {st.seconds:.1f} s", poll_off=True)


def _elapsed(st: Any) -> str:
    return f"{time.perf_counter() - st.started:.0f} s"


def _plain_name(filename: Any) -> str:
    return str(filename).replace("/", "_").replace("\\", "_")[:80] if filename else "upload"


def _save_upload(s: Session, contents: Any, filename: Any) -> str:
    """Write an upload (a data URL) into the session's temporary folder under a fixed
    name (the client's file name is never used as a path); its path."""
    if not isinstance(contents, str) or "," not in contents:
        raise DataError("upload: expected a file (a base64 data URL)")
    head, _, data = contents.partition(",")
    if ";base64" not in head:
        raise DataError("upload: expected a base64 data URL")
    try:
        raw = base64.b64decode(data, validate=True)
    except (ValueError, TypeError):
        raise DataError("upload: not valid base64") from None
    if len(raw) > UPLOAD_LIMIT:
        raise DataError(f"upload: {len(raw)} bytes, above the limit of {UPLOAD_LIMIT} bytes "
                        f"({UPLOAD_LIMIT // 2**20} MB)")
    if b"\x00" in raw[:4096]:
        raise DataError(f"{_plain_name(filename)}: not a CSV/TSV text file (binary data)")
    suffix = ".tsv" if str(filename).lower().endswith(".tsv") else ".csv"
    path = s.folder / f"upload{suffix}"
    path.write_bytes(raw)
    return str(path)
