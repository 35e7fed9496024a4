"""daq_bridge_node as a process on the fake nidaqmx, realtime: the watchdog, refused
and clamped commands, /diagnostics, and the safe torque written at shutdown."""

import math
import os
import signal
import subprocess
import time

import pytest
import rclpy
from daq_helpers import FAKE_DIR, read_log, write_config, writes
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import WrenchStamped
from sensor_msgs.msg import JointState

from rig_ros import contract

WATCHDOG_SAMPLES = 10
H_S = 0.01


class Controller:
    """Stands in for smc_controller_node: publishes torque commands, watches the
    bridge's /diagnostics and /rig/motor_torque."""

    def __init__(self, domain_id):
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node("test_controller", context=self.context)
        self.pub = self.node.create_publisher(WrenchStamped, contract.TORQUE_COMMAND,
                                              contract.rig_qos())
        self.diagnostics, self.motor = [], []
        self.sample_stamp = None  # the latest sample's: commands carry it (the contract)
        self.node.create_subscription(JointState, contract.ENCODERS, self.on_sample,
                                      contract.rig_qos())
        self.node.create_subscription(DiagnosticArray, contract.DIAGNOSTICS,
                                      lambda m: self.diagnostics.append(m.status[0]), 10)
        self.node.create_subscription(WrenchStamped, contract.MOTOR_TORQUE,
                                      lambda m: self.motor.append(m.wrench.torque.z),
                                      contract.rig_qos())
        self.executor = rclpy.executors.SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def on_sample(self, msg):
        self.sample_stamp = contract.from_stamp(msg.header.stamp)

    def spin(self, seconds):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.005)

    def command(self, torque_nm, seconds):
        """Publish torque_nm every sample period for ``seconds``."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            if self.sample_stamp is not None:
                self.pub.publish(contract.wrench_msg(self.sample_stamp, torque_nm))
            self.spin(H_S)

    def close(self):
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


def wait_for(predicate, controller, timeout_s=30.0):
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if predicate():
            return True
        controller.spin(0.05)
    return False


def start_bridge(tmp_path, env, *ros_args, config_changes=None):
    log_path = tmp_path / "nidaqmx_calls.jsonl"
    config = write_config(tmp_path / "daq.yaml", **(config_changes or {}))
    env = dict(env, PYTHONPATH=f"{FAKE_DIR}{os.pathsep}{env.get('PYTHONPATH', '')}",
               FAKE_NIDAQMX_LOG=str(log_path))
    process = subprocess.Popen(
        ["ros2", "run", "daq_bridge_node", "daq_bridge_node", "--ros-args",
         "-p", f"daq_config:={config}", "-p", "expected_readers:=/rig/encoders=0", *ros_args],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    return process, log_path


def test_watchdog_limits_and_shutdown_on_the_nidaqmx_backend(tmp_path, ros_env):
    process, log_path = start_bridge(tmp_path, ros_env, "-p", "time_mode:=realtime",
                                     "-p", "run.duration_s:=120.0")
    controller = Controller(int(ros_env["ROS_DOMAIN_ID"]))
    try:
        assert wait_for(lambda: controller.pub.get_subscription_count() >= 1, controller)
        assert wait_for(lambda: any(c["verb"] == "start" and c["task"] == "rig_inputs"
                                    for c in read_log(log_path)), controller)
        assert wait_for(lambda: controller.sample_stamp is not None, controller)
        controller.command(75.0, 0.5)   # 50 % of 150 N m: 5 V
        controller.spin(0.5)            # silence: the watchdog trips after 10 samples
        assert wait_for(lambda: any(s.level == DiagnosticStatus.ERROR
                                    for s in controller.diagnostics), controller, 5.0)
        volts = writes(read_log(log_path))
        assert volts[0] == 0.0 and 5.0 in volts and volts[-1] == 0.0  # safe, commands, safe
        assert controller.motor and controller.motor[-1] == 0.0
        controller.command(math.nan, 0.2)  # refused: the watchdog still holds the safe torque
        assert writes(read_log(log_path))[-1] == 0.0
        controller.command(200.0, 0.2)     # clamped to 150 N m: 10 V; the watchdog lets go
        assert writes(read_log(log_path))[-1] == pytest.approx(10.0)
        assert wait_for(lambda: controller.diagnostics[-1].level == DiagnosticStatus.WARN,
                        controller, 5.0)
        status = {kv.key: kv.value for kv in controller.diagnostics[-1].values}
        assert status["watchdog_trips"] == "1" and status["watchdog_tripped"] == "False"
        assert int(status["refused_commands"]) >= 10 and int(status["clamped_commands"]) >= 1
    finally:
        process.send_signal(signal.SIGINT)
        output = process.communicate(timeout=30)[0]
        controller.close()
    assert process.returncode == 0, output
    calls = read_log(log_path)
    last_write = max(i for i, c in enumerate(calls) if c["verb"] == "write")
    assert calls[last_write]["data"] == 0.0  # the safe torque, written last ...
    closes = [i for i, c in enumerate(calls) if c["verb"] == "close"]
    assert len(closes) == 4 and min(closes) > last_write  # ... before the tasks close
    assert f"no torque command for {WATCHDOG_SAMPLES} samples: watchdog wrote the safe torque" \
        in output
    assert "refused a non-finite torque command" in output
    assert "outside [0.0, 150.0] N m: clamped" in output
    assert "watchdog released" in output


def test_lockstep_on_real_hardware_is_refused(tmp_path, ros_env):
    process, _ = start_bridge(tmp_path, ros_env, "-p", "time_mode:=lockstep")
    output = process.communicate(timeout=60)[0]
    assert process.returncode == 2
    assert "time_mode = lockstep: the nidaqmx backend is real hardware" in output


def test_a_bad_daq_config_stops_the_node_naming_the_key(tmp_path, ros_env):
    process, _ = start_bridge(tmp_path, ros_env, "-p", "time_mode:=realtime",
                              config_changes={"safety__watchdog_samples": -3})
    output = process.communicate(timeout=60)[0]
    assert process.returncode == 2
    assert "safety.watchdog_samples = -3 samples: must be > 0" in output


def test_a_missing_driver_stops_the_node_with_the_reason(tmp_path, ros_env):
    env = dict(ros_env, FAKE_NIDAQMX_NO_DRIVER="1")
    process, _ = start_bridge(tmp_path, env, "-p", "time_mode:=realtime")
    controller = Controller(int(ros_env["ROS_DOMAIN_ID"]))
    try:  # (the bridge opens the DAQ once a controller is there)
        output = ""
        assert wait_for(lambda: process.poll() is not None, controller, 60)
        output = process.communicate(timeout=10)[0]
    finally:
        if process.poll() is None:
            process.kill()
        controller.close()
    assert process.returncode == 1, output
    assert "the NI-DAQmx driver is not installed here" in output
