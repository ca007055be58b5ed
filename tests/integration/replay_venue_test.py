#!/usr/bin/python3
"""rttlocd on a replay of a real venue (rtt-walks Laboratory, imported at test time, offsets fitted
on another walk), on a private bus with the system bus's policy and the shipped
org.rttloc.Locator1.conf. Clients we did not write read it: busctl, gdbus and python3-dbus. The
fixes are checked against the recording's truth and their signals against its rate; the policy is
checked for an unprivileged uid, for a member of group rttloc and for root."""
import json
import math
import os
import re
import subprocess
import sys
import time
import unittest
import xml.etree.ElementTree as ET

import dbus
import dbus.mainloop.glib
from gi.repository import GLib

sys.path.insert(0, os.path.dirname(__file__))
import harness  # noqa: E402

SPEED = 5.0
WINDOW_S = 8.0
WALK = "213"


def collect_signals(address, seconds):
    """Updated signals (with their arrival time) and Position PropertiesChanged, for `seconds`."""
    dbus.mainloop.glib.DBusGMainLoop(set_as_default=True)
    connection = dbus.bus.BusConnection(address)
    updates, changes = [], []
    connection.add_signal_receiver(
        lambda fix: updates.append((time.monotonic(), {str(k): float(v) for k, v in fix.items()})),
        signal_name="Updated", dbus_interface=harness.POSITION_IFACE, path=harness.POSITION)
    connection.add_signal_receiver(
        lambda interface, changed, invalidated: changes.append((str(interface), sorted(map(str, changed)))),
        signal_name="PropertiesChanged", dbus_interface="org.freedesktop.DBus.Properties",
        path=harness.POSITION)
    loop = GLib.MainLoop()
    GLib.timeout_add(int(seconds * 1000), loop.quit)
    loop.run()
    connection.close()
    return updates, changes


def canonical_interfaces(xml_text):
    """{interface: sorted member descriptions} for our interfaces, argument names left out."""
    out = {}
    for interface in ET.fromstring(xml_text).findall("interface"):
        name = interface.get("name")
        if not name.startswith("org.rttloc."):
            continue
        members = []
        for member in interface:
            args = [(a.get("type"), a.get("direction")) for a in member.findall("arg")]
            annotations = [(a.get("name"), a.get("value")) for a in member.findall("annotation")]
            members.append((member.tag, member.get("name"), member.get("type"), member.get("access"),
                            tuple(args), tuple(annotations)))
        out[name] = sorted(members, key=str)
    return out


class ReplayVenueTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.venue = harness.Venue("Laboratory", fit_walk="113")
        cls.replay = cls.venue.replay(WALK)
        cls.bus = harness.Bus("system", rttloc_group=True)
        cls.daemon = harness.Daemon(cls.bus, [
            "--backend", "replay", "--replay", cls.replay,
            "--site", cls.venue.calibrated_site, "--speed", str(SPEED)])
        cls.updates, cls.changes = collect_signals(cls.bus.address, WINDOW_S)
        cls.range_times, truth = harness.read_replay(cls.replay)
        cls.truth = {round(t, 6): (x, y) for t, x, y in truth}

    @classmethod
    def tearDownClass(cls):
        code = cls.daemon.stop()
        log = cls.daemon.read_log()
        cls.bus.close()
        cls.venue.close()
        if code != 0:
            raise AssertionError(f"rttlocd exited with {code} on SIGTERM: {log}")

    def busctl(self, *args, user=None):
        cmd = ["busctl", f"--address={self.bus.address}", "--json=short"] + list(args)
        return harness.run(harness.as_nobody(cmd) if user == "nobody" else cmd, timeout=20)

    def test_busctl_reads_the_fix_struct_and_get_position(self):
        result = self.busctl("get-property", harness.BUS_NAME, harness.POSITION,
                             harness.POSITION_IFACE, "Fix")
        self.assertEqual(result.returncode, 0, result.stderr)
        fix = json.loads(result.stdout)
        self.assertEqual(fix["type"], "(tdddiddddu)")
        timestamp, x, y, _, level, accuracy, latitude, _, altitude, used = fix["data"]
        self.assertAlmostEqual(timestamp / 1e6, time.time(), delta=30)
        self.assertEqual(level, 0)
        self.assertGreater(accuracy, 0)
        self.assertLess(accuracy, 20)
        self.assertGreaterEqual(used, 2)
        self.assertEqual(latitude, -1.7976931348623157e308)  # not georeferenced: GeoClue's sentinel
        self.assertEqual(altitude, -1.7976931348623157e308)
        site = harness.read_json(self.venue.calibrated_site)
        self.assertTrue(site["bounds"]["min"][0] - 5 <= x <= site["bounds"]["max"][0] + 5)
        self.assertTrue(site["bounds"]["min"][1] - 5 <= y <= site["bounds"]["max"][1] + 5)

        result = self.busctl("call", harness.BUS_NAME, harness.ROOT, harness.MANAGER_IFACE,
                             "GetPosition")
        self.assertEqual(result.returncode, 0, result.stderr)
        reply = json.loads(result.stdout)
        self.assertEqual(reply["type"], "a{sv}")
        keys = set(reply["data"][0].keys())
        self.assertTrue({"X", "Y", "Z", "Level", "Accuracy", "Latitude", "Longitude",
                         "TimestampUSec", "UsedAps"} <= keys, keys)

    def test_gdbus_reads_the_manager_and_the_position(self):
        result = harness.run(["gdbus", "call", "--address", self.bus.address, "--dest",
                              harness.BUS_NAME, "--object-path", harness.ROOT, "--method",
                              harness.MANAGER_IFACE + ".GetPosition"], timeout=20)
        self.assertEqual(result.returncode, 0, result.stderr)
        x = float(re.search(r"'X': <([-0-9.e+]+)>", result.stdout).group(1))
        accuracy = float(re.search(r"'Accuracy': <([-0-9.e+]+)>", result.stdout).group(1))
        self.assertTrue(math.isfinite(x))
        self.assertGreater(accuracy, 0)
        result = harness.run(["gdbus", "call", "--address", self.bus.address, "--dest",
                              harness.BUS_NAME, "--object-path", harness.ROOT, "--method",
                              "org.freedesktop.DBus.Properties.Get", harness.MANAGER_IFACE, "State"],
                             timeout=20)
        self.assertEqual(result.returncode, 0, result.stderr)
        self.assertIn("'ranging'", result.stdout)
        # A recording does not say which Wi-Fi device it was, and rttlocctl status says nothing.
        result = harness.run(["gdbus", "call", "--address", self.bus.address, "--dest",
                              harness.BUS_NAME, "--object-path", harness.ROOT, "--method",
                              "org.freedesktop.DBus.Properties.Get", harness.MANAGER_IFACE,
                              "DeviceIdentity"], timeout=20)
        self.assertEqual(result.returncode, 0, result.stderr)
        self.assertEqual(result.stdout.strip(), "(<''>,)")
        status = harness.ctl(self.bus, "status")
        self.assertEqual(status.returncode, 0, status.stderr)
        self.assertNotIn("Radio:", status.stdout)

    def test_python_dbus_sees_one_properties_changed_per_updated(self):
        self.assertGreater(len(self.updates), 20)
        position_changes = [names for interface, names in self.changes
                            if interface == harness.POSITION_IFACE]
        self.assertLessEqual(abs(len(position_changes) - len(self.updates)), 2,
                             (len(position_changes), len(self.updates)))
        for names in position_changes:
            self.assertEqual(names, ["Accuracy", "Altitude", "Fix", "Latitude", "Level",
                                     "Longitude", "TimestampUSec", "X", "Y", "Z"])

    def test_signals_arrive_at_the_replays_rate(self):
        first_arrival, first = self.updates[0]
        last_arrival, last = self.updates[-1]
        source_span = last["SourceTimeSec"] - first["SourceTimeSec"]
        wall_span = last_arrival - first_arrival
        self.assertAlmostEqual(source_span / wall_span, SPEED, delta=0.15 * SPEED)
        # Each recorded range epoch in the span answers one request: one fix, one signal.
        epochs = [t for t in self.range_times
                  if first["SourceTimeSec"] - 1e-6 <= t <= last["SourceTimeSec"] + 1e-6]
        self.assertGreaterEqual(len(self.updates), 0.85 * len(epochs), (len(self.updates), len(epochs)))
        self.assertLessEqual(len(self.updates), len(epochs) + 1)

    def test_position_is_within_the_reported_accuracy_most_of_the_time(self):
        start = self.updates[0][1]["SourceTimeSec"] + 10.0  # after the filter has converged
        fixes = [u for _, u in self.updates if u["SourceTimeSec"] >= start]
        self.assertGreater(len(fixes), 20)
        checked = 0
        for fix in fixes:
            truth = self.truth.get(round(fix["SourceTimeSec"], 6))
            if truth is None:
                continue
            # The published truth and error are the recording's, not the daemon's opinion.
            self.assertAlmostEqual(fix["TruthX"], truth[0], places=6)
            self.assertAlmostEqual(fix["ErrorMeters"],
                                   math.hypot(fix["X"] - truth[0], fix["Y"] - truth[1]), places=6)
            checked += 1
        self.assertGreater(checked, 0.9 * len(fixes))
        within = sum(1 for f in fixes if f["ErrorMeters"] <= f["Accuracy"])
        print(f"\n{within} of {len(fixes)} fixes within their accuracy radius", file=sys.stderr)
        self.assertGreater(within / len(fixes), 0.5,
                           f"{within} of {len(fixes)} fixes within their accuracy radius")

    def test_introspection_matches_the_xml_in_the_tree(self):
        want = canonical_interfaces(harness.read_text(
            os.path.join(harness.SOURCE_DIR, "systemd", "org.rttloc.Locator1.xml")))
        connection = self.bus.connect()
        managed = connection.get_object(harness.BUS_NAME, harness.ROOT).GetManagedObjects(
            dbus_interface="org.freedesktop.DBus.ObjectManager")
        ap_path = next(str(p) for p, ifaces in managed.items() if harness.AP_IFACE in ifaces)
        seen = {}
        for path in (harness.ROOT, harness.POSITION, ap_path):
            text = connection.get_object(harness.BUS_NAME, path).Introspect(
                dbus_interface="org.freedesktop.DBus.Introspectable")
            seen.update(canonical_interfaces(text))
        connection.close()
        for interface in ("org.rttloc.Locator1.Manager", "org.rttloc.Locator1.Position",
                          "org.rttloc.Locator1.AccessPoint"):
            self.assertEqual(seen.get(interface), want[interface], interface)

    def test_access_points_are_the_sites_bssids_in_known_states(self):
        connection = self.bus.connect()
        managed = connection.get_object(harness.BUS_NAME, harness.ROOT).GetManagedObjects(
            dbus_interface="org.freedesktop.DBus.ObjectManager")
        connection.close()
        site = harness.read_json(self.venue.calibrated_site)
        bssids = {b for ap in site["aps"] for b in ap["bssids"]}
        aps = [ifaces[harness.AP_IFACE] for ifaces in managed.values() if harness.AP_IFACE in ifaces]
        self.assertGreater(len(aps), 0)
        for ap in aps:
            self.assertIn(str(ap["Address"]), bssids)
            self.assertIn(str(ap["State"]), {"responding", "not-responding", "candidate", "unusable"})
            self.assertEqual(str(ap["Band"]), "5g-low")
        self.assertTrue(any(str(ap["State"]) == "responding" for ap in aps))
        result = harness.ctl(self.bus, "aps")
        self.assertEqual(result.returncode, 0, result.stderr)
        self.assertIn("responding", result.stdout)

    def test_an_unprivileged_uid_is_denied_and_root_is_not(self):
        denied = self.busctl("get-property", harness.BUS_NAME, harness.POSITION,
                             harness.POSITION_IFACE, "X", user="nobody")
        self.assertNotEqual(denied.returncode, 0)
        self.assertIn("Access denied", denied.stderr)
        denied = harness.ctl(self.bus, "position", user="nobody")
        self.assertEqual(denied.returncode, 1)
        self.assertEqual(len(denied.stderr.strip().splitlines()), 1, denied.stderr)
        self.assertIn("access denied", denied.stderr)
        denied = harness.run(harness.as_nobody(
            ["gdbus", "call", "--address", self.bus.address, "--dest", harness.BUS_NAME,
             "--object-path", harness.ROOT, "--method", harness.MANAGER_IFACE + ".Reload"]))
        self.assertNotEqual(denied.returncode, 0)
        self.assertIn("AccessDenied", denied.stderr)
        # Introspection stays open to everyone.
        allowed = harness.run(harness.as_nobody(
            ["gdbus", "introspect", "--address", self.bus.address, "--dest", harness.BUS_NAME,
             "--object-path", harness.POSITION]))
        self.assertEqual(allowed.returncode, 0, allowed.stderr)
        self.assertIn("org.rttloc.Locator1.Position", allowed.stdout)
        # Signals carry the position too: nobody receives none while root receives them.
        listener = ("import dbus, dbus.mainloop.glib, sys\n"
                    "from gi.repository import GLib\n"
                    "dbus.mainloop.glib.DBusGMainLoop(set_as_default=True)\n"
                    "c = dbus.bus.BusConnection(sys.argv[1]); n = [0]\n"
                    "c.add_signal_receiver(lambda *a: n.__setitem__(0, n[0] + 1),"
                    " signal_name='Updated', path='/org/rttloc/Locator1/Position')\n"
                    "l = GLib.MainLoop(); GLib.timeout_add(2000, l.quit); l.run(); print(n[0])\n")
        nobody = harness.spawn(harness.as_nobody([sys.executable, "-c", listener, self.bus.address]),
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        root = harness.run([sys.executable, "-c", listener, self.bus.address], timeout=20)
        out, err = nobody.communicate(timeout=20)
        self.assertEqual(nobody.returncode, 0, err)
        self.assertEqual(int(out), 0)
        self.assertGreater(int(root.stdout), 5)
        allowed = harness.ctl(self.bus, "position", "--json")
        self.assertEqual(allowed.returncode, 0, allowed.stderr)
        self.assertIn("Accuracy", json.loads(allowed.stdout))

    def ap_path(self):
        connection = self.bus.connect()
        managed = connection.get_object(harness.BUS_NAME, harness.ROOT).GetManagedObjects(
            dbus_interface="org.freedesktop.DBus.ObjectManager")
        connection.close()
        return next(str(p) for p, ifaces in managed.items() if harness.AP_IFACE in ifaces)

    def test_an_unprivileged_uid_is_denied_the_access_points(self):
        ap_path = self.ap_path()
        denied = self.busctl("get-property", harness.BUS_NAME, ap_path, harness.AP_IFACE,
                             "LastRangeMeters", user="nobody")
        self.assertNotEqual(denied.returncode, 0)
        self.assertIn("Access denied", denied.stderr)
        denied = self.busctl("call", harness.BUS_NAME, harness.ROOT,
                             "org.freedesktop.DBus.ObjectManager", "GetManagedObjects",
                             user="nobody")
        self.assertNotEqual(denied.returncode, 0)
        self.assertIn("Access denied", denied.stderr)
        denied = harness.ctl(self.bus, "aps", user="nobody")
        self.assertEqual(denied.returncode, 1)
        self.assertEqual(len(denied.stderr.strip().splitlines()), 1, denied.stderr)
        self.assertIn("access denied", denied.stderr)
        self.assertEqual(denied.stdout, "")

    def test_a_member_of_group_rttloc_reads_the_position_and_the_access_points(self):
        gid = self.bus.rttloc_gid
        if gid is None:
            self.skipTest(self.bus.rttloc_note)
        print(f"\ngroup rttloc: {self.bus.rttloc_note}", file=sys.stderr)

        def member(cmd):
            return harness.run(harness.as_group_member(cmd, gid), timeout=20)

        busctl = ["busctl", f"--address={self.bus.address}", "--json=short"]
        ctl = [harness.RTTLOCCTL, "--bus", self.bus.address]
        result = member(busctl + ["get-property", harness.BUS_NAME, harness.POSITION,
                                  harness.POSITION_IFACE, "X"])
        self.assertEqual(result.returncode, 0, result.stderr)
        self.assertEqual(json.loads(result.stdout)["type"], "d")
        result = member(ctl + ["position", "--json"])
        self.assertEqual(result.returncode, 0, result.stderr)
        self.assertIn("Accuracy", json.loads(result.stdout))
        ap_path = self.ap_path()
        result = member(busctl + ["get-property", harness.BUS_NAME, ap_path, harness.AP_IFACE,
                                  "Address"])
        self.assertEqual(result.returncode, 0, result.stderr)
        self.assertRegex(json.loads(result.stdout)["data"], r"^([0-9a-f]{2}:){5}[0-9a-f]{2}$")
        result = member(busctl + ["call", harness.BUS_NAME, harness.ROOT,
                                  "org.freedesktop.DBus.ObjectManager", "GetManagedObjects"])
        self.assertEqual(result.returncode, 0, result.stderr)
        self.assertIn(harness.AP_IFACE, result.stdout)
        result = member(ctl + ["aps"])
        self.assertEqual(result.returncode, 0, result.stderr)
        self.assertIn("responding", result.stdout)
        # The Updated signals reach members too.
        listener = ("import dbus, dbus.mainloop.glib, sys\n"
                    "from gi.repository import GLib\n"
                    "dbus.mainloop.glib.DBusGMainLoop(set_as_default=True)\n"
                    "c = dbus.bus.BusConnection(sys.argv[1]); n = [0]\n"
                    "c.add_signal_receiver(lambda *a: n.__setitem__(0, n[0] + 1),"
                    " signal_name='Updated', path='/org/rttloc/Locator1/Position')\n"
                    "l = GLib.MainLoop(); GLib.timeout_add(2000, l.quit); l.run(); print(n[0])\n")
        result = member([sys.executable, "-c", listener, self.bus.address])
        self.assertEqual(result.returncode, 0, result.stderr)
        self.assertGreater(int(result.stdout), 5)
        # Membership reads; changing state stays for root and rttlocd's user (the daemon checks).
        result = member(["gdbus", "call", "--address", self.bus.address, "--dest",
                         harness.BUS_NAME, "--object-path", harness.ROOT, "--method",
                         harness.MANAGER_IFACE + ".Reload"])
        self.assertNotEqual(result.returncode, 0)
        self.assertIn("AccessDenied", result.stderr)
        result = member(ctl + ["offsets", "--forget"])
        self.assertEqual(result.returncode, 1, result.stdout)
        self.assertRegex(result.stderr, r"^rttlocctl: access denied by rttlocd: ForgetOffsets is "
                                        r"for root \(or rttlocd's own user\), not uid \d+")

    def test_rttlocctl_draws_the_map(self):
        svg = os.path.join(self.venue.dir, "map.svg")
        result = harness.ctl(self.bus, "map", "--svg", svg)
        self.assertEqual(result.returncode, 0, result.stderr)
        self.assertIn("wrote " + svg, result.stdout)
        text = harness.read_text(svg)
        self.assertTrue(text.startswith("<?xml") or text.startswith("<svg"), text[:100])
        self.assertIn("</svg>", text)
        self.assertIn("Laboratory", text)


class FastReplayTest(unittest.TestCase):
    """At 100 times real time (hundreds of fixes a second) the once-a-second refresh of the State
    and the AccessPoint objects still happens."""

    def test_state_and_access_points_keep_up_with_a_fast_replay(self):
        venue = harness.Venue("Laboratory", fit_walk="113")
        bus = harness.Bus("session")
        try:
            daemon = harness.Daemon(bus, ["--backend", "replay", "--replay", venue.replay("124"),
                                          "--site", venue.calibrated_site, "--speed", "100"])
            time.sleep(3.0)
            connection = bus.connect()
            root = connection.get_object(harness.BUS_NAME, harness.ROOT)
            state = root.Get(harness.MANAGER_IFACE, "State",
                             dbus_interface="org.freedesktop.DBus.Properties")
            managed = root.GetManagedObjects(dbus_interface="org.freedesktop.DBus.ObjectManager")
            connection.close()
            self.assertEqual(str(state), "ranging")
            aps = [i[harness.AP_IFACE] for i in managed.values() if harness.AP_IFACE in i]
            self.assertGreater(len(aps), 0)
            self.assertTrue(any(str(ap["State"]) == "responding" for ap in aps))
            self.assertEqual(daemon.stop(), 0, daemon.read_log())
        finally:
            bus.close()
            venue.close()


if __name__ == "__main__":
    unittest.main()
