"""The bench's python-can-remote server: a virtual bus over WebSocket on 127.0.0.1, that serves nothing else.

Run as its own process by ``hil.core.bus.RemoteServer`` (``python -m hil.core.remote_server``), in place of
``python -m can_remote``, whose 0.3.0 handler serves any file of the machine by path traversal
(``GET /../../../../etc/passwd`` returned the file) and lets any web page a browser shows open the bus. Here:

- bound to 127.0.0.1 only; port 0 picks a free port, written to ``--port-file`` once the socket listens;
- plain HTTP serves the trace page, i.e. files inside python-can-remote's ``web`` folder, and nothing else
  (404; any method but GET: 405);
- the ``Host`` header must name a loopback host (a DNS-rebinding page names its own: 421), a WebSocket's
  ``Origin`` must be absent (python clients send none) or the trace page's own (``http://127.0.0.1:PORT``,
  ``localhost``, ``[::1]``), else 403;
- an optional token (``HIL_REMOTE_TOKEN`` in the environment, so it never shows in a process list): a
  WebSocket must then ask for the path ``/TOKEN`` (``ws://127.0.0.1:PORT/TOKEN``: python-can-remote's client
  sends the URL's path), else 403;
- a client chooses nothing of the bus but its bitrate: interface and channel are the server's.

It dies with the ``hil run`` that started it (``hil.core.parent_watch``). python-can-remote is the optional
``remote`` extra: this module imports it at the top and is only ever run in the server's process.
"""
from __future__ import annotations

import argparse
import hmac
import logging
import mimetypes
import os
import shutil
import signal
import sys
import threading
from urllib.parse import unquote, urlsplit

# isort: off
import hil.core.python_can  # noqa: F401  # first: the server writes no MF4 (asammdf, pandas: ~0.35 s, ~60 MB)
# isort: on
import can
from can_remote.protocol import RemoteProtocolBase  # type: ignore[import-untyped]  # no type information
from can_remote.server import (  # type: ignore[import-untyped]
    ClientRequestHandler,
    RemoteServer,
    RemoteServerError,
    RemoteServerProtocol,
)
from can_remote.websocket import WebSocket, WebsocketClosed, get_accept_key  # type: ignore[import-untyped]

from hil.core.parent_watch import die_with_parent

LOOPBACK_HOSTS = ("127.0.0.1", "localhost", "::1")
TOKEN_ENV = "HIL_REMOTE_TOKEN"
WEB_DIR = os.path.realpath(os.path.join(os.path.dirname(sys.modules[RemoteServer.__module__].__file__ or ""), "web"))
CLIENT_CONFIG_KEYS = ("bitrate",)  # what a client may ask of the bus; the rest is the server's

logger = logging.getLogger("hil.remote_server")


def _host_of(value: str) -> tuple[str | None, int | None]:
    """``(hostname, port)`` of a ``Host`` header value (``127.0.0.1:54701``, ``[::1]:80``, ``localhost``)."""
    try:
        parts = urlsplit(f"//{value}")
        return parts.hostname, parts.port
    except ValueError:
        return None, None


def web_file(request_path: str) -> str | None:
    """The file under ``WEB_DIR`` a GET of ``request_path`` names (``/`` -> ``index.html``; a ``.gz`` twin
    preferred, as python-can-remote serves it), or None if it names none or lies outside the folder."""
    path = unquote(urlsplit(request_path).path)
    if "\x00" in path:
        return None
    if path.endswith("/") or not path:
        path += "index.html"
    candidate = os.path.realpath(os.path.join(WEB_DIR, path.lstrip("/")))
    for option in (candidate + ".gz", candidate):
        real = os.path.realpath(option)
        if os.path.commonpath([WEB_DIR, real]) == WEB_DIR and os.path.isfile(real):
            return real
    return None


class BenchServerProtocol(RemoteServerProtocol):
    """python-can-remote's server side of one client, taking from the client's bus request only
    ``CLIENT_CONFIG_KEYS`` (python-can-remote merges everything a client asks into the bus it opens)."""

    def __init__(self, config: dict, websocket: WebSocket):
        RemoteProtocolBase.__init__(self, websocket)
        event = self.recv()
        if not isinstance(event, dict) or event.get("type") != "bus_request":
            raise RemoteServerError("Client did not send a bus request")
        asked = (event.get("payload") or {}).get("config") or {}
        self.config = {**{k: v for k, v in asked.items() if k in CLIENT_CONFIG_KEYS}, **config}
        logger.info("bus request %r -> %r", asked, self.config)
        try:
            self.bus = can.Bus(**self.config)
        except Exception as exc:
            self.terminate(exc)
            raise
        self.send_bus_response(self.bus.channel_info)
        self.running = True
        self._send_tasks: dict[int, can.broadcastmanager.CyclicSendTaskABC] = {}
        self._send_thread = threading.Thread(target=self._send_to_client, daemon=True)


