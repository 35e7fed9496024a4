"""The DAQ as daq_bridge_node's two threads share it, ROS-free: the lifecycle
transitions (service thread) connect it, write the safe torque and close it; the
run (main thread) starts its sample clock, reads and writes. One lock: one DAQ call
at a time. ``writing`` is the node's active state: once it is off, the run's reads
and writes do nothing, so that no command follows the safe torque.
"""

import threading

from .backends import make_backend


class DaqSession:
    def __init__(self, config, params, realtime):
        self.config, self.params, self.realtime = config, params, realtime
        self.safe_torque_nm = config.safety.safe_torque_nm
        self.lock = threading.Lock()
        self.backend = None     # made by connect() (a failed connect releases what it opened)
        self.connected = False
        self.writing = False

    # -- transitions ----------------------------------------------------------------
    def connect(self):
        """A new backend, its channels made and the safe torque written (the sample
        clock waits for start()). Raises DaqError."""
        backend = make_backend(self.config, self.params, realtime=self.realtime)
        with self.lock:
            backend.connect()
            self.backend, self.connected = backend, True

    def describe(self):
        return make_backend(self.config, self.params, realtime=self.realtime).describe()

    def stop_writing(self):
        """No command from now on, and the safe torque written. Raises DaqError."""
        with self.lock:
            self.writing = False
            self.backend.write(self.safe_torque_nm)

    def close(self):
        """Stop writing, then the safe torque and the DAQ closed (the backend's close:
        released even if the write raises); False if it was not open."""
        with self.lock:
            self.writing = False
            if not self.connected:
                return False
            self.connected = False
            self.backend.close(write_safe=True)
            return True

    # -- the run --------------------------------------------------------------------
    def start(self):
        """Start the sample clock; False if no longer writing."""
        with self.lock:
            if self.writing:
                self.backend.start()
            return self.writing

    def read(self):
        """The next sample, or None once no longer writing."""
        with self.lock:
            return self.backend.read() if self.writing else None

    def write(self, torque_nm):
        with self.lock:
            if self.writing:  # (a transition may have just ended that)
                self.backend.write(torque_nm)

    # -- state ----------------------------------------------------------------------
    def late_samples(self):
        return getattr(self.backend, "late_samples", 0)

    def applied_torque_nm(self):
        return self.backend.applied_torque_nm() if self.backend is not None else None
