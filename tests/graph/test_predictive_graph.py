"""Issue 7 through the node graph: smc_controller_node with controller.mode =
predictive and the observer, the simulator (and the DAQ bridge's model backend) with
the DAQ sensor model, in lockstep, against the offline loop, sample for sample."""

import numpy as np
import pytest
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from graph_helpers import run_rig
from rig_core.bag import rig_samples
from rig_core.model import sensors
from rig_core.study import scenarios, simulate

ISSUE7 = ("--set", "sensors.model=daq", "--set", "controller.mode=predictive",
          "--set", "controller.bit_speed_source=observer")
DURATION = ("--duration", "40")


@pytest.fixture(scope="module")
def reference():
    """The offline run and what its encoders read."""
    _, p = scenarios.resolve("fig8a", [], [s for s in ISSUE7 if s != "--set"], 40.0)
    run = simulate.simulate(p)
    model = sensors.encoder_model(p)
    history = sensors.new_angle_history(model.window_samples)
    measured = np.array([sensors.measure_encoders(*x, history, k, model, p.run.sample_period_s)
                         for k, x in enumerate(zip(run.theta_t_rad, run.theta_b_rad,
                                                   run.omega_t_rad_s, run.omega_b_rad_s))])
    return run, measured


def assert_offline_samples(samples, reference):
    run, measured = reference
    assert len(samples) == len(run.time_s) == 4001
    for i, column in enumerate(("theta_t_rad", "theta_b_rad", "omega_t_rad_s", "omega_b_rad_s")):
        np.testing.assert_array_equal(samples[column], measured[:, i], err_msg=column)
    for column in ("motor_torque_nm", "command_torque_nm"):
        np.testing.assert_array_equal(samples[column], getattr(run, column), err_msg=column)


def test_predictive_observer_fed_graph_gives_the_offline_samples(tmp_path, ros_env, reference):
    bag = tmp_path / "bag"
    graph = run_rig(tmp_path, ros_env, "--scenario", "fig8a", *DURATION, *ISSUE7, "--bag", bag)
    assert_offline_samples(graph.samples, reference)
    run, measured = reference
    # teeth: the encoders count (the bit reads 0 between counts), the controller acts
    assert np.any(measured[:, 3] != run.omega_b_rad_s)
    assert np.any(run.command_torque_nm[run.time_s > 30] != 39.57)
    # the estimate on its own topic, read by a third-party reader
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        connections = [c for c in reader.connections if c.topic == "/rig/bit_estimate"]
        assert connections and connections[0].msgtype == "sensor_msgs/msg/JointState"
        estimates = [reader.deserialize(raw, c.msgtype)
                     for c, _, raw in reader.messages(connections=connections)]
    assert len(estimates) == 4001
    assert list(estimates[0].name) == ["twist", "bit"]
    np.testing.assert_array_equal([m.velocity[1] for m in estimates], run.omega_b_estimate_rad_s)
    np.testing.assert_array_equal([m.position[0] for m in estimates], run.twist_estimate_rad)
    # and our own bag reader puts them in the trajectory's columns
    samples = rig_samples(bag)
    np.testing.assert_array_equal(samples["omega_b_estimate_rad_s"], run.omega_b_estimate_rad_s)


def test_the_bridge_model_backend_reads_through_the_same_sensor_model(tmp_path, ros_env,
                                                                       reference):
    graph = run_rig(tmp_path, ros_env, "--scenario", "fig8a", *DURATION, *ISSUE7,
                    "--plant", "daq")
    assert_offline_samples(graph.samples, reference)
