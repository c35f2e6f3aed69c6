"""The dashboard: the monitor's sample ring, the server's routes and guards, the page's files (no external URL,
the vendored uPlot as shipped), and a real-time run watched in headless Chromium (Playwright)."""
from __future__ import annotations

import hashlib
import http.client
import json
import os
import re
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

import can
import pytest

from hil import cli
from hil.core.dashboard import DashboardServer, web_files
from hil.core.dashboard_controls import DashboardControls
from hil.core.live_monitor import LiveMonitor
from tcc_can import messages
from tcc_can.bench_control import ControlRequest
from tcc_can.codec import Codec

ROOT = Path(__file__).resolve().parents[1]
WEB = ROOT / "hil" / "web"
CHROMIUM = os.environ.get("HIL_CHROMIUM", "/usr/bin/chromium")


class FakeClock:
    def __init__(self):
        self.t_s = 0.0

    def __call__(self):
        return self.t_s


@pytest.fixture
def fed():
    """A monitor (on a virtual bus nobody sends on), its senders and clock; ``cycle(t_s, ...)`` feeds one TCU
    cycle: the plant's frames, then the TCU's command and observer frame, as the nodes send them."""
    codec = Codec.from_dbc()
    clock = FakeClock()
    monitor = LiveMonitor(can.Bus(interface="virtual", channel="dashboard-test"), codec, clock=clock, history=50)
    senders = {name: codec.sender(name) for name in messages.ALL}

    def cycle(t_s, slip_rpm=80.0, true_bar=0.4, est_bar=0.41, target_rpm=80.0, observer=True):
        clock.t_s = t_s
        monitor.feed(senders[messages.SPEEDS].build({"SlipSpeed": slip_rpm, "EngineSpeed": 1800.0,
                                                     "TurbineSpeed": 1800.0 - slip_rpm}))
        monitor.feed(senders[messages.PRESSURE_TRUE].build({"PressureTrue": true_bar}))
        monitor.feed(senders[messages.TCC_COMMAND].build({"TccMode": 1, "TccDuty": 60.0, "TargetSlip": target_rpm}))
        if observer:
            monitor.feed(senders[messages.OBSERVER].build({"ObserverStatus": 2, "PressureEst": est_bar,
                                                           "PressurePred": est_bar + 0.02,
                                                           "PressureLuen": est_bar - 0.03}))

    yield monitor, cycle, senders
    monitor.stop()


def test_one_sample_per_tcu_cycle_with_that_cycles_estimates(fed):
    monitor, cycle, senders = fed
    monitor.feed(senders[messages.SPEEDS].build({"SlipSpeed": 80.0}), now_s=-2.0)  # the plant starts 2 s earlier
    assert monitor.snapshot().t_s is None and monitor.samples() == []
    for k in range(10):
        cycle(0.01 * k, slip_rpm=80.0 + k, est_bar=0.1 * k)
    assert monitor.snapshot().t_s == pytest.approx(0.09)  # the time base: the TCU's first command frame
    samples = monitor.samples()
    assert len(samples) == 10
    assert [round(s.t_s, 6) for s in samples] == [round(0.01 * k, 6) for k in range(10)]
    last = samples[-1]
    assert last.slip_rpm == pytest.approx(89.0, abs=0.05) and last.target_slip_rpm == pytest.approx(80.0, abs=0.05)
    assert last.pressure_est_bar == pytest.approx(0.9, abs=0.0005)  # the observer frame sent after this command
    assert last.pressure_pred_bar == pytest.approx(0.92, abs=0.0005)
    assert last.pressure_luen_bar == pytest.approx(0.87, abs=0.0005)
    assert last.pressure_true_bar == pytest.approx(0.4, abs=0.0005)
    assert (last.mode, last.observer_status, last.rejected) == (1, 2, 0)
    assert last.duty_pct == pytest.approx(60.0, abs=0.005)
    assert [round(s.t_s, 6) for s in monitor.samples(since_s=0.065)] == [0.07, 0.08, 0.09]
    assert monitor.samples(since_s=0.09) == []


