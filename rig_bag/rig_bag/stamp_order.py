"""Log times in stamp order, for bags of lockstep runs (``record --log-time stamp``).

In lockstep the stamps are the run's sim time and the recorder's receive time is
not: its readers are served one after another, so one topic can come in seconds of
sim time ahead of another (measured before: log times -1.9 to +5.5 s off the
stamps), and a player replays them that far out of step. Here each message is
logged at its stamp (a /clock message at its clock value; a message without a sim
time stamp at the latest sim time seen) and written in log-time order: a message
is held until every stamped topic has come as far (each topic comes in its own
stamp order), or until it is ``window_ns`` of sim time behind the newest stamp (a
topic that stopped must not hold the rest in memory). The topics to wait for are
named up front (``topics``): a topic whose first messages come late (its first
heartbeat-paced repair, ~0.1 s of wall time, is seconds of sim time at the lockstep
rate) holds the others from the start. A message older than what was already written
is written anyway and counted (``late``).

An event topic (``wait=False``: the controller's parameter changes, one now and then)
is logged at its stamp and written in order too, but never waited for: a topic that
is silent for most of a run would otherwise hold every other until the window.
"""

import heapq


class StampOrder:
    def __init__(self, window_ns, topics=()):
        self.window_ns = window_ns
        self.held = []          # heap of (log time, arrival, topic, data, publish time)
        self.arrivals = 0
        # stamped topic -> its newest log time (-1: none yet, of a topic waited for)
        self.latest = {topic: -1 for topic in topics}
        self.newest_ns = 0      # the newest sim time seen on any topic
        self.written_ns = None  # log time of the last message written
        self.late = 0           # written behind an already written one

    def add(self, topic, data, stamp_ns, wait=True):
        """Hold a message; stamp_ns its sim time stamp, None if it has none; ``wait``:
        its topic comes at every sample, so the others wait for it (not an event's)."""
        if stamp_ns is None:
            log_ns = self.newest_ns
        else:
            log_ns = stamp_ns
            if wait:
                self.latest[topic] = max(self.latest.get(topic, stamp_ns), stamp_ns)
            self.newest_ns = max(self.newest_ns, stamp_ns)
        publish_ns = log_ns if stamp_ns is None else stamp_ns
        heapq.heappush(self.held, (log_ns, self.arrivals, topic, data, publish_ns))
        self.arrivals += 1

    def ready(self, everything=False):
        """(topic, data, log time, publish time) of the messages that may be written
        now, in log-time order; every one held with ``everything`` (the end)."""
        every_topic = min(self.latest.values(), default=self.newest_ns)
        bound = max(every_topic, self.newest_ns - self.window_ns)
        while self.held and (everything or self.held[0][0] <= bound):
            log_ns, _, topic, data, publish_ns = heapq.heappop(self.held)
            if self.written_ns is not None and log_ns < self.written_ns:
                self.late += 1
            else:
                self.written_ns = log_ns
            yield topic, data, log_ns, publish_ns

    def __len__(self):
        return len(self.held)
