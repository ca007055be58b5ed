#!/usr/bin/python3
"""Bad input stops rttlocd before it touches the bus: a non-zero exit and one line naming the file,
line and key (configuration) or the file and what is wrong (site, recording, options). A backend
that cannot range here is not bad input: rttlocd stays up and says why."""
import os
import shutil
import sys
import tempfile
import unittest

sys.path.insert(0, os.path.dirname(__file__))
import harness  # noqa: E402

SITE = os.path.join(harness.SOURCE_DIR, "etc", "sites", "boxstore.site.json")


class BadInputTest(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.mkdtemp(prefix="rttloc-bad-")

    def tearDown(self):
        shutil.rmtree(self.dir, ignore_errors=True)

    def write(self, name, text):
        path = os.path.join(self.dir, name)
        with open(path, "w") as f:
            f.write(text)
        return path

    def assertFailsWithOneLine(self, args, *fragments):
        # The bus is never reached: an address nobody listens on proves it.
        if "--config" not in args:
            args = ["--config", "/dev/null"] + args
        result = harness.run([harness.RTTLOCD, "--bus", "unix:path=" + self.dir + "/nobus"] + args,
                             timeout=30)
        self.assertNotEqual(result.returncode, 0, result.stderr)
        lines = result.stderr.strip().splitlines()
        self.assertEqual(len(lines), 1, result.stderr)
        for fragment in fragments:
            self.assertIn(fragment, lines[0])
        self.assertEqual(result.stdout, "")

    def test_unknown_configuration_key(self):
        conf = self.write("a.conf", "[Daemon]\nBackend=sim\n\n[Grid]\nCellMeter=0.5\n")
        self.assertFailsWithOneLine(["--config", conf], conf + ":5", "[Grid] CellMeter",
                                    "unknown key")

    def test_bad_configuration_value(self):
        conf = self.write("b.conf", "[Ranging]\nRateHz=fast\n")
        self.assertFailsWithOneLine(["--config", conf], conf + ":2", "RateHz", "not a number")
        conf = self.write("c.conf", "[Daemon]\nBackend=wifi\n")
        self.assertFailsWithOneLine(["--config", conf], conf + ":2", "Backend", "wifi")

    def test_nmea_socket_that_cannot_be_opened(self):
        conf = self.write("n.conf", f"[Daemon]\nBackend=sim\nNmeaSocket={self.dir}/none/nmea.sock\n")
        self.assertFailsWithOneLine(["--config", conf], "NMEA socket " + self.dir + "/none/nmea.sock",
                                    "bind: No such file or directory")
        notes = self.write("notes.txt", "not a socket\n")
        conf = self.write("m.conf", f"[Daemon]\nBackend=sim\nNmeaSocket={notes}\n")
        self.assertFailsWithOneLine(["--config", conf], notes, "a file that is not a socket is there")

    def test_missing_configuration_file(self):
        self.assertFailsWithOneLine(["--config", self.dir + "/none.conf"], "none.conf",
                                    "no such file")

    def test_malformed_site(self):
        site = self.write("broken.site.json", '{"format": "rttloc-site", "version": 1, "name": ')
        self.assertFailsWithOneLine(["--backend", "sim", "--site", site], "broken.site.json")
        with open(SITE) as f:
            text = f.read()
        site = self.write("extra.site.json", text.replace('"name":', '"colour": "red", "name":', 1))
        self.assertFailsWithOneLine(["--backend", "sim", "--site", site], "extra.site.json",
                                    "colour")

    def test_missing_or_malformed_recording(self):
        self.assertFailsWithOneLine(["--backend", "replay", "--replay", self.dir + "/x.replay.jsonl",
                                     "--site", SITE], "x.replay.jsonl")
        replay = self.write("bad.replay.jsonl",
                            '{"format": "rttloc-replay", "version": 1}\n{"t": "soon"}\n')
        self.assertFailsWithOneLine(["--backend", "replay", "--replay", replay, "--site", SITE],
                                    "bad.replay.jsonl:2")
        self.assertFailsWithOneLine(["--backend", "replay", "--site", SITE], "--replay")
        empty = self.write("empty.replay.jsonl", '{"format": "rttloc-replay", "version": 1}\n')
        self.assertFailsWithOneLine(["--backend", "replay", "--replay", empty, "--site", SITE],
                                    "empty.replay.jsonl: no scan or range events to replay")

    def test_record_never_overwrites_a_file_rttlocd_reads(self):
        # --record truncates its file: the recording being replayed, the site, the configuration
        # or the state file would be lost before being read.
        with open(SITE) as f:
            site = self.write("site.json", f.read())
        replay = self.write("keep.replay.jsonl", '{"format": "rttloc-replay", "version": 1}\n')
        conf = self.write("rttlocd.conf", "[Daemon]\nBackend=sim\n")
        state_dir = os.path.join(self.dir, "state")
        os.mkdir(state_dir)
        state = self.write("state/offsets.json", "{}")
        cases = [
            (["--backend", "replay", "--replay", replay, "--site", site, "--record", replay],
             replay, "the recording --replay reads"),
            (["--backend", "sim", "--site", site, "--record", site], site, "the site file"),
            (["--config", conf, "--site", site, "--record", conf], conf, "the configuration"),
        ]
        for args, path, what in cases:
            with open(path) as f:
                before = f.read()
            self.assertFailsWithOneLine(args, "--record " + path, what)
            with open(path) as f:
                self.assertEqual(f.read(), before, path)
        result = harness.run([harness.RTTLOCD, "--config", "/dev/null", "--bus",
                              "unix:path=" + self.dir + "/nobus", "--backend", "sim", "--site",
                              site, "--record", state],
                             env=dict(os.environ, STATE_DIRECTORY=state_dir), timeout=30)
        self.assertNotEqual(result.returncode, 0, result.stderr)
        self.assertIn("the learned offsets' state file", result.stderr)
        with open(state) as f:
            self.assertEqual(f.read(), "{}")

    def test_bad_command_line(self):
        result = harness.run([harness.RTTLOCD, "--backend", "wifi"])
        self.assertNotEqual(result.returncode, 0)
        self.assertIn("wifi", result.stderr)
        result = harness.run([harness.RTTLOCD, "--bus", "sesion"])
        self.assertNotEqual(result.returncode, 0)
        self.assertIn("D-Bus address", result.stderr)

    def test_no_bus_is_one_line_too(self):
        self.assertFailsWithOneLine(["--backend", "sim"], "cannot connect", "nobus")


def wifi_phys():
    try:
        return os.listdir("/sys/class/ieee80211")
    except FileNotFoundError:
        return []


class UnavailableRadioTest(unittest.TestCase):
    @unittest.skipIf(wifi_phys(), "this machine has Wi-Fi hardware: nl80211 may really range")
    def test_nl80211_without_a_wifi_device_stays_up_and_says_why(self):
        bus = harness.Bus("session")
        try:
            daemon = harness.Daemon(bus, ["--backend", "nl80211", "--site", SITE])
            connection = bus.connect()
            manager = connection.get_object(harness.BUS_NAME, harness.ROOT)
            props = manager.GetAll(harness.MANAGER_IFACE,
                                   dbus_interface="org.freedesktop.DBus.Properties")
            self.assertEqual(str(props["State"]), "no-device")
            self.assertIn("nl80211", str(props["StateReason"]))
            self.assertEqual(str(props["Backend"]), "nl80211")
            self.assertIn("Box store", str(props["SiteName"]))
            with self.assertRaises(Exception) as raised:
                manager.GetPosition(dbus_interface=harness.MANAGER_IFACE)
            self.assertIn("NoFix", str(raised.exception))
            connection.close()
            status = harness.ctl(bus, "status")
            self.assertEqual(status.returncode, 0, status.stderr)
            self.assertIn("State:    no-device (nl80211", status.stdout)
            position = harness.ctl(bus, "position")
            self.assertEqual(position.returncode, 1)
            self.assertEqual(position.stderr.strip(), "rttlocctl: no position fix yet")
            self.assertEqual(daemon.stop(), 0, daemon.read_log())
        finally:
            bus.close()

    def test_nl80211_needs_a_site(self):
        result = harness.run([harness.RTTLOCD, "--config", "/dev/null", "--backend", "nl80211",
                              "--bus", "session"])
        self.assertEqual(result.returncode, 1)
        self.assertEqual(result.stderr.strip(), "rttlocd: error: the nl80211 backend needs a site "
                                                "file (--site or [Daemon] Site=)")

    def test_clients_say_when_the_daemon_is_absent(self):
        bus = harness.Bus("session")
        try:
            for command in (["status"], ["position"], ["aps"], ["map", "--svg", bus.dir + "/m.svg"]):
                result = harness.ctl(bus, *command)
                self.assertEqual(result.returncode, 1, command)
                self.assertEqual(result.stderr.strip(),
                                 f"rttlocctl: rttlocd is not running on {bus.address} "
                                 f"(nothing owns org.rttloc.Locator1)")
        finally:
            bus.close()


if __name__ == "__main__":
    unittest.main()
