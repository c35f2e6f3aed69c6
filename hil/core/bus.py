"""Bus factory: every node gets a ``can.BusABC``; only this module knows how transports are opened.

Transports: python-can ``virtual`` (one process), python-can-remote (a server hosting a virtual bus that
several processes join over ``ws://127.0.0.1:PORT``; always bound to loopback), SocketCAN (``vcan0`` or a
real ``can0``), or any python-can interface given with ``-i/-c/-b`` or python-can's own config file and
``CAN_INTERFACE``/``CAN_CHANNEL`` variables.
"""
from __future__ import annotations

import errno
import os
import socket
import subprocess
import sys
import time
import typing
from dataclasses import replace
from urllib.parse import urlparse

import can

from hil.core.config_loader import ConfigError
from hil.core.extras import require
from hil.core.tcu_config import BusConfig

DEFAULT_REMOTE_PORT = 54701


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


def open_bus(cfg: BusConfig, *, lockstep: bool = False) -> can.BusABC:
    """Open one node's handle on the configured bus."""
    try:
        if cfg.interface == "virtual":
            return can.Bus(interface="virtual", channel=cfg.channel, receive_own_messages=False,
                           preserve_timestamps=lockstep)
        if cfg.interface == "remote":
            require("can_remote", "--bus remote")
            return can.Bus(interface="remote", channel=cfg.remote_url, bitrate=cfg.bitrate)
        if cfg.interface == "socketcan":
            return can.Bus(interface="socketcan", channel=cfg.channel)
        return can.Bus(interface=cfg.interface, channel=cfg.channel, bitrate=cfg.bitrate)
    except (can.CanError, OSError, ValueError, ImportError) as exc:
        raise ConfigError(f"bus {cfg.interface}:{cfg.channel if cfg.interface != 'remote' else cfg.remote_url}: "
                          f"cannot open: {exc}") from None


def remote_port(cfg: BusConfig) -> int:
    parsed = urlparse(cfg.remote_url)
    if parsed.hostname not in ("127.0.0.1", "localhost", "::1"):
        raise ConfigError(f"--remote-url {cfg.remote_url}: the bench only serves on loopback (127.0.0.1)")
    return parsed.port or DEFAULT_REMOTE_PORT


def free_loopback_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


class RemoteServer:
    """python-can-remote server process hosting a virtual bus, bound to 127.0.0.1 only."""

    def __init__(self, cfg: BusConfig, log_path: str | None = None):
        self.port = remote_port(cfg)
        self.channel = cfg.channel
        self.log_path = log_path
        self.process: subprocess.Popen | None = None
        self._log: typing.BinaryIO | None = None

    def __enter__(self) -> RemoteServer:
        self.start()
        return self

    def __exit__(self, *exc) -> None:
        self.stop()

    def start(self, timeout_s: float = 10.0) -> None:
        require("can_remote", "--bus remote (its server)")
        try:  # refuse a port someone else serves: we would silently join their bus
            with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
                probe.bind(("127.0.0.1", self.port))
        except OSError:
            raise ConfigError(f"--remote-url: port {self.port} on 127.0.0.1 is in use (another bench or "
                              "server?); pick another with --remote-url ws://127.0.0.1:PORT") from None
        self._log = open(self.log_path, "wb") if self.log_path else None
        self.process = subprocess.Popen(
            [sys.executable, "-m", "can_remote", "-H", "127.0.0.1", "-p", str(self.port), "-i", "virtual",
             "-c", self.channel, "-v"], stdout=self._log or subprocess.DEVNULL, stderr=subprocess.STDOUT,
            start_new_session=True)  # Ctrl-C stops the nodes first; the server is stopped last, by us
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if self.process.poll() is not None:
                raise ConfigError(f"python-can-remote server on 127.0.0.1:{self.port} exited "
                                  f"(code {self.process.returncode}); is the port in use?")
            try:
                with socket.create_connection(("127.0.0.1", self.port), timeout=0.2):
                    pass
            except OSError:
                time.sleep(0.05)
                continue
            if self.process.poll() is None:
                return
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
        self.process = None
        if self._log is not None:
            self._log.close()
            self._log = None


def bus_label(cfg: BusConfig) -> str:
    if cfg.interface == "remote":
        return f"remote:{cfg.remote_url}"
    return f"{cfg.interface}:{cfg.channel}"