def test_a_cycle_without_its_observer_frame_keeps_the_older_estimates_and_the_ring_is_bounded(fed):
    monitor, cycle, _ = fed
    cycle(0.00, est_bar=0.3)
    cycle(0.01, est_bar=0.5, observer=False)  # the observer frame lost: the sample is closed by the next command
    cycle(0.02, est_bar=0.7)
    ests = [s.pressure_est_bar for s in monitor.samples()]
    assert ests == pytest.approx([0.3, 0.3, 0.7], abs=0.0005)
    for k in range(3, 80):
        cycle(0.01 * k)
    samples = monitor.samples()
    assert len(samples) == 50 and samples[-1].t_s == pytest.approx(0.79) and samples[0].t_s == pytest.approx(0.30)


def test_the_monitor_shows_the_override_set_on_the_bus(fed):
    monitor, cycle, senders = fed
    cycle(0.0)
    assert monitor.snapshot().overrides is None  # no BENCH_Control seen
    control = senders[messages.BENCH_CONTROL]
    monitor.feed(control.build(ControlRequest(target_slip_rpm=90.0, gear=2).signal_values()))
    assert monitor.snapshot().overrides == pytest.approx({"target_slip_rpm": 90.0, "gear": 2})
    monitor.feed(control.build(ControlRequest(release=True).signal_values()))
    assert monitor.snapshot().overrides == {}


class Sent(list):
    def __call__(self, request):
        self.append(request)
        return 3


def test_the_panel_edits_one_override_set_and_sends_it_whole():
    sent = Sent()
    controls = DashboardControls(sent)
    assert controls.apply({"target_slip_rpm": 90}) == {"overrides": {"target_slip_rpm": 90.0}, "frames": 3}
    assert controls.apply({"throttle_pct": 40})["overrides"] == {"target_slip_rpm": 90.0, "throttle_pct": 40.0}
    assert sent[-1] == ControlRequest(target_slip_rpm=90.0, throttle_pct=40.0)  # the whole set, each time
    assert controls.apply({"target_slip_rpm": None})["overrides"] == {"throttle_pct": 40.0}  # given back
    assert sent[-1] == ControlRequest(throttle_pct=40.0)
    assert controls.apply({"throttle_pct": None})["overrides"] == {}
    assert sent[-1] == ControlRequest(release=True)  # nothing left overridden: a release
    controls.apply({"gear": 2, "grade_pct": -3.5})
    assert controls.apply({"release": True})["overrides"] == {} and sent[-1] == ControlRequest(release=True)
    assert controls.frames == 3 * len(sent) == 18


@pytest.mark.parametrize(("change", "message"), [
    ({"target_slip_rpm": 5000}, r"target_slip_rpm: expected a number in \[-500, 3000\]"),
    ({"gear": 2.5}, r"gear: expected a gear 1..4"),
    ({"throttle_pct": "40"}, r"throttle_pct: expected a number in \[0, 100\]"),
    ({"slip": 90}, r"slip: unknown control"),
    ({"release": "yes"}, r"release: expected true or false"),
    ([90], r"expected a JSON object"),
    ({}, r"expected a JSON object"),
])
def test_a_bad_change_is_named_and_sends_nothing(change, message):
    sent = Sent()
    controls = DashboardControls(sent)
    controls.apply({"target_slip_rpm": 90})
    with pytest.raises(ValueError, match=message):
        controls.apply(change)
    assert len(sent) == 1 and controls.overrides() == {"target_slip_rpm": 90.0}  # the set in force is kept


def _get(server, path, host=None, method="GET", body=None, content_type=None):
    conn = http.client.HTTPConnection("127.0.0.1", server.server_address[1], timeout=10)
    headers = {"Host": host or f"127.0.0.1:{server.server_address[1]}"}
    if content_type:
        headers["Content-Type"] = content_type
    conn.request(method, path, body=body, headers=headers)
    reply = conn.getresponse()
    data = reply.read()
    conn.close()
    return reply.status, reply.getheader("Content-Type"), data


