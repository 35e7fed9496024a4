"""Pausing and resuming the player and the recorder, as ros2 bag's are: services
``~/pause``, ``~/resume``, ``~/toggle_paused``, ``~/is_paused`` on the node, and the
space bar in the terminal (unless --disable-keyboard-controls).

rosbag2's services are of rosbag2_interfaces types, which are not in the ROS wheels
(and cannot be built here: no rosidl toolchain). The same services are offered as
std_srvs/srv/Trigger (no request, like rosbag2's Pause/Resume/TogglePaused): the
answer says what happened in ``message``; ``~/is_paused`` answers success = paused.

    ros2 service call /rig_bag_player/resume std_srvs/srv/Trigger
"""

import os
import sys
import threading

from std_srvs.srv import Trigger

SPACE = b" "
CURSOR_UP = b"\x1b[A"
CURSOR_DOWN = b"\x1b[B"
RATE_STEP = 0.1  # rosbag2's cursor-up/down rate change


def add_pause_services(node, pause, resume, is_paused, what, callback_group=None):
    """pause() and resume() return True when they changed something; ``what`` names
    the activity ("playback", "recording") in the answers."""

    def answer(response, success, message):
        response.success, response.message = success, message
        return response

    def on_pause(_, response):
        return answer(response, True, f"{what} paused" if pause() else "already paused")

    def on_resume(_, response):
        return answer(response, True, f"{what} resumed" if resume() else "was not paused")

    def on_toggle(_, response):
        if not resume():
            pause()
        paused = is_paused()
        return answer(response, True, f"{what} paused" if paused else f"{what} resumed")

    def on_is_paused(_, response):
        paused = is_paused()
        return answer(response, paused, "paused" if paused else f"{what} running")

    return [node.create_service(Trigger, f"~/{name}", handler, callback_group=callback_group)
            for name, handler in (("pause", on_pause), ("resume", on_resume),
                                  ("toggle_paused", on_toggle), ("is_paused", on_is_paused))]


class KeyboardControls:
    """rosbag2's keyboard handler: keys read from the terminal on a thread. Nothing
    happens unless stdin is a terminal (a test, a pipe, run_rig.sh)."""

    def __init__(self, logger, bindings):
        """``bindings``: {key bytes: (description, callback)}."""
        self.bindings = bindings
        self._fd, self._saved = _foreground_terminal(), None
        if self._fd is None:
            return
        import termios
        import tty
        try:
            self._saved = termios.tcgetattr(self._fd)
            tty.setcbreak(self._fd)  # one key at a time, no echo
        except termios.error:
            self._fd = None
            return
        for key, (description, _) in bindings.items():
            logger.info(f"Press {_key_name(key)} for {description}")
        threading.Thread(target=self._read, name="keys", daemon=True).start()

    def _read(self):
        while True:
            try:
                data = os.read(self._fd, 16)
            except OSError:
                return
            if not data:
                return
            # a key press (an escape sequence is one read); several pasted at once too
            while data:
                key = next((k for k in self.bindings if data.startswith(k)), None)
                if key is None:
                    data = data[1:]
                    continue
                self.bindings[key][1]()
                data = data[len(key):]

    def close(self):
        if self._saved is not None:
            import termios
            termios.tcsetattr(self._fd, termios.TCSADRAIN, self._saved)
            self._saved = None


def _foreground_terminal():
    """stdin's descriptor if it is a terminal this process has in the foreground: a
    background job (`... &`) must not touch the terminal (SIGTTOU would stop it)."""
    try:
        fd = sys.stdin.fileno()
        return fd if os.isatty(fd) and os.tcgetpgrp(fd) == os.getpgrp() else None
    except (AttributeError, ValueError, OSError):
        return None


def _key_name(key):
    return {SPACE: "SPACE", CURSOR_UP: "CURSOR_UP", CURSOR_DOWN: "CURSOR_DOWN"}.get(key, repr(key))
