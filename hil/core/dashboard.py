"""The dashboard of a real-time run: a small HTTP server on 127.0.0.1 that serves the page (``hil/web``) and the
``LiveMonitor``'s samples as JSON; the page's controls POST overrides, sent on the bus as ``BENCH_Control``.

It runs in threads of the parent ``hil run`` process (never in a node), on the loopback address only, on a
free port. Routes: ``/`` the page, ``/static/NAME`` its files (the page's own and the vendored uPlot),
``/api/meta`` (run length, history length, the DBC's mode/status names, the controls' ranges),
``/api/samples?since=T`` (the kept cycles after T s, as columns, and the newest snapshot: ``now.overrides`` is
the override set on the bus, whoever sent it), ``/api/control``
(GET: the overrides in force; POST a JSON object: see ``hil.core.dashboard_controls``). A request whose
``Host`` is not the server's own loopback address is refused (403, a DNS-rebinding guard), and a POST that is
not ``application/json`` too (415: a cross-site form cannot send it without the browser asking first).
"""
from __future__ import annotations

import contextlib
import dataclasses
import importlib.resources
import json
import sys
import threading
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from urllib.parse import parse_qs, urlsplit

from hil.core.bus import open_bus
from hil.core.dashboard_controls import DashboardControls
from hil.core.live_monitor import LiveMonitor, LiveSample
from tcc_can.codec import Codec
from tcc_can.enums import ObserverStatus, TccMode

HOST = "127.0.0.1"  # loopback only, never 0.0.0.0
WEB_PACKAGE = "hil.web"
CONTENT_TYPES = {".html": "text/html; charset=utf-8", ".js": "text/javascript; charset=utf-8",
                 ".css": "text/css; charset=utf-8"}
SAMPLE_COLUMNS = tuple(field.name for field in dataclasses.fields(LiveSample))
MAX_BODY_BYTES = 4096


def web_files() -> dict[str, bytes]:
    """The page's files by name (``index.html``, ``dashboard.js``, ...), read once from the package data."""
    folder = importlib.resources.files(WEB_PACKAGE)
    return {entry.name: entry.read_bytes() for entry in folder.iterdir()
            if entry.is_file() and any(entry.name.endswith(suffix) for suffix in CONTENT_TYPES)}


def samples_payload(monitor: LiveMonitor, since_s: float | None) -> dict:
    """``/api/samples``: the cycles after ``since_s`` as columns (JSON null: not seen yet), ``last_t_s`` (the
    newest sample's time, or ``since_s`` when there is none: the next request's ``since``) and ``now`` (the
    monitor's snapshot: mode and status by name)."""
    samples = monitor.samples(since_s)
    columns = {name: [getattr(s, name) for s in samples] for name in SAMPLE_COLUMNS}
    now = dataclasses.asdict(monitor.snapshot())
    return {"columns": columns, "last_t_s": samples[-1].t_s if samples else since_s, "now": now}


def value_names(enum_type) -> dict[int, str]:
    return {int(member): member.name for member in enum_type}


class _Handler(BaseHTTPRequestHandler):
    server: DashboardServer  # the server that made it

    def log_message(self, format, *args):  # noqa: A002  # a quiet server: the run's console is the status line
        pass

    def _reply(self, status: int, body: bytes, content_type: str) -> None:
        self.send_response(status)
        self.send_header("Content-Type", content_type)
        self.send_header("Content-Length", str(len(body)))
        self.send_header("Cache-Control", "no-store")
        self.send_header("X-Content-Type-Options", "nosniff")
        self.end_headers()
        self.wfile.write(body)

    def _json(self, status: int, payload) -> None:
        self._reply(status, json.dumps(payload, allow_nan=False).encode(), "application/json")

    def _host_ok(self) -> bool:
        if self.headers.get("Host") in self.server.own_hosts:
            return True
        self._json(403, {"error": "unknown Host: the dashboard answers on its loopback address only"})
        return False

    def do_GET(self):  # noqa: N802  # http.server's name
        if not self._host_ok():
            return
        url = urlsplit(self.path)
        if url.path == "/":
            self._reply(200, self.server.files["index.html"], CONTENT_TYPES[".html"])
        elif url.path.startswith("/static/") and url.path[len("/static/"):] in self.server.files:
            name = url.path[len("/static/"):]
            self._reply(200, self.server.files[name], CONTENT_TYPES["." + name.rsplit(".", 1)[-1]])
        elif url.path == "/api/meta":
            self._json(200, self.server.meta())
        elif url.path == "/api/samples":
            since = parse_qs(url.query).get("since", [None])[0]
            try:
                since_s = None if since is None else float(since)
            except ValueError:
                self._json(400, {"error": f"since={since!r}: expected a time in s"})
                return
            self._json(200, samples_payload(self.server.monitor, since_s))
        elif url.path == "/api/control" and self.server.controls is not None:
            self._json(200, {"overrides": self.server.controls.overrides()})
        else:
            self._json(404, {"error": f"no such path: {url.path}"})

    def do_POST(self):  # noqa: N802
        if not self._host_ok():
            return
        if urlsplit(self.path).path != "/api/control" or self.server.controls is None:
            self._json(404, {"error": "no controls here" if self.server.controls is None else "no such path"})
            return
        if self.headers.get("Content-Type", "").split(";")[0].strip() != "application/json":
            self._json(415, {"error": "expected Content-Type: application/json"})
            return
        length = int(self.headers.get("Content-Length") or 0)
        if length > MAX_BODY_BYTES:
            self._json(413, {"error": "request too long"})
            return
        try:
            change = json.loads(self.rfile.read(length) or b"null")
            result = self.server.controls.apply(change)
        except ValueError as exc:  # bad JSON, an unknown field, a value outside the DBC's range
            self._json(400, {"error": str(exc)})
            return
        self._json(200, result)