@pytest.fixture
def served(fed):
    monitor, cycle, senders = fed
    server = DashboardServer(monitor, duration_s=30.0).start()
    yield server, cycle
    server.stop()


def test_the_server_binds_loopback_and_serves_the_page_and_its_files(served):
    server, _ = served
    assert server.server_address[0] == "127.0.0.1" and server.url == f"http://127.0.0.1:{server.server_address[1]}/"
    status, kind, page = _get(server, "/")
    assert status == 200 and kind.startswith("text/html")
    assert b"<title>tcc-hil dashboard</title>" in page
    referenced = re.findall(rb'(?:src|href)="([^"]+)"', page)
    assert sorted(referenced) == [b"/static/dashboard.css", b"/static/dashboard.js", b"/static/uPlot.iife.min.js",
                                  b"/static/uPlot.min.css"]
    for path in referenced:
        status, kind, data = _get(server, path.decode())
        assert status == 200 and data == (WEB / path.decode().rsplit("/", 1)[1]).read_bytes()
    assert _get(server, "/static/__init__.py")[0] == 404 and _get(server, "/static/../dashboard.py")[0] == 404


def test_samples_as_columns_since_a_time_and_the_meta(served):
    server, cycle = served
    for k in range(5):
        cycle(0.01 * k, est_bar=0.2 + 0.01 * k)
    status, kind, data = _get(server, "/api/samples")
    body = json.loads(data)
    assert status == 200 and kind == "application/json"
    assert len(body["columns"]["t_s"]) == 5 and body["last_t_s"] == pytest.approx(0.04)
    assert body["columns"]["pressure_est_bar"] == pytest.approx([0.2, 0.21, 0.22, 0.23, 0.24], abs=0.0005)
    assert body["now"]["mode"] == "SLIP_CONTROL" and body["now"]["observer_status"] == "VALID"
    later = json.loads(_get(server, "/api/samples?since=0.025")[2])
    assert later["columns"]["t_s"] == pytest.approx([0.03, 0.04])
    none_new = json.loads(_get(server, "/api/samples?since=0.04")[2])
    assert none_new["columns"]["t_s"] == [] and none_new["last_t_s"] == pytest.approx(0.04)
    assert _get(server, "/api/samples?since=soon")[0] == 400
    meta = json.loads(_get(server, "/api/meta")[2])
    assert meta["modes"]["1"] == "SLIP_CONTROL" and meta["observer_statuses"]["3"] == "INPUT_INVALID"
    assert meta["duration_s"] == 30.0 and meta["history"] == 50 and meta["controls"] is None


def test_a_foreign_host_and_a_post_without_controls_are_refused(served):
    server, _ = served
    assert _get(server, "/", host="attacker.example:80")[0] == 403  # DNS rebinding: another name for 127.0.0.1
    assert _get(server, "/api/samples", host=f"localhost:{server.server_address[1]}")[0] == 200
    status, _, data = _get(server, "/api/control", method="POST", body=b'{"target_slip_rpm": 90}',
                           content_type="application/json")
    assert status == 404 and b"no controls" in data


def test_a_failed_request_is_one_line_and_a_client_gone_is_none(served, monkeypatch, capsys):
    """The run's console gets no traceback from the dashboard: a client that hung up mid-reply prints nothing, a
    request that failed otherwise one warning line, and the server answers the next request."""
    server, _ = served

    def fail(exc):
        def samples(*args):
            raise exc
        return samples

    monkeypatch.setattr("hil.core.dashboard.samples_payload", fail(BrokenPipeError(32, "Broken pipe")))
    with pytest.raises(http.client.RemoteDisconnected):
        _get(server, "/api/samples")
    assert capsys.readouterr().err == ""
    monkeypatch.setattr("hil.core.dashboard.samples_payload", fail(RuntimeError("ring torn")))
    with pytest.raises(http.client.RemoteDisconnected):
        _get(server, "/api/samples")
    err = capsys.readouterr().err
    assert err == "warning: dashboard: a request from 127.0.0.1 failed: RuntimeError: ring torn\n"
    assert _get(server, "/api/meta")[0] == 200


