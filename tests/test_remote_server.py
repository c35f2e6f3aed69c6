"""The bench's python-can-remote server and link: serves the bus and its trace page only, to loopback clients
(and, with a token, to those that know it); a lost link is a bus error; the port check tolerates TIME_WAIT;
``-i remote -c URL`` and python-can's config join a server instead of starting one.

The servers here run in this process (a thread) or as the bench runs them (a child), always on a free port
of 127.0.0.1.
"""
import http.client
import socket
import threading
import time

import can
import pytest

from hil.commands.common import UsageError, bus_config_from_args
from hil.core.bus import BusLostError, RemoteServer, open_bus, port_is_served, remote_client_url, remote_port
from hil.core.config_loader import ConfigError
from hil.core.tcu_config import BusConfig

pytest.importorskip("can_remote")
from hil.core.remote_server import WEB_DIR, BenchRemoteServer, web_file  # noqa: E402  (needs can_remote)

WS_HEADERS = {"Upgrade": "websocket", "Connection": "Upgrade", "Sec-WebSocket-Key": "dGhlIHNhbXBsZSBub25jZQ==",
              "Sec-WebSocket-Version": "13", "Sec-WebSocket-Protocol": "can.binary+json.v1"}


@pytest.fixture
def server(request):
    """A bench server in a thread on a free port (``request.param``: its token, default none)."""
    token = getattr(request, "param", "")
    srv = BenchRemoteServer(0, f"test-{id(request)}", token=token)
    thread = threading.Thread(target=srv.serve_forever, daemon=True)
    thread.start()
    yield srv
    srv.shutdown()
    srv.server_close()


def _get(port, path, headers=None):
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=10)
    conn.request("GET", path, headers=headers or {})
    response = conn.getresponse()
    body = response.read() if response.status != 101 else b""
    conn.close()
    return response.status, body


UP = "../" * 12  # more levels than any install path has: python-can-remote 0.3.0 served /etc/passwd for this


@pytest.mark.parametrize("path", ["/../../../../etc/passwd", f"/{UP}etc/passwd", f"/assets/{UP}etc/passwd",
                                  "/" + "%2e%2e/" * 12 + "etc/passwd", "/" + "..%2f" * 12 + "etc%2fpasswd",
                                  "/../server.py", "//etc/passwd", "/nothing-here.html", "/index.html%00.png"])
def test_no_file_outside_the_web_folder_is_served(server, path):
    status, body = _get(server.server_port, path)
    assert status == 404 and b"root:" not in body


def test_the_trace_page_is_served(server):
    status, body = _get(server.server_port, "/")
    assert status == 200 and body.startswith(b"<!DOCTYPE HTML>")
    assert _get(server.server_port, "/assets/bundle.js")[0] == 200  # its .gz twin, as python-can-remote does
    assert web_file("/") == f"{WEB_DIR}/index.html"


def test_foreign_origins_and_host_names_are_refused(server):
    port = server.server_port
    assert _get(port, "/", {**WS_HEADERS, "Origin": "http://evil.example"})[0] == 403
    assert _get(port, "/", {**WS_HEADERS, "Origin": f"http://127.0.0.1:{port + 1}"})[0] == 403  # another local page
    assert _get(port, "/", {"Host": f"evil.example:{port}"})[0] == 421  # a DNS-rebinding page
    assert _get(port, "/", {**WS_HEADERS, "Origin": f"http://localhost:{port}"})[0] == 101  # its own trace page


def test_a_client_gone_while_joining_is_one_log_line_not_a_traceback(server, caplog, capsys):
    """A WebSocket that closes before its bus request (a client killed as it joined): the server logs one line
    and serves on; socketserver's default printed a traceback into the bench's console."""
    port = server.server_port
    with caplog.at_level("INFO", logger="hil.remote_server"):
        assert _get(port, "/", WS_HEADERS)[0] == 101  # upgraded, then the connection closes
        deadline = time.monotonic() + 10.0
        while not any("gone" in r.getMessage() for r in caplog.records) and time.monotonic() < deadline:
            time.sleep(0.01)
    gone = [r for r in caplog.records if "gone" in r.getMessage()]
    assert len(gone) == 1 and gone[0].levelname == "INFO"
    assert gone[0].getMessage().startswith("client from 127.0.0.1 gone: ") and "\n" not in gone[0].getMessage()
    assert "Traceback" not in capsys.readouterr().err
    assert _get(port, "/")[0] == 200  # and serves on


def _remote(url, **config):
    return can.Bus(interface="remote", channel=url, **config)


def test_clients_share_the_bus_and_choose_nothing_of_it_but_the_bitrate(server):
    url = f"ws://127.0.0.1:{server.server_port}/"
    a, b = _remote(url, bitrate=500000), _remote(url, receive_own_messages=True)
    try:
        a.send(can.Message(arbitration_id=0x123, data=b"\x01\x02", is_extended_id=False))
        got = b.recv(5.0)
        assert got is not None and got.arbitration_id == 0x123 and bytes(got.data) == b"\x01\x02"
        b.send(can.Message(arbitration_id=0x124, data=b"", is_extended_id=False))
        assert a.recv(5.0).arbitration_id == 0x124
        assert b.recv(0.5) is None  # it asked for its own frames back: python-can-remote would have granted it
    finally:
        a.shutdown()
        b.shutdown()


