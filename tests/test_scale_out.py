"""``--scheduler tcp://HOST:PORT``: hil batch and hil study montecarlo on a dask cluster give the local numbers."""
import json
import socket

import pytest

from hil.cli import main
from hil.engines import pool

distributed = pytest.importorskip("distributed", reason="the [dask] extra is not installed")

SCENARIO = ("name: short\nduration_s: 1.5\ngear: 3\nthrottle_pct: 35\ngrade_pct: 2.5\ninitial_slip_rpm: 80\n"
            "target_slip_rpm: [[0, 80]]\n")


@pytest.fixture(scope="module")
def scheduler_address():
    """A one-worker cluster over TCP on loopback (never 0.0.0.0), its worker a thread of this process."""
    with distributed.LocalCluster(protocol="tcp://", host="127.0.0.1", n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster:
        yield cluster.scheduler_address


def test_chunks_keep_every_job_once_in_order():
    jobs = list(range(11))
    for n in (1, 3, 4, 11, 20):
        chunks = pool.chunks_of(jobs, n)
        assert [j for c in chunks for j in c] == jobs and len(chunks) == min(n, 11)
        assert max(map(len, chunks)) - min(map(len, chunks)) <= 1


def test_batch_on_a_cluster_equals_the_local_batch(tmp_path, scheduler_address):
    scenario = tmp_path / "short.yaml"
    scenario.write_text(SCENARIO)
    plan = tmp_path / "plan.yaml"
    plan.write_text(f"name: grid\nscenarios: [{scenario}]\nvariations: [[], [mu_high]]\n")
    assert main(["batch", str(plan), "--out", str(tmp_path / "local"), "--jobs", "1"]) == 0
    assert main(["batch", str(plan), "--out", str(tmp_path / "dask"), "--scheduler", scheduler_address]) == 0
    local = json.loads((tmp_path / "local" / "batch.json").read_text())
    remote = json.loads((tmp_path / "dask" / "batch.json").read_text())
    assert [r["run"] for r in remote["runs"]] == ["short", "short__mu_high"]
    assert remote == local
    assert remote["runs"][0]["metrics"]["mse_predictor"] != remote["runs"][1]["metrics"]["mse_predictor"]
    assert (tmp_path / "dask" / "batch.csv").read_text() == (tmp_path / "local" / "batch.csv").read_text()


def test_montecarlo_on_a_cluster_equals_the_local_study(tmp_path, scheduler_address):
    common = ["study", "montecarlo", "--draws", "3", "--duration", "2.5", "--seed", "7"]
    main(common + ["--out", str(tmp_path / "local"), "--jobs", "1"])
    main(common + ["--out", str(tmp_path / "dask"), "--scheduler", scheduler_address])
    local = json.loads((tmp_path / "local" / "montecarlo.json").read_text())
    remote = json.loads((tmp_path / "dask" / "montecarlo.json").read_text())
    assert len(remote["runs"]) == 3 and remote == local
    assert len({r["friction_coefficient"] for r in remote["runs"]}) == 3  # three different cars, in the same order


def _closed_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]  # free once closed: nothing listens there


@pytest.mark.parametrize("address, fragment", [
    ("127.0.0.1:8786", "expected tcp://HOST:PORT"),
    ("tcp://127.0.0.1", "expected tcp://HOST:PORT"),
    ("tcp://127.0.0.1:{port}", "no dask scheduler answered within 1 s"),
])
def test_a_bad_scheduler_address_is_one_line_and_exit_2(tmp_path, capsys, monkeypatch, address, fragment):
    monkeypatch.setattr(pool, "CONNECT_TIMEOUT_S", 1.0)
    address = address.format(port=_closed_port())
    assert main(["batch", "configs/batch/mu-sweep.yaml", "--out", str(tmp_path / "out"),
                 "--scheduler", address]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: --scheduler {address}: ") and fragment in err and err.count("\n") == 1
    assert not (tmp_path / "out").exists()