def test_a_post_sends_bench_control_on_the_bus(fed):
    monitor, cycle, _ = fed
    codec = Codec.from_dbc()
    listener = can.Bus(interface="virtual", channel="dashboard-controls")
    opened = []

    def open_bus():  # a handle per send, shut down after it
        opened.append(can.Bus(interface="virtual", channel="dashboard-controls"))
        return opened[-1]

    controls = DashboardControls.on_bus(open_bus, codec)
    server = DashboardServer(monitor, controls).start()
    try:
        status, _, data = _get(server, "/api/control", method="POST", body=b'{"target_slip_rpm": 90}',
                               content_type="application/json")
        assert status == 200 and json.loads(data) == {"overrides": {"target_slip_rpm": 90.0}, "frames": 3}
        receiver = codec.receiver([messages.BENCH_CONTROL])
        frames = [listener.recv(timeout=5) for _ in range(3)]
        decoded = [receiver.decode(frame) for frame in frames]
        assert all(name == messages.BENCH_CONTROL for name, _ in decoded)
        assert [(v["ControlOverrides"], v["ControlTargetSlip"]) for _, v in decoded] == [(1, 90.0)] * 3
        assert listener.recv(timeout=0.2) is None
        assert len(opened) == 1 and opened[0]._is_shutdown
        assert _get(server, "/api/control", method="POST", body=b'{"target_slip_rpm": 90}',
                    content_type="text/plain")[0] == 415  # what a cross-site form could send unasked
        status, _, data = _get(server, "/api/control", method="POST", body=b'{"gear": 7}',
                               content_type="application/json")
        assert status == 400 and b"gear: expected a number in [1, 4]" in data
        assert _get(server, "/api/control", method="POST", body=b"{not json", content_type="application/json")[0] == 400
        assert listener.recv(timeout=0.2) is None and len(opened) == 1  # nothing sent for the refused ones
        assert json.loads(_get(server, "/api/control")[2]) == {"overrides": {"target_slip_rpm": 90.0}}
        meta = json.loads(_get(server, "/api/meta")[2])
        assert meta["controls"]["target_slip_rpm"] == {"min": -500.0, "max": 3000.0, "unit": "rpm"}
    finally:
        server.stop()
        listener.shutdown()


def test_the_page_references_no_external_url_and_the_vendored_uplot_is_as_shipped():
    files = web_files()
    assert set(files) >= {"index.html", "dashboard.js", "dashboard.css", "uPlot.iife.min.js", "uPlot.min.css"}
    for name in ("index.html", "dashboard.js", "dashboard.css", "uPlot.min.css"):
        assert b"://" not in files[name], name
    library = files["uPlot.iife.min.js"]
    banner, rest = library.split(b"*/", 1)
    assert banner == b"/*! https://github.com/leeoniya/uPlot (v1.6.32) " and b"://" not in rest  # only its banner
    table = (WEB / "VENDORED.md").read_text()
    for name in ("uPlot.iife.min.js", "uPlot.min.css", "uPlot.LICENSE"):
        digest = hashlib.sha256((WEB / name).read_bytes()).hexdigest()
        assert f"| `{name}` |" in table and digest in table, name
    assert (WEB / "uPlot.LICENSE").read_text().startswith("The MIT License (MIT)")


