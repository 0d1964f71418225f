"""Importing ROS bags (ROS 1; ROS 2 sqlite3 and mcap) as validated captures.

Every bag here is written by rosbags' own writers from a simulated run, with the message types
a lab's logger publishes: sensor_msgs/JointState (the position, header-stamped),
geometry_msgs/WrenchStamped (the exogenous force, header-stamped) and
std_msgs/Float64MultiArray (the rendered command: no header, so its receive time).
"""

from __future__ import annotations

import re

import numpy as np
import pandas as pd
import pytest
from conftest import ROOT

import hapfid
from hapfid import CaptureError, read_capture
from hapfid.capture.importer import import_log
from hapfid.capture.rosbag import parse_field_path

rosbags = pytest.importorskip("rosbags", reason="ROS bag import needs hapfid[rosbag]")
from rosbags.rosbag1 import Writer as Writer1  # noqa: E402
from rosbags.rosbag2 import StoragePlugin  # noqa: E402
from rosbags.rosbag2 import Writer as Writer2  # noqa: E402
from rosbags.typesys import Stores, get_typestore  # noqa: E402

SCENE_FILE = ROOT / "config" / "scenes" / "fig07_spring_damper_delay.yaml"
VARIANT = "fig07_spring_damper_delay-td05ms"
MAP = {"position": "/joint_states.position[0]", "force": "/wrench.wrench.force.x",
       "command": "/command.data[0]"}
T_NS = 1_000_000  # the scene's 1 ms
T0_NS = 1_767_225_600_123_456_789  # a wall-clock origin (2026), not a multiple of T
STORAGES = ["ros1", "sqlite3", "mcap"]


@pytest.fixture(scope="module")
def sim():
    scene = hapfid.load_scene(SCENE_FILE).variant(VARIANT)
    return hapfid.simulate(scene, duration_s=2.0, seed=3)


