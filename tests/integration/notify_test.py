#!/usr/bin/python3
"""rttlocd speaks the sd_notify protocol as Type=notify wants: READY=1 only once the bus name is
owned, STATUS= lines, WATCHDOG=1 at half of $WATCHDOG_USEC, RELOADING=1 then READY=1 on SIGHUP,
STOPPING=1 and exit 0 on SIGTERM."""
import os
import signal
import sys
import unittest

sys.path.insert(0, os.path.dirname(__file__))
import harness  # noqa: E402


class NotifyTest(unittest.TestCase):
    def setUp(self):
        self.bus = harness.Bus("session")
        self.notify = harness.NotifySocket(self.bus.dir)

    def tearDown(self):
        self.notify.close()
        self.bus.close()

    def test_ready_status_watchdog_reload_stopping(self):
        daemon = harness.Daemon(self.bus, ["--backend", "sim", "--speed", "2"], wait=False,
                                env={"NOTIFY_SOCKET": self.notify.path, "WATCHDOG_USEC": "1000000"})
        ready, _ = self.notify.wait_for(lambda m: "READY=1" in m, 30)
        self.assertIsNotNone(ready, daemon.read_log())
        self.assertTrue(self.bus.has_owner(), "READY=1 came before the name was owned")
        self.assertIn("STATUS=", ready)

        ranging, seen = self.notify.wait_for(lambda m: m.startswith("STATUS=ranging"), 30)
        self.assertIsNotNone(ranging, seen)
        self.assertRegex(ranging, r"^STATUS=ranging \d+ APs, fix \+-\d+\.\d m$")
        _, seen = self.notify.wait_for(lambda m: False, 2.2)
        self.assertGreaterEqual(seen.count("WATCHDOG=1"), 3, seen)  # every 0.5 s

        daemon.proc.send_signal(signal.SIGHUP)
        reloading, seen = self.notify.wait_for(lambda m: "RELOADING=1" in m, 10)
        self.assertIsNotNone(reloading, seen)
        ready, seen = self.notify.wait_for(lambda m: "READY=1" in m, 10)
        self.assertIsNotNone(ready, seen)

        daemon.proc.send_signal(signal.SIGTERM)
        stopping, seen = self.notify.wait_for(lambda m: "STOPPING=1" in m, 10)
        self.assertIsNotNone(stopping, seen)
        self.assertEqual(daemon.proc.wait(timeout=10), 0, daemon.read_log())


if __name__ == "__main__":
    unittest.main()
