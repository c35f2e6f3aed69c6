"""Bus factory: every node gets a ``can.BusABC``; only this module knows how transports are opened.

Transports: the lockstep bus (``LockstepChannel``: one process, one thread, the default of ``hil run
--lockstep`` and the studies), python-can ``virtual`` (one process), python-can-remote (a server hosting a virtual bus that
several processes join over ``ws://127.0.0.1:PORT``; the bench's own server, ``hil.core.remote_server``,
always bound to loopback, on a free port unless a URL names one; an optional token), SocketCAN (``vcan0`` or
a real ``can0``), or any python-can interface given with ``-i/-c/-b`` or python-can's own config file and
``CAN_INTERFACE``/``CAN_CHANNEL`` variables. A python-can-remote link that goes away is a bus error
(``BusLostError``, a ``can.CanError``), as a bus-off would be.
"""
from __future__ import annotations

import errno
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import time
import typing
from collections import deque
from dataclasses import replace
from urllib.parse import urlparse

import can

from hil.core.config_loader import ConfigError
from hil.core.extras import require
from hil.core.parent_watch import child_environment
from hil.core.tcu_config import BusConfig

DEFAULT_REMOTE_PORT = 54701  # python-can-remote's own default: where a node joins when no URL is given
REMOTE_TOKEN_ENV = "HIL_REMOTE_TOKEN"  # the token reaches child processes here, never on a command line
LOOPBACK_HOSTS = ("127.0.0.1", "localhost", "::1")


def socketcan_available() -> tuple[bool, str]:
    """Whether this kernel has SocketCAN (``AF_CAN`` raw sockets); the reason if not."""
    if not hasattr(socket, "AF_CAN"):
        return False, "this Python/OS has no AF_CAN (SocketCAN is Linux only)"
    try:
        sock = socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW)
    except OSError as exc:
        if exc.errno == errno.EAFNOSUPPORT:
            return False, "the kernel has no SocketCAN support (AF_CAN: errno 97, CONFIG_CAN unset)"
        return False, f"cannot open an AF_CAN socket: {exc}"
    sock.close()
    return True, ""


def interface_exists(channel: str) -> bool:
    return os.path.exists(f"/sys/class/net/{channel}")


def parse_bus_choice(choice: str, base: BusConfig) -> BusConfig:
    """``--bus`` value -> BusConfig: ``virtual``, ``remote``, or a SocketCAN channel name (vcan0, can0)."""
    if choice == "virtual":
        return replace(base, interface="virtual")
    if choice == "remote":
        return replace(base, interface="remote")
    if choice.startswith(("vcan", "can", "slcan")) and choice.replace("_", "").isalnum():
        return replace(base, interface="socketcan", channel=choice)
    raise ConfigError(f"--bus: {choice!r} is not virtual, remote or a SocketCAN channel (vcan0, can0); "
                      "use -i/-c/-b for other python-can interfaces")


class BusLostError(can.CanOperationError):
    """The bus's transport went away (e.g. the python-can-remote server died)."""


class RemoteLinkBus(can.BusABC):
    """A python-can-remote client whose lost link is a ``can.CanError``: python-can-remote raises its own
    ``WebsocketClosed`` (code 1006 when the server dies), or an ``OSError``, from ``recv``/``send``; here any
    such failure is a :class:`BusLostError`, which a node handles as a bus error (a clean stop with its
    records kept, one line, no traceback). Shutting it down shuts down the client, or just closes its socket
    if the link is gone already."""

    def __init__(self, bus: can.BusABC):
        self.bus = bus
        self.channel_info = bus.channel_info
        super().__init__(channel=bus.channel_info)

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        try:
            self.bus.send(msg, timeout)
        except can.CanError:
            raise
        except Exception as exc:  # python-can-remote: WebsocketClosed, OSError, ValueError (a closed socket)
            raise BusLostError(f"bus link lost on send: {type(exc).__name__}: {exc}") from exc

    def _recv_internal(self, timeout: float | None) -> tuple[can.Message | None, bool]:
        try:
            return self.bus.recv(timeout), True
        except can.CanError:
            raise
        except Exception as exc:  # as in send
            raise BusLostError(f"bus link lost: {type(exc).__name__}: {exc}") from exc

    def shutdown(self) -> None:
        super().shutdown()
        try:
            self.bus.shutdown()
        except Exception:  # the link is gone: nothing to close gracefully; close the socket, mark it shut down
            sock = getattr(self.bus, "socket", None)
            if sock is not None:
                sock.close()
            can.BusABC.shutdown(self.bus)