def write_bag(sim, where, storage, *, latency_ns=150_000, jitter_ns=0, seed=0,
              wrench_every=1, drop=None, stamp_step_ns=T_NS):
    """The run as a ROS logger records it; returns the path to import.

    Header stamps are the sample times; each message is received ``latency_ns`` later plus a
    uniform jitter of up to ``jitter_ns``. ``drop`` = {topic: [sample indices]} not written.
    """
    drop = drop or {}
    ros1 = storage == "ros1"
    store = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
    types = store.types
    Time = types["builtin_interfaces/msg/Time"]
    Header = types["std_msgs/msg/Header"]
    JointState = types["sensor_msgs/msg/JointState"]
    WrenchStamped, Wrench = types["geometry_msgs/msg/WrenchStamped"], types[
        "geometry_msgs/msg/Wrench"]
    Vector3 = types["geometry_msgs/msg/Vector3"]
    Float64MultiArray = types["std_msgs/msg/Float64MultiArray"]
    Layout = types["std_msgs/msg/MultiArrayLayout"]
    serialize = store.serialize_ros1 if ros1 else store.serialize_cdr
    d = sim.data
    rng = np.random.default_rng(seed)
    if ros1:
        path = where / "run.bag"
        writer = Writer1(path)
    else:
        path = where / f"run_{storage}"
        plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
        writer = Writer2(path, version=9, storage_plugin=plugin)
    zero = Vector3(x=0.0, y=0.0, z=0.0)
    with writer:
        conns = {
            "/joint_states": writer.add_connection("/joint_states", JointState.__msgtype__,
                                                   typestore=store),
            "/wrench": writer.add_connection("/wrench", WrenchStamped.__msgtype__,
                                             typestore=store),
            "/command": writer.add_connection("/command", Float64MultiArray.__msgtype__,
                                              typestore=store),
        }
        for k in range(len(d)):
            ns = T0_NS + k * stamp_step_ns
            stamp = Time(sec=ns // 10**9, nanosec=ns % 10**9)
            header = (Header(seq=k, stamp=stamp, frame_id="hapkit") if ros1
                      else Header(stamp=stamp, frame_id="hapkit"))
            msgs = {
                "/joint_states": JointState(
                    header=header, name=["theta"],
                    position=np.array([d["position_m"][k]]),
                    velocity=np.zeros(0), effort=np.zeros(0)),
                "/wrench": WrenchStamped(header=header, wrench=Wrench(
                    force=Vector3(x=float(d["force_exogenous_N"][k]), y=0.0, z=0.0),
                    torque=zero)),
                "/command": Float64MultiArray(layout=Layout(dim=[], data_offset=0),
                                              data=np.array([d["force_command_N"][k]])),
            }
            for topic, msg in msgs.items():
                if k in drop.get(topic, ()) or (topic == "/wrench" and k % wrench_every):
                    continue
                received = ns + latency_ns + int(rng.integers(0, jitter_ns + 1))
                writer.write(conns[topic], received, serialize(msg, msg.__msgtype__))
    return path


def _csv_import(sim, tmp_path):
    d = sim.data
    src = tmp_path / "run.csv"
    pd.DataFrame({"t": d["time_s"] + 12.5, "x": d["position_m"],
                  "f": d["force_exogenous_N"], "u": d["force_command_N"]}).to_csv(
        src, index=False, float_format="%.17g")
    return read_capture(import_log(src, SCENE_FILE, {"time": "t", "position": "x", "force": "f",
                                                     "command": "u"}, None, tmp_path / "csv",
                                   variant="td05ms"))


@pytest.mark.parametrize("storage", STORAGES)
def test_bag_imports_and_estimates_as_the_csv_import(sim, tmp_path, storage):
    """Acceptance: a bag of a simulated run estimates within 1e-9 of the same run from CSV."""
    src = write_bag(sim, tmp_path, storage, jitter_ns=200_000, seed=5)
    out = import_log(src, SCENE_FILE, MAP, None, tmp_path / "caps", variant="td05ms",
                     join="nearest")
    cap = read_capture(out, scene=hapfid.load_scene(SCENE_FILE).variant(VARIANT))
    from_csv = _csv_import(sim, tmp_path)
    for col in ("position_m", "force_exogenous_N", "force_command_N", "seq"):
        np.testing.assert_array_equal(cap.column(col), from_csv.column(col))
    np.testing.assert_allclose(cap.column("time_s"), from_csv.column("time_s"), rtol=0,
                               atol=1e-9)
    omega = np.geomspace(10.0, 300.0, 30)
    fr = hapfid.estimate_impedance(cap, omega=omega)
    ref = hapfid.estimate_impedance(from_csv, omega=omega)
    assert fr.trusted.any()
    np.testing.assert_array_equal(fr.trusted, ref.trusted)
    np.testing.assert_allclose(fr.Z, ref.Z, rtol=1e-9)
    # provenance: which clock each topic used, the join, the bag's hash
    bag = cap.info["import"]["bag"]
    assert bag["storage"] == {"ros1": "ros1", "sqlite3": "ros2-sqlite3",
                              "mcap": "ros2-mcap"}[storage]
    assert bag["join"] == "nearest" and bag["reference_topic"] == "/joint_states"
    assert {t: v["time"] for t, v in bag["topics"].items()} == {
        "/joint_states": "header.stamp", "/wrench": "header.stamp", "/command": "receive"}
    assert bag["first_stamp_ns"] == T0_NS
    assert all(v["messages"] == len(sim) and v["unused_messages"] == 0
               for v in bag["topics"].values())
    assert cap.info["import"]["format"] == bag["storage"]
    assert cap.info["import"]["mapping"]["position_m"] == "/joint_states.position[0]"
    assert cap.metadata["params"]["join"] == "nearest"
    assert len(cap.metadata["inputs"]["log"]) == (1 if storage == "ros1" else 2)


def test_exact_join_and_receive_time(sim, tmp_path):
    """A logger that stamps on receipt: time=receive, and the stamps meet exactly."""
    src = write_bag(sim, tmp_path, "mcap", latency_ns=0)
    cap = read_capture(import_log(src, SCENE_FILE, {**MAP, "time": "receive"}, None, tmp_path,
                                  variant="td05ms"))
    np.testing.assert_array_equal(cap.column("seq"), np.arange(len(sim)))
    assert {v["time"] for v in cap.info["import"]["bag"]["topics"].values()} == {"receive"}
    # the header-stamped topics and the receive-stamped command meet exactly here too
    cap = read_capture(import_log(src, SCENE_FILE, MAP, None, tmp_path, variant="td05ms",
                                  run="auto"))
    assert len(cap) == len(sim) and cap.info["import"]["bag"]["join"] == "exact"


def test_a_ros2_storage_file_alone_and_a_constant_command(sim, tmp_path):
    folder = write_bag(sim, tmp_path, "sqlite3")
    (db3,) = folder.glob("*.db3")
    mapping = {**MAP, "command": "0"}
    cap = read_capture(import_log(db3, SCENE_FILE, mapping, {"position": "m"}, tmp_path,
                                  variant="td05ms"))
    assert np.all(cap.column("force_command_N") == 0.0) and len(cap) == len(sim)
    assert cap.info["import"]["format"] == "ros2-sqlite3"


def _refusal(sim, tmp_path, storage="mcap", mapping=None, bag=None, **kwargs):
    src = write_bag(sim, tmp_path, storage, **{"latency_ns": 0, **(bag or {})})
    folder = tmp_path / "out"
    with pytest.raises(CaptureError) as err:
        import_log(src, SCENE_FILE, mapping or MAP, kwargs.pop("units", None), folder,
                   variant="td05ms", **kwargs)
    assert not folder.exists() or not any(folder.iterdir())  # nothing left behind
    assert str(src) in str(err.value)
    return str(err.value)


@pytest.mark.parametrize(
    ("case", "match"),
    [
        ({"bag": {"wrench_every": 2}, "join": "nearest"},
         r"mismatched rates: /joint_states has a message every 1 ms \(1000 Hz\) and /wrench "
         r"every 2 ms \(500 Hz\)"),
        ({"bag": {"jitter_ns": 100_000}},
         r"no /joint_states sample has a /command message at the same stamp; /joint_states "
         r"uses header.stamp, /command receive; join them by the nearest stamp"),
        ({"mapping": {**MAP, "time": "header"}},
         r"topic /command \(std_msgs/msg/Float64MultiArray\) has no header stamp"),
        ({"mapping": {**MAP, "time": "t"}}, r"time='t': in a ROS bag time comes from the"),
        ({"mapping": {**MAP, "force": "/force.data[0]"}},
         r"no topic '/force' \(mapped to force\); the bag's topics are /command "
         r"\(std_msgs/msg/Float64MultiArray\), /joint_states"),
        ({"mapping": {**MAP, "force": "/wrench.wrench.forces.x"}},
         r"/wrench.wrench has no field 'forces'; its fields are \['force', 'torque'\]"),
        ({"mapping": {**MAP, "position": "/joint_states.position[1]"}},
         r"/joint_states.position has 1 element\(s\); indices count from 0"),
        ({"mapping": {**MAP, "position": "/joint_states.position"}},
         r"/joint_states.position \(mapped to position\) is a ndarray, not a number"),
        ({"mapping": {**MAP, "position": "joint_states.position[0]"}},
         r"not a topic and a field path"),
        ({"units": {"time": "ms"}}, r"a ROS bag's time is in its stamps"),
        # the same timing checks as CSV: a lost position sample, a wrong period
        ({"bag": {"drop": {"/joint_states": [700]}}}, r"1 lost frame\(s\) in 1 gap"),
        ({"bag": {"stamp_step_ns": 2 * T_NS, "latency_ns": 0}},
         r"median time step is 0.002 s \(the bag's /joint_states stamps\) but the sample "
         r"period is 0.001 s"),
        # a partner missing inside the run
        ({"bag": {"drop": {"/wrench": [900, 901]}}},
         r"2 /joint_states sample\(s\) inside the run have no /wrench message at the same "
         r"stamp \(first at 0.900000000 s"),
    ],
    ids=["rates", "exact_needs_nearest", "header_required", "time_column", "no_topic",
         "no_field", "index", "not_a_number", "not_a_path", "time_unit", "lost_sample",
         "wrong_period", "no_partner"],
)
def test_refusals_name_the_bag_and_the_fix(sim, tmp_path, case, match):
    assert re.search(match, _refusal(sim, tmp_path, **dict(case)))


def test_gaps_allowed_on_request(sim, tmp_path):
    src = write_bag(sim, tmp_path, "ros1", drop={"/wrench": [900, 901], "/joint_states": [50]})
    out = import_log(src, SCENE_FILE, MAP, None, tmp_path, variant="td05ms", allow_gaps=True,
                     join="nearest")
    cap = read_capture(out, allow_gaps=True)
    assert set(range(len(sim))) - set(cap.column("seq").tolist()) == {50, 900, 901}
    unused = {t: v["unused_messages"] for t, v in cap.info["import"]["bag"]["topics"].items()}
    assert unused == {"/joint_states": 2, "/wrench": 1, "/command": 3}


def test_leading_samples_without_partners_are_trimmed(sim, tmp_path):
    """A topic that starts later shortens the run at its start, counted, without a gap."""
    src = write_bag(sim, tmp_path, "sqlite3", latency_ns=0, drop={"/wrench": range(10)})
    cap = read_capture(import_log(src, SCENE_FILE, MAP, None, tmp_path, variant="td05ms"))
    assert len(cap) == len(sim) - 10
    np.testing.assert_array_equal(cap.column("position_m"), sim.column("position_m")[10:])
    bag = cap.info["import"]["bag"]
    assert bag["first_stamp_ns"] == T0_NS + 10 * T_NS
    assert bag["topics"]["/joint_states"]["unused_messages"] == 10


def test_join_applies_to_bags_only(sim, tmp_path):
    src = tmp_path / "a.csv"
    src.write_text("t,x,f,u\n0,0,0,0\n0.001,0,0,0\n")
    with pytest.raises(CaptureError, match=r"join='nearest' joins the topics of a ROS bag"):
        import_log(src, SCENE_FILE, {"time": "t", "position": "x", "force": "f",
                                     "command": "u"}, None, tmp_path, variant="td05ms",
                   join="nearest")


def test_not_a_bag(tmp_path):
    src = tmp_path / "junk.mcap"
    src.write_bytes(b"\x00not an mcap file at all")
    with pytest.raises(CaptureError, match=r"junk.mcap: not a readable ROS bag"):
        import_log(src, SCENE_FILE, MAP, None, tmp_path / "o", variant="td05ms")
    with pytest.raises(CaptureError, match=r"a folder, not a log; a ROS 2 bag folder holds"):
        import_log(tmp_path, SCENE_FILE, MAP, None, tmp_path / "o", variant="td05ms")


def test_field_paths():
    fp = parse_field_path("/hapkit/joint_states.position[0]", "position")
    assert (fp.topic, fp.steps, fp.field) == ("/hapkit/joint_states", ("position", 0),
                                              "position[0]")
    assert parse_field_path("/w.wrench.force.x").steps == ("wrench", "force", "x")
    assert parse_field_path("/a.b[2][3].c").steps == ("b", 2, 3, "c")
    for bad in ("/w", "/w[0]", "w.x", "/w.", "/w.x[-1]", "/w..x"):
        with pytest.raises(CaptureError, match="not a topic and a field path"):
            parse_field_path(bad)


def test_cli_import_of_a_bag(sim, tmp_path, capsys):
    from hapfid.cli import main

    src = write_bag(sim, tmp_path, "mcap", jitter_ns=300_000)
    args = ["import", str(src), "--scene", str(SCENE_FILE), "--variant", "td05ms",
            "--map", ",".join(f"{k}={v}" for k, v in MAP.items()),
            "--out-dir", str(tmp_path / "caps")]
    assert main(args) == 2
    assert "join them by the nearest stamp (--join nearest)" in capsys.readouterr().err
    assert main([*args, "--join", "nearest"]) == 0
    assert "imported 2000 samples" in capsys.readouterr().err
    cap = read_capture(tmp_path / "caps" / "import-run_mcap.parquet")
    np.testing.assert_array_equal(cap.column("position_m"), sim.column("position_m"))
