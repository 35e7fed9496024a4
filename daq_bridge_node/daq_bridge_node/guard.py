"""Hardware-side safety of the DAQ bridge, ROS-free: what may be written to the
converter, and the command watchdog.

- a non-finite command is refused (nothing is written; the converter holds);
- a command outside [min_torque_nm, max_torque_nm] is clamped to the limit;
- after watchdog_samples samples without a valid command the safe torque is written,
  until commands return.
"""

import math


class CommandGuard:
    def __init__(self, safety):
        self.safety = safety
        self.refused = 0          # non-finite commands
        self.clamped = 0          # commands outside the limits
        self.trips = 0            # times the watchdog wrote the safe torque
        self.tripped = False
        self.silent_samples = 0   # samples since the last valid command
        self.commanded = False    # a valid command came in this sample
        self.released_now = False # the last admitted command ended a watchdog trip

    def admit(self, command_nm):
        """(torque to write or None if refused, what was wrong or None)."""
        if not math.isfinite(command_nm):
            self.refused += 1
            return None, f"refused a non-finite torque command ({command_nm})"
        low, high = self.safety.min_torque_nm, self.safety.max_torque_nm
        problem = None
        if not low <= command_nm <= high:
            self.clamped += 1
            problem = (f"torque command {command_nm:.3f} N m outside [{low}, {high}] N m: "
                       "clamped")
            command_nm = min(high, max(low, command_nm))
        self.commanded = True
        self.silent_samples = 0
        self.released_now = self.tripped  # the watchdog lets go at this command
        self.tripped = False
        return command_nm, problem

    def end_of_sample(self):
        """Count a sample without a valid command; True when the watchdog trips now (the
        caller then writes safety.safe_torque_nm)."""
        if self.commanded:
            self.commanded = False
            return False
        self.silent_samples += 1
        if not self.tripped and self.silent_samples >= self.safety.watchdog_samples:
            self.tripped = True
            self.trips += 1
            return True
        return False