@pytest.mark.parametrize("server", ["s3cret"], indirect=True)
def test_with_a_token_only_clients_that_know_it_join(server):
    cfg = BusConfig(interface="remote", remote_url=f"ws://127.0.0.1:{server.server_port}")
    with pytest.raises(ConfigError, match="the server refused the connection"):
        open_bus(cfg)
    with pytest.raises(ConfigError, match="the server refused the connection"):
        open_bus(BusConfig(interface="remote", remote_url=cfg.remote_url, remote_token="guess"))
    assert remote_client_url(BusConfig(remote_url=cfg.remote_url, remote_token="s3cret")) == \
        f"{cfg.remote_url}/s3cret"
    a = open_bus(BusConfig(interface="remote", remote_url=cfg.remote_url, remote_token="s3cret"))
    b = open_bus(BusConfig(interface="remote", remote_url=cfg.remote_url, remote_token="s3cret"))
    try:
        a.send(can.Message(arbitration_id=0x200, data=b"\x07", is_extended_id=False))
        assert b.recv(5.0).arbitration_id == 0x200
    finally:
        a.shutdown()
        b.shutdown()


def test_a_lost_link_is_a_bus_error_and_the_bus_still_shuts_down(tmp_path):
    """The server process killed: python-can-remote's WebsocketClosed reaches the node as a can.CanError."""
    with RemoteServer(BusConfig(remote_url=""), log_path=str(tmp_path / "server.log")) as srv:
        assert srv.port > 0 and srv.url == f"ws://127.0.0.1:{srv.port}"
        bus = open_bus(BusConfig(interface="remote", remote_url=srv.url))
        srv.process.kill()
        srv.process.wait()
        with pytest.raises(BusLostError, match="bus link lost: WebsocketClosed"):
            for _ in range(50):
                bus.recv(0.2)
        assert isinstance(BusLostError("x"), can.CanError)
        bus.shutdown()  # no exception, and the client marked shut down
        assert bus.bus._is_shutdown


def test_the_port_check_tolerates_time_wait_but_not_a_listener():
    """A finished run's sockets in TIME_WAIT (the side that closed first keeps the port ~60 s): a plain bind
    fails, the server (SO_REUSEADDR) binds, and so the bench's check lets it."""
    listener = socket.create_server(("127.0.0.1", 0))
    port = listener.getsockname()[1]
    assert port_is_served(port)  # something listens: a bench would join a stranger's bus
    client = socket.create_connection(("127.0.0.1", port))
    accepted, _ = listener.accept()
    accepted.close()  # the server side closes first: its end of the connection goes to TIME_WAIT
    time.sleep(0.1)
    client.close()
    listener.close()
    plain = socket.socket()
    try:
        with pytest.raises(OSError):
            plain.bind(("127.0.0.1", port))  # what the bench did before: "port ... is in use"
    finally:
        plain.close()
    assert not port_is_served(port)


def test_the_remote_url_names_the_port_or_leaves_it_free():
    assert remote_port(BusConfig(remote_url="")) == 0
    assert remote_port(BusConfig(remote_url="ws://127.0.0.1:40000")) == 40000
    assert remote_port(BusConfig(remote_url="ws://localhost")) == 54701
    with pytest.raises(ConfigError, match="only serves on loopback"):
        remote_port(BusConfig(remote_url="ws://0.0.0.0:40000"))


class _Args:
    def __init__(self, **kw):
        self.bus = kw.pop("bus", None)
        self.interface = kw.pop("interface", None)
        self.channel = kw.pop("channel", None)
        self.remote_url = kw.pop("remote_url", None)
        self.remote_token = kw.pop("remote_token", None)
        self.bitrate = self.fd = self.data_bitrate = self.timing = self.bus_kwargs = None


def test_interface_remote_joins_the_server_its_channel_names(monkeypatch):
    monkeypatch.delenv("HIL_REMOTE_TOKEN", raising=False)
    cfg = bus_config_from_args(_Args(interface="remote", channel="ws://127.0.0.1:40001"), BusConfig())
    assert (cfg.interface, cfg.remote_url) == ("remote", "ws://127.0.0.1:40001")
    with pytest.raises(UsageError, match="-c/--channel must be its URL"):
        bus_config_from_args(_Args(interface="remote"), BusConfig())
    monkeypatch.setenv("CAN_INTERFACE", "remote")
    monkeypatch.setenv("CAN_CHANNEL", "ws://127.0.0.1:40002")
    cfg = bus_config_from_args(_Args(), BusConfig())
    assert (cfg.interface, cfg.remote_url) == ("remote", "ws://127.0.0.1:40002")
    monkeypatch.setenv("HIL_REMOTE_TOKEN", "from-env")
    assert bus_config_from_args(_Args(), BusConfig()).remote_token == "from-env"
    assert bus_config_from_args(_Args(remote_token="flag"), BusConfig()).remote_token == "flag"
