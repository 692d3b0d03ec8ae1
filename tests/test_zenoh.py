"""A zenoh-python subscriber reads the samples of a real-time run (docs/model.md §5 payload)."""

import json
import os
import subprocess
import threading
import time

import zenoh

from conftest import ROOT

BRIDGE = os.path.join(ROOT, "target", "release", "zenoh-bridge")
PORT = 7447 + 40


def test_zenoh_python_reads_the_json_samples_on_auv(fmus, tmp_path):
    assert os.path.exists(BRIDGE), "build with `cargo build --release -p zenoh-bridge`"
    # The plant listens on PORT; this subscriber, a peer, connects to it and retries until the
    # plant is up, as an outside client would.
    conf = zenoh.Config()
    conf.insert_json5("mode", '"peer"')
    conf.insert_json5("scouting/multicast/enabled", "false")
    conf.insert_json5("connect/endpoints", json.dumps([f"tcp/127.0.0.1:{PORT}"]))
    conf.insert_json5("listen/endpoints", '["tcp/127.0.0.1:0"]')
    received = []
    lock = threading.Lock()

    def on_sample(sample):
        with lock:
            received.append((str(sample.key_expr), str(sample.encoding), bytes(sample.payload.to_bytes())))

    run = subprocess.Popen([BRIDGE, "run", "--system", os.path.join(ROOT, "examples", "closed_loop.toml"),
                            "--mode", "realtime", "--speed", "10", "--duration", "20",
                            "--port-offset", "40", "--out", str(tmp_path)],
                           stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    with zenoh.open(conf) as session:
        sub = session.declare_subscriber("auv/**", on_sample)
        _, err = run.communicate(timeout=120)
        time.sleep(0.3)
        sub.undeclare()
    assert run.returncode == 0, err
    with lock:
        outs = [r for r in received if r[0].endswith("/out")]
    assert outs, "no sample received"
    keys = {k for k, _, _ in outs}
    assert keys == {"auv/delphin2/plant/out", "auv/delphin2/controller/out"}
    for key, encoding, payload in outs:
        assert encoding.startswith("application/json"), encoding
        sample = json.loads(payload)
        assert set(sample) == {"t", "seq", "stamp_ns", "values"}
        assert isinstance(sample["seq"], int) and sample["stamp_ns"] > 0
        assert abs(sample["t"] - 0.1 * sample["seq"]) < 1e-9
    plant = [json.loads(p) for k, _, p in outs if k.endswith("plant/out")]
    assert {"z", "w", "theta", "q", "z_meas", "theta_meas"} <= set(plant[0]["values"])
    controller = [json.loads(p) for k, _, p in outs if k.endswith("controller/out")]
    assert {"T_vf", "T_vr", "dT_vf", "dT_vr", "qp_iterations", "active_constraints"} <= set(controller[0]["values"])
    # Joined while the run started: it sees the run to its end, in order.
    seqs = [p["seq"] for p in plant]
    assert seqs == sorted(seqs) and seqs[-1] == 200