class BenchRequestHandler(ClientRequestHandler):
    """python-can-remote's handler with the checks of the module docstring."""

    server: BenchRemoteServer

    def _refuse(self, code: int, why: str) -> None:
        logger.warning("refused %s %s from %s: %s", self.command, self.path, self.address_string(), why)
        self.send_error(code, why)

    def do_GET(self) -> None:
        host, _ = _host_of(self.headers.get("Host", ""))
        if host not in LOOPBACK_HOSTS:
            self._refuse(421, "this server answers loopback names only")
            return
        if self.headers.get("Upgrade", "").lower() != "websocket":
            self.send_trace_webpage()
            return
        origin = self.headers.get("Origin")
        if origin is not None and not self._own_origin(origin):
            self._refuse(403, "a WebSocket from a foreign origin")
            return
        if self.server.token and not hmac.compare_digest(urlsplit(self.path).path.encode(),
                                                         f"/{self.server.token}".encode()):
            self._refuse(403, "a WebSocket without the bench's token")
            return
        self.start_websocket()

    def _own_origin(self, origin: str) -> bool:
        parts = urlsplit(origin)
        try:
            port = parts.port or {"http": 80, "https": 443}.get(parts.scheme)
        except ValueError:
            return False
        return parts.scheme in ("http", "https") and parts.hostname in LOOPBACK_HOSTS \
            and port == self.server.server_port

    def do_POST(self) -> None:
        self._refuse(405, "the bench's bus server answers GET only")

    do_PUT = do_DELETE = do_PATCH = do_HEAD = do_OPTIONS = do_POST

    def start_websocket(self) -> None:
        logger.info("client from %s", self.address_string())
        self.send_response(101)
        self.send_header("Upgrade", "WebSocket")
        self.send_header("Connection", "Upgrade")
        self.send_header("Sec-WebSocket-Accept", get_accept_key(self.headers["Sec-WebSocket-Key"]))
        offered = [p.strip() for p in self.headers.get("Sec-WebSocket-Protocol", "can.json.v1").split(",")]
        protocol_name = "can.binary+json.v1" if "can.binary+json.v1" in offered else "can.json.v1"
        self.send_header("Sec-WebSocket-Protocol", protocol_name)
        self.end_headers()
        protocol = BenchServerProtocol(self.server.config, WebSocket(None, protocol_name, sock=self.request))
        self.server.clients.append(protocol)
        try:
            protocol.run()
        finally:
            self.server.clients.remove(protocol)
            logger.info("client from %s gone", self.address_string())

    def send_trace_webpage(self) -> None:
        path = web_file(self.path)
        if path is None:
            self.send_error(404)
            return
        content_type, encoding = mimetypes.guess_type(path, strict=False)
        self.send_response(200)
        if content_type:
            self.send_header("Content-Type", content_type)
        if encoding:
            self.send_header("Content-Encoding", encoding)
        self.send_header("Content-Length", str(os.path.getsize(path)))
        self.end_headers()
        with open(path, "rb") as fh:
            shutil.copyfileobj(fh, self.wfile)


class BenchRemoteServer(RemoteServer):
    """python-can-remote's threaded HTTP server on 127.0.0.1 with :class:`BenchRequestHandler`; ``config``:
    the bus every client gets (``interface``, ``channel``)."""

    def __init__(self, port: int, channel: str, token: str = "", interface: str = "virtual"):
        self.config = {"interface": interface, "channel": channel}
        self.clients: list[BenchServerProtocol] = []
        self.token = token
        # python-can-remote's __init__ binds its own handler class: the HTTP server is set up here instead
        super(RemoteServer, self).__init__(("127.0.0.1", port), BenchRequestHandler)  # SO_REUSEADDR set

    def handle_error(self, request, client_address) -> None:
        """A request that failed, in the server's log (its file, e.g. ``remote-server.log``; socketserver's
        default prints a traceback on stderr): a client gone before or while it joined (its WebSocket closed,
        its connection reset) one INFO line, anything else an error with its traceback (a fault of the server's
        own, to be found). The server serves on."""
        exc = sys.exc_info()[1]
        if isinstance(exc, (WebsocketClosed, ConnectionError)):
            logger.info("client from %s gone: %s", client_address[0], exc)
        else:
            logger.error("request from %s failed: %s: %s", client_address[0], type(exc).__name__, exc, exc_info=True)


def write_port_file(path: str, port: int) -> None:
    tmp = path + ".tmp"
    with open(tmp, "w", encoding="utf-8") as fh:
        fh.write(f"{port}\n")
    os.replace(tmp, path)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m hil.core.remote_server",
                                     description="the bench's python-can-remote server on 127.0.0.1")
    parser.add_argument("--port", type=int, default=0, help="TCP port on 127.0.0.1 (0: a free one)")
    parser.add_argument("--channel", default="tcc-hil", help="the virtual bus channel the clients share")
    parser.add_argument("--port-file", help="write the port here once the server listens")
    args = parser.parse_args(argv)
    logging.basicConfig(format="%(asctime)s %(name)s %(message)s", level=logging.INFO)
    die_with_parent()
    signal.signal(signal.SIGTERM, signal.default_int_handler)  # SIGTERM stops serve_forever as Ctrl-C does
    try:
        server = BenchRemoteServer(args.port, args.channel, token=os.environ.pop(TOKEN_ENV, ""))
    except OSError as exc:
        print(f"error: 127.0.0.1:{args.port}: {exc}", file=sys.stderr)
        return 2
    port = server.server_port
    logger.info("serving the bus on ws://127.0.0.1:%d/%s", port, "TOKEN" if server.token else "")
    if args.port_file:
        write_port_file(args.port_file, port)
    try:
        server.serve_forever()
    except KeyboardInterrupt:
        pass
    finally:
        server.server_close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
