#!/usr/bin/python3
"""SIGHUP and Manager.Reload read the configuration and the site again; a broken file is refused
with the running configuration kept; Reload checks its caller in the daemon (root or the daemon's
own user), even on a bus whose policy lets everyone call."""
import os
import shutil
import signal
import sys
import tempfile
import time
import unittest

import dbus

sys.path.insert(0, os.path.dirname(__file__))
import harness  # noqa: E402


class ReloadTest(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.mkdtemp(prefix="rttloc-reload-")
        self.conf = os.path.join(self.dir, "rttlocd.conf")
        self.write_conf("[Daemon]\nBackend=sim\nSpeed=2\n")
        self.bus = harness.Bus("session")
        self.daemon = harness.Daemon(self.bus, ["--config", self.conf])
        self.connection = self.bus.connect()
        self.manager = self.connection.get_object(harness.BUS_NAME, harness.ROOT)

    def tearDown(self):
        self.connection.close()
        code = self.daemon.stop()
        self.bus.close()
        shutil.rmtree(self.dir, ignore_errors=True)
        self.assertEqual(code, 0)

    def write_conf(self, text):
        with open(self.conf, "w") as f:
            f.write(text)

    def manager_property(self, name):
        return str(self.manager.Get(harness.MANAGER_IFACE, name,
                                    dbus_interface="org.freedesktop.DBus.Properties"))

    def test_reload_applies_a_good_file_and_refuses_a_broken_one(self):
        self.assertIn("Box store", self.manager_property("SiteName"))
        self.write_conf("[Daemon]\nBackend=sim\nSimScenario=hotel\n")
        self.manager.Reload(dbus_interface=harness.MANAGER_IFACE)
        self.assertIn("otel", self.manager_property("SiteName"))

        self.write_conf("[Daemon]\nBackend=sim\n[Ranging]\nRateHz=0\n")
        with self.assertRaises(dbus.exceptions.DBusException) as raised:
            self.manager.Reload(dbus_interface=harness.MANAGER_IFACE)
        self.assertEqual(raised.exception.get_dbus_name(), "org.rttloc.Locator1.Error.InvalidConfig")
        self.assertIn(self.conf, raised.exception.get_dbus_message())
        self.assertIn("otel", self.manager_property("SiteName"))  # still running the last good one

        self.write_conf("[Daemon]\nBackend=sim\n")  # SIGHUP does the same
        self.daemon.proc.send_signal(signal.SIGHUP)
        deadline = time.monotonic() + 10
        while "Box store" not in self.manager_property("SiteName"):
            self.assertLess(time.monotonic(), deadline, self.daemon.read_log())
            time.sleep(0.1)
        self.assertIn("reload failed, keeping the running configuration", self.daemon.read_log())

    def test_reload_reads_the_drop_ins_too(self):
        # rttlocd.conf.d/*.conf, after the file and in name order (docs/daemon.md).
        drop_ins = self.conf + ".d"
        os.mkdir(drop_ins)
        with open(os.path.join(drop_ins, "50-hotel.conf"), "w") as f:
            f.write("[Daemon]\nSimScenario=hotel\n")
        self.manager.Reload(dbus_interface=harness.MANAGER_IFACE)
        self.assertIn("otel", self.manager_property("SiteName"))
        with open(os.path.join(drop_ins, "60-broken.conf"), "w") as f:
            f.write("[Daemon]\nSimScenario=castle\n")
        with self.assertRaises(dbus.exceptions.DBusException) as raised:
            self.manager.Reload(dbus_interface=harness.MANAGER_IFACE)
        self.assertIn("60-broken.conf:2", raised.exception.get_dbus_message())
        self.assertIn("otel", self.manager_property("SiteName"))
        printed = harness.run([harness.RTTLOCD, "--config", self.conf, "--print-config"])
        self.assertNotEqual(printed.returncode, 0)
        os.remove(os.path.join(drop_ins, "60-broken.conf"))
        printed = harness.run([harness.RTTLOCD, "--config", self.conf, "--print-config"])
        self.assertEqual(printed.returncode, 0, printed.stderr)
        self.assertIn(f"# read {self.conf}, {drop_ins}/50-hotel.conf\n", printed.stdout)
        self.assertIn("[Daemon] SimScenario=hotel\n", printed.stdout)

    def test_reload_is_refused_to_other_users_by_the_daemon_itself(self):
        # The session bus's policy lets nobody call; the daemon's own check must refuse.
        result = harness.run(harness.as_nobody(
            ["gdbus", "call", "--address", self.bus.address, "--dest", harness.BUS_NAME,
             "--object-path", harness.ROOT, "--method", harness.MANAGER_IFACE + ".Reload"]))
        self.assertNotEqual(result.returncode, 0)
        self.assertIn("org.freedesktop.DBus.Error.AccessDenied", result.stderr)
        self.assertIn("Reload is for root", result.stderr)
        # Reading is the policy's business: on this bus nobody may read.
        result = harness.ctl(self.bus, "status", user="nobody")
        self.assertEqual(result.returncode, 0, result.stderr)


class BusSelectionTest(unittest.TestCase):
    """--bus system and --bus session find their bus as libsystemd does: through
    $DBUS_SYSTEM_BUS_ADDRESS and $DBUS_SESSION_BUS_ADDRESS (here pointing at private buses)."""

    def test_system_and_session_buses_by_name(self):
        for kind, variable in (("system", "DBUS_SYSTEM_BUS_ADDRESS"),
                               ("session", "DBUS_SESSION_BUS_ADDRESS")):
            bus = harness.Bus(kind)
            try:
                env = {variable: bus.address}
                daemon = harness.Daemon(bus, ["--backend", "sim"], env=env, bus_arg=kind)
                result = harness.run([harness.RTTLOCCTL, "--bus", kind, "status"],
                                     env=dict(os.environ, **env))
                self.assertEqual(result.returncode, 0, result.stderr)
                self.assertIn(f"on the {kind} bus", result.stdout)
                self.assertEqual(daemon.stop(), 0, daemon.read_log())
            finally:
                bus.close()


if __name__ == "__main__":
    unittest.main()
