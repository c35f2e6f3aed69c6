"""The plant node on a bus: what it publishes per period."""
import can

from hil.core.config import load_bench_config
from hil.core.plant_assembly import build_plant_node
from hil.core.scenario import load_scenario
from tcc_can.codec import Codec


def test_catch_up_ticks_integrate_without_a_burst_of_frames():
    cfg = load_bench_config()
    codec = Codec.from_dbc()
    with can.Bus(interface="virtual", channel="plant-node-test", receive_own_messages=False) as tx, \
            can.Bus(interface="virtual", channel="plant-node-test") as rx:
        node = build_plant_node(cfg, load_scenario("slip-steps"), tx, codec)
        speed_before = node.plant.outputs().vehicle_speed_mps
        node.tick(0.0, publish=False)
        node.tick(0.01, publish=False)
        assert rx.recv(timeout=0.05) is None  # two periods integrated, nothing sent
        node.tick(0.02)
        frames = []
        while (msg := rx.recv(timeout=0.05)) is not None:
            frames.append(msg)
        names = sorted(codec.database.get_message_by_frame_id(m.arbitration_id).name for m in frames)
        # the first publish also carries PT_TransStatus (100 ms: its first of every ten)
        assert names == ["BENCH_PressureSensor", "BENCH_PressureTrue", "PT_EngineTorque", "PT_Speeds", "PT_TransStatus"]
        assert node.tx_frames == 5
        assert node.plant.outputs().vehicle_speed_mps != speed_before  # the physics did advance
