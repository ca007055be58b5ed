#!/usr/bin/python3
"""`rttlocctl watch` carries on across a kill -9 and restart of rttlocd, and ends cleanly on
Ctrl-C (SIGINT)."""
import os
import selectors
import signal
import subprocess
import sys
import time
import unittest

sys.path.insert(0, os.path.dirname(__file__))
import harness  # noqa: E402

DAEMON_ARGS = ["--backend", "sim", "--speed", "3"]


class LineReader:
    """Non-blocking line reader over a child's pipes."""

    def __init__(self, proc):
        self.proc = proc
        self.selector = selectors.DefaultSelector()
        self.buffers = {}
        self.lines = {"stdout": [], "stderr": []}
        for name in ("stdout", "stderr"):
            stream = getattr(proc, name)
            os.set_blocking(stream.fileno(), False)
            self.selector.register(stream, selectors.EVENT_READ, name)
            self.buffers[name] = b""

    def pump(self, timeout):
        for key, _ in self.selector.select(timeout):
            data = key.fileobj.read()
            if not data:
                self.selector.unregister(key.fileobj)
                continue
            self.buffers[key.data] += data
            *complete, self.buffers[key.data] = self.buffers[key.data].split(b"\n")
            self.lines[key.data] += [line.decode() for line in complete]

    def wait_until(self, predicate, timeout, what):
        deadline = time.monotonic() + timeout
        while not predicate():
            if time.monotonic() > deadline:
                raise AssertionError(f"timed out waiting for {what}: {self.lines}")
            self.pump(0.1)


class RestartTest(unittest.TestCase):
    def setUp(self):
        self.bus = harness.Bus("session")

    def tearDown(self):
        self.bus.close()

    def test_watch_carries_on_after_kill_9_and_restart(self):
        daemon = harness.Daemon(self.bus, DAEMON_ARGS)
        watch = harness.spawn([harness.RTTLOCCTL, "--bus", self.bus.address, "watch"],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        reader = LineReader(watch)
        reader.wait_until(lambda: len(reader.lines["stdout"]) >= 3, 60, "three fixes")
        daemon.proc.kill()  # SIGKILL: no goodbye on the bus
        daemon.proc.wait(timeout=10)
        self.bus.wait_for_owner(False, timeout=10)
        reader.wait_until(lambda: any("has gone" in l for l in reader.lines["stderr"]), 10,
                          "the watch noticing")
        before = len(reader.lines["stdout"])

        restarted = harness.Daemon(self.bus, DAEMON_ARGS)
        reader.wait_until(lambda: any("is back" in l for l in reader.lines["stderr"]), 10,
                          "the watch seeing the daemon back")
        reader.wait_until(lambda: len(reader.lines["stdout"]) >= before + 3, 60,
                          "three fixes after the restart")
        for line in reader.lines["stdout"]:
            self.assertRegex(line, r"^\d\d:\d\d:\d\d\.\d{3} x=-?\d+\.\d\d y=-?\d+\.\d\d level=\d+ "
                                   r"accuracy=\d+\.\d\d aps=\d+ error=\d+\.\d\d$")

        self.assertEqual(harness.stop(watch, signal.SIGINT, timeout=5), 0)
        self.assertEqual(restarted.stop(), 0, restarted.read_log())

    def test_watch_waits_for_a_daemon_that_is_not_there_yet(self):
        watch = harness.spawn([harness.RTTLOCCTL, "--bus", self.bus.address, "watch"],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        reader = LineReader(watch)
        reader.wait_until(lambda: any("not running" in l for l in reader.lines["stderr"]), 10,
                          "the watch saying it waits")
        daemon = harness.Daemon(self.bus, DAEMON_ARGS)
        reader.wait_until(lambda: len(reader.lines["stdout"]) >= 2, 60, "fixes")
        self.assertEqual(harness.stop(watch, signal.SIGTERM, timeout=5), 0)
        self.assertEqual(daemon.stop(), 0, daemon.read_log())


if __name__ == "__main__":
    unittest.main()