@pytest.mark.parametrize("extra", [["--lockstep"], ["-i", "pcan", "-c", "PCAN_USBBUS1"]], ids=["lockstep", "pcan"])
def test_dashboard_is_refused_where_there_is_nothing_live_to_watch(tmp_path, capsys, extra):
    out = tmp_path / "run"
    assert cli.main(["run", "--dashboard", "--duration", "1", "--out", str(out), *extra]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--dashboard" in err[0], err
    assert not out.exists()


def _read_url(proc, lines, give_up_s=120.0):
    """The ``dashboard: URL`` line of the run's stdout (read in a thread; every line kept in ``lines``)."""
    found = threading.Event()
    url: list[str] = []

    def reader():
        for line in proc.stdout:
            lines.append(line)
            match = re.match(r"dashboard: (http://127\.0\.0\.1:\d+/)$", line.strip())
            if match and not url:
                url.append(match.group(1))
                found.set()

    threading.Thread(target=reader, daemon=True).start()
    assert found.wait(give_up_s), "".join(lines)
    return url[0]


@pytest.mark.two_process
def test_a_real_time_run_in_headless_chromium(tmp_path):
    pytest.importorskip("can_remote")
    sync_api = pytest.importorskip("playwright.sync_api", reason="playwright is not installed (the test extra)")
    if not (os.path.isfile(CHROMIUM) and os.access(CHROMIUM, os.X_OK)) and not shutil.which("chromium"):
        pytest.skip(f"no Chromium at {CHROMIUM} (Debian: apt-get install chromium; .ci/run installs it)")
    executable = CHROMIUM if os.path.isfile(CHROMIUM) else shutil.which("chromium")
    out = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, "-m", "hil.cli", "run", "--bus", "remote", "--dashboard",
                             "--duration", "20", "--out", str(out)], stdout=subprocess.PIPE,
                            stderr=subprocess.DEVNULL, stdin=subprocess.DEVNULL, text=True)
    lines: list[str] = []
    try:
        url = _read_url(proc, lines)
        origin = url.rstrip("/")
        with sync_api.sync_playwright() as playwright:
            browser = playwright.chromium.launch(executable_path=executable)
            page = browser.new_page(viewport={"width": 1400, "height": 1000})
            requested: list[str] = []
            page.on("request", lambda request: requested.append(request.url))
            page.goto(url)
            assert page.title() == "tcc-hil dashboard"
            page.wait_for_function("window.__samples > 0", timeout=30_000)
            assert page.locator(".uplot").count() == 4
            first = page.evaluate("window.__samples")
            time.sleep(1.5)
            page.wait_for_function(f"window.__samples > {first} + 30", timeout=30_000)  # 100 samples/s when live
            assert "SLIP_CONTROL" in page.locator("#status").inner_text()
            # the panel: target slip 90 rpm -> BENCH_Control -> the TCU's target (its command frame, on the bus)
            page.fill("#ctl-target_slip_rpm", "90")
            page.click("button[data-set='target_slip_rpm']")
            page.wait_for_function("document.getElementById('overrides').textContent.includes('target_slip_rpm = 90')",
                                   timeout=10_000)
            page.wait_for_function("/slip [0-9.-]+\\/90\\.0 rpm/.test(document.getElementById('status').textContent)",
                                   timeout=10_000)
            page.wait_for_function("document.getElementById('bus-overrides').textContent"
                                   ".includes('target_slip_rpm = 90.0')", timeout=10_000)
            t_set_s = float(re.match(r"t ([0-9.]+)", page.locator("#status").inner_text()).group(1))
            page.screenshot(path=str(tmp_path / "dashboard.png"))
            browser.close()
        assert requested and all(u.startswith(origin + "/") for u in requested), requested
    finally:
        code = proc.wait(timeout=180)
    assert code == 0, "".join(lines)
    with open(out / "signals.csv", encoding="utf-8") as fh:
        header, *rows = [line.rstrip("\n").split(",") for line in fh]
    target, mask = header.index("target_slip_rpm"), header.index("control_overrides")
    overridden = [row for row in rows if row[mask] == "1"]
    assert overridden and {float(row[target]) for row in overridden} == {90.0}  # the TCU's target in force
    assert all(row[mask] == "1" for row in rows[rows.index(overridden[0]):])  # held to the end of the run
    assert float(overridden[0][0]) < t_set_s + 5.0  # sent while the page was watching