class LockstepChannel:
    """The wire of a lockstep run: an in-process bus for one thread, the lighter path beside python-can's
    ``virtual`` (which deep-copies every frame for every receiver, through a thread-safe ``queue.Queue``).

    ``open()`` gives a node its handle (a :class:`LockstepBus`, a ``can.BusABC``). A frame sent on one handle
    reaches every other handle on the channel, in send order, as python-can ``virtual`` delivers it with
    ``receive_own_messages=False, preserve_timestamps=True``: each receiver gets its own copy (its own
    ``data``), with the sender's timestamp, ``channel`` = this channel's name and ``is_rx`` True.
    """

    def __init__(self, name: str):
        self.name = name
        self.handles: list[LockstepBus] = []

    def open(self) -> LockstepBus:
        return LockstepBus(self)

    def deliver(self, sender: LockstepBus, msg: can.Message) -> None:
        name = self.name
        for handle in self.handles:
            if handle is not sender:
                handle.queue.append(received_copy(msg, name))


def received_copy(msg: can.Message, channel: str) -> can.Message:
    """``msg`` as a receiver on ``channel`` gets it: every field of ``msg`` (its own copy of ``data``), ``channel``
    set and ``is_rx`` True; what ``can.Message(timestamp=msg.timestamp, ..., data=bytearray(msg.data),
    channel=channel, is_rx=True)`` gives, slot by slot (``can.Message.__slots__``), set directly rather than
    through ``__init__`` and its keyword arguments (0.25 against 0.8 us a frame)."""
    copy = object.__new__(can.Message)  # can.Message has no __new__ of its own: a bare instance, slots unset
    copy.timestamp = msg.timestamp
    copy.arbitration_id = msg.arbitration_id
    copy.is_extended_id = msg.is_extended_id
    copy.is_remote_frame = msg.is_remote_frame
    copy.is_error_frame = msg.is_error_frame
    copy.channel = channel
    copy.dlc = msg.dlc
    copy.data = bytearray(msg.data)
    copy.is_fd = msg.is_fd
    copy.is_rx = True
    copy.bitrate_switch = msg.bitrate_switch
    copy.error_state_indicator = msg.error_state_indicator
    return copy


class LockstepBus(can.BusABC):
    """One node's handle on a :class:`LockstepChannel`: ``send`` hands the frame to the others' queues
    (``collections.deque``), ``recv`` takes the oldest frame waiting, or None at once: the lockstep run is
    one thread, so waiting (``timeout``) could never bring a frame and is not done. Filters
    (``set_filters``) apply as on any ``can.BusABC``. Closed by ``shutdown``."""

    def __init__(self, channel: LockstepChannel):
        self.lockstep_channel = channel
        self.queue: deque[can.Message] = deque()
        self.channel_info = f"lockstep bus channel {channel.name}"
        super().__init__(channel=channel.name)
        channel.handles.append(self)

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        if self._is_shutdown:
            raise can.CanOperationError("Cannot operate on a closed bus")
        self.lockstep_channel.deliver(self, msg)

    def recv(self, timeout: float | None = None) -> can.Message | None:
        if self._is_shutdown:
            raise can.CanOperationError("Cannot operate on a closed bus")
        queue = self.queue
        while queue:
            msg = queue.popleft()
            if self.filters is None or self._matches_filters(msg):
                return msg
        return None

    def _recv_internal(self, timeout: float | None) -> tuple[can.Message | None, bool]:
        return self.recv(timeout), True

    def shutdown(self) -> None:
        if not self._is_shutdown and self in self.lockstep_channel.handles:
            self.lockstep_channel.handles.remove(self)
        super().shutdown()


def remote_client_url(cfg: BusConfig) -> str:
    """The URL a node joins: ``remote_url`` (python-can-remote's default port on 127.0.0.1 if empty), with the
    token as its path when one is set (``ws://127.0.0.1:PORT/TOKEN``: python-can-remote sends the path)."""
    url = cfg.remote_url or f"ws://127.0.0.1:{DEFAULT_REMOTE_PORT}"
    if not cfg.remote_token:
        return url
    parsed = urlparse(url if "://" in url else f"ws://{url}")
    return parsed._replace(path=f"/{cfg.remote_token}").geturl()


def open_bus(cfg: BusConfig, *, lockstep: bool = False) -> can.BusABC:
    """Open one node's handle on the configured bus."""
    try:
        if cfg.interface == "virtual":
            return can.Bus(interface="virtual", channel=cfg.channel, receive_own_messages=False,
                           preserve_timestamps=lockstep)
        if cfg.interface == "remote":
            require("can_remote", "--bus remote")
            return RemoteLinkBus(can.Bus(interface="remote", channel=remote_client_url(cfg), bitrate=cfg.bitrate))
        if cfg.interface == "socketcan":
            return can.Bus(interface="socketcan", channel=cfg.channel)
        return can.Bus(interface=cfg.interface, channel=cfg.channel, bitrate=cfg.bitrate)
    except AssertionError:  # python-can-remote's client asserts the server's 101 answer
        raise ConfigError(f"bus remote:{cfg.remote_url}: the server refused the connection (does it want a "
                          "token? --remote-token / bus.remote_token)") from None
    except (can.CanError, OSError, ValueError, ImportError) as exc:
        raise ConfigError(f"bus {cfg.interface}:{cfg.channel if cfg.interface != 'remote' else cfg.remote_url}: "
                          f"cannot open: {exc}") from None