class DashboardServer(ThreadingHTTPServer):
    """Serves one run's dashboard from a thread until ``stop()``. ``controls``: a ``DashboardControls`` (or None:
    the page shows its controls off and POSTs get 404). ``url``: ``http://127.0.0.1:PORT/``."""

    daemon_threads = True

    def __init__(self, monitor: LiveMonitor, controls=None, duration_s: float | None = None, port: int = 0):
        super().__init__((HOST, port), _Handler)
        self.monitor = monitor
        self.controls = controls
        self.duration_s = duration_s
        self.files = web_files()
        port = self.server_address[1]
        self.own_hosts = {f"{HOST}:{port}", f"localhost:{port}"}
        self.url = f"http://{HOST}:{port}/"
        self._thread: threading.Thread | None = None

    def meta(self) -> dict:
        return {"duration_s": self.duration_s, "cycle_s": self.monitor.cycle_s, "history": self.monitor.history,
                "modes": value_names(TccMode), "observer_statuses": value_names(ObserverStatus),
                "controls": None if self.controls is None else self.controls.ranges(),
                "overrides": None if self.controls is None else self.controls.overrides()}

    def handle_error(self, request, client_address) -> None:
        """A request that failed: a client gone mid-reply (a closed tab, a reload: ``ConnectionError``) is no fault
        of the bench's and prints nothing; anything else one line on stderr, no traceback. The server serves on
        either way (socketserver's default prints a traceback into the run's console)."""
        exc = sys.exc_info()[1]
        if isinstance(exc, ConnectionError):
            return
        print(f"warning: dashboard: a request from {client_address[0]} failed: {type(exc).__name__}: {exc}",
              file=sys.stderr, flush=True)

    def start(self) -> DashboardServer:
        self._thread = threading.Thread(target=self.serve_forever, kwargs={"poll_interval": 0.2},
                                        name="dashboard", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        if self._thread is not None:
            self.shutdown()
            self._thread.join(timeout=1.0)
        self.server_close()


@contextlib.contextmanager
def live_dashboard(monitor: LiveMonitor, controls=None, duration_s: float | None = None, stream=None):
    """Serve the dashboard while the ``with`` body runs; prints ``dashboard: URL`` to ``stream`` (stdout)."""
    stream = sys.stdout if stream is None else stream
    server = DashboardServer(monitor, controls, duration_s).start()
    print(f"dashboard: {server.url}", file=stream, flush=True)
    try:
        yield server
    finally:
        server.stop()


@contextlib.contextmanager
def bench_dashboard(bus_cfg, cycle_s: float, duration_s: float | None, monitor: LiveMonitor | None = None,
                    enabled: bool = True, stream=None):
    """``hil run --dashboard``: the dashboard of the run on ``bus_cfg`` while the ``with`` body runs (yields the
    server, or None when not ``enabled``). ``monitor``: the status line's listener, shared; None (``--quiet``):
    one of its own on a handle of its own."""
    if not enabled:
        yield None
        return
    codec = Codec.from_dbc()
    own_monitor = None
    if monitor is None:
        own_monitor = monitor = LiveMonitor(open_bus(bus_cfg), codec, cycle_s).start()
    controls = DashboardControls.on_bus(lambda: open_bus(bus_cfg), codec)
    try:
        with live_dashboard(monitor, controls, duration_s, stream) as server:
            yield server
    finally:
        if own_monitor is not None:
            own_monitor.stop()