def remote_port(cfg: BusConfig) -> int:
    """The port the bench's server is to listen on: the URL's (its default port if it names none), or 0 (a
    free port) when no URL is configured."""
    if not cfg.remote_url:
        return 0
    parsed = urlparse(cfg.remote_url if "://" in cfg.remote_url else f"ws://{cfg.remote_url}")
    if parsed.hostname not in LOOPBACK_HOSTS:
        raise ConfigError(f"--remote-url {cfg.remote_url}: the bench only serves on loopback (127.0.0.1)")
    return parsed.port or DEFAULT_REMOTE_PORT


def check_remote_server(cfg: BusConfig, timeout_s: float = 2.0) -> None:
    """Refuse to join a python-can-remote server that nothing serves, or that refuses us (a token it wants):
    ``ConfigError``, one line. The check joins and leaves again, sending nothing."""
    parsed = urlparse(remote_client_url(cfg))
    try:
        with socket.create_connection((parsed.hostname or "127.0.0.1", parsed.port or DEFAULT_REMOTE_PORT),
                                      timeout=timeout_s):
            pass
    except (OSError, ValueError) as exc:
        raise ConfigError(f"bus remote:{cfg.remote_url}: no python-can-remote server answers there ({exc}); "
                          "start one, or use --bus remote for the bench's own") from None
    open_bus(cfg).shutdown()


def free_loopback_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def port_is_served(port: int) -> bool:
    """Whether something listens on 127.0.0.1:``port``. Binds as the server will, with SO_REUSEADDR, so the
    sockets of a finished run lingering in TIME_WAIT (~60 s) do not count as in use."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
        probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            probe.bind(("127.0.0.1", port))
        except OSError:
            return True
    return False


class RemoteServer:
    """The bench's python-can-remote server (``hil.core.remote_server``) as a child process: a virtual bus on
    127.0.0.1 only, on the configured URL's port or a free one (``url``, after ``start``), with the configured
    token, dying with this process (``hil.core.parent_watch``)."""

    def __init__(self, cfg: BusConfig, log_path: str | None = None):
        self.port = remote_port(cfg)
        self.channel = cfg.channel
        self.token = cfg.remote_token
        self.log_path = log_path
        self.process: subprocess.Popen | None = None
        self._log: typing.BinaryIO | None = None

    @property
    def url(self) -> str:
        """The URL clients join (without the token), once started."""
        return f"ws://127.0.0.1:{self.port}"

    def __enter__(self) -> RemoteServer:
        self.start()
        return self

    def __exit__(self, *exc) -> None:
        self.stop()

    def start(self, timeout_s: float = 10.0) -> None:
        require("can_remote", "--bus remote (its server)")
        if self.port and port_is_served(self.port):  # refuse a port someone serves: we would join their bus
            raise ConfigError(f"--remote-url: port {self.port} on 127.0.0.1 is in use (another bench or "
                              "server?); pick another with --remote-url ws://127.0.0.1:PORT, or give none")
        port_dir = tempfile.mkdtemp(prefix="hil-remote-")  # private (0700): the server writes its port here
        port_file = os.path.join(port_dir, "port")
        env = child_environment()
        if self.token:
            env[REMOTE_TOKEN_ENV] = self.token
        self._log = open(self.log_path, "wb") if self.log_path else None
        self.process = subprocess.Popen(
            [sys.executable, "-m", "hil.core.remote_server", "--port", str(self.port), "--channel", self.channel,
             "--port-file", port_file], stdout=self._log or subprocess.DEVNULL, stderr=subprocess.STDOUT,
            env=env, start_new_session=True)  # Ctrl-C stops the nodes first; the server is stopped last, by us
        try:
            self.port = self._wait_listening(port_file, timeout_s)
        finally:
            shutil.rmtree(port_dir, ignore_errors=True)

    def _wait_listening(self, port_file: str, timeout_s: float) -> int:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if self.process is None or self.process.poll() is not None:
                code = None if self.process is None else self.process.returncode
                self.stop()
                raise ConfigError(f"python-can-remote server on 127.0.0.1:{self.port or 'a free port'} exited "
                                  f"(code {code}); is the port in use?")
            if os.path.exists(port_file):
                with open(port_file, encoding="utf-8") as fh:
                    return int(fh.read().strip())
            time.sleep(0.02)
        self.stop()
        raise ConfigError(f"python-can-remote server on 127.0.0.1:{self.port} did not start in {timeout_s} s")

    def stop(self) -> None:
        if self.process is not None and self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
        if self._log is not None:
            self._log.close()
            self._log = None


def bus_label(cfg: BusConfig) -> str:
    if cfg.interface == "remote":
        return f"remote:{cfg.remote_url}"
    return f"{cfg.interface}:{cfg.channel}"
