#!/usr/bin/python3
"""The NMEA feed ([Daemon] NmeaSocket): rttlocd on the simulated (georeferenced) box store writes
each fix as GGA, GST and RMC to every client of its Unix socket, with correct checksums, the fix's
UTC time and date, and the latitude and longitude GetPosition has; the socket is 0660 and goes when
rttlocd stops; a reload moves it."""
import datetime
import functools
import json
import os
import shutil
import signal
import socket
import stat
import subprocess
import sys
import tempfile
import time
import unittest

sys.path.insert(0, os.path.dirname(__file__))
import harness  # noqa: E402


def checksum(body):
    return "%02X" % functools.reduce(lambda a, c: a ^ ord(c), body, 0)


def degrees(field, hemisphere):
    """'4221.61125', 'N' -> 42.3601875."""
    dot = field.index(".")
    value = int(field[:dot - 2]) + float(field[dot - 2:]) / 60.0
    return -value if hemisphere in "SW" else value


def read_sentences(path, want_epochs, timeout=30):
    """Connects and reads until `want_epochs` RMC sentences came; the lines, split as GeoClue
    splits them."""
    client = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    client.settimeout(timeout)
    client.connect(path)
    text = ""
    deadline = time.monotonic() + timeout
    try:
        while text.count("$GPRMC") < want_epochs and time.monotonic() < deadline:
            chunk = client.recv(4096)
            if not chunk:
                break
            text += chunk.decode("ascii")
    finally:
        client.close()
    return [line for line in text.replace("\r", "\n").split("\n") if line]


class NmeaFeedTest(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.mkdtemp(prefix="rttloc-nmea-")
        self.socket_path = os.path.join(self.dir, "nmea.sock")
        self.conf = os.path.join(self.dir, "rttlocd.conf")
        self.write_conf(self.socket_path)
        self.bus = harness.Bus("session")
        self.daemon = harness.Daemon(self.bus, ["--config", self.conf])

    def tearDown(self):
        code = self.daemon.stop()
        self.bus.close()
        gone = not os.path.exists(self.socket_path)
        shutil.rmtree(self.dir, ignore_errors=True)
        self.assertEqual(code, 0)
        self.assertTrue(gone, "the socket file outlived rttlocd")

    def write_conf(self, path):
        with open(self.conf, "w") as f:
            f.write(f"[Daemon]\nBackend=sim\nNmeaSocket={path}\n")

    def manager_property(self, name):
        connection = self.bus.connect()
        try:
            manager = connection.get_object(harness.BUS_NAME, harness.ROOT)
            return manager.Get(harness.MANAGER_IFACE, name,
                               dbus_interface="org.freedesktop.DBus.Properties")
        finally:
            connection.close()

    def test_a_client_gets_each_fix_as_nmea(self):
        mode = os.stat(self.socket_path).st_mode
        self.assertTrue(stat.S_ISSOCK(mode))
        self.assertEqual(stat.S_IMODE(mode), 0o660)
        self.assertEqual(str(self.manager_property("NmeaSocket")), self.socket_path)
        self.assertEqual(int(self.manager_property("NmeaClients")), 0)
        held = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        self.addCleanup(held.close)
        held.connect(self.socket_path)
        deadline = time.monotonic() + 5  # the Manager's properties are refreshed once a second
        while int(self.manager_property("NmeaClients")) != 1:
            self.assertLess(time.monotonic(), deadline, "NmeaClients stayed 0")
            time.sleep(0.1)
        status = harness.ctl(self.bus, "status").stdout
        self.assertIn(f"\n  NMEA:     {self.socket_path}, 1 client\n", status)
        lines = read_sentences(self.socket_path, 4)
        position = json.loads(harness.ctl(self.bus, "position", "--json").stdout)
        now = datetime.datetime.now(datetime.timezone.utc)

        kinds = [line[3:6] for line in lines]
        self.assertGreaterEqual(kinds.count("RMC"), 4, lines)
        start = kinds.index("GGA")
        for i in range(start, len(kinds) - 2, 3):  # whole epochs, in this order
            self.assertEqual(kinds[i:i + 3], ["GGA", "GST", "RMC"], lines)
        for line in lines:
            self.assertEqual(line[0], "$", line)
            body, _, given = line[1:].partition("*")
            self.assertEqual(given, checksum(body), line)
            self.assertLessEqual(len(line), 82, line)  # NMEA's bound; GeoClue cuts at 127

        gga = [line.split("*")[0].split(",") for line in lines if line[3:6] == "GGA"][-1]
        rmc = [line.split("*")[0].split(",") for line in lines if line[3:6] == "RMC"][-1]
        self.assertEqual(len(gga), 15, gga)
        self.assertEqual(gga[6], "1", gga)  # a valid fix: GeoClue drops quality 0
        self.assertIn(float(gga[8]), (1.5, 3.0, 8.0, 15.0, 25.0), gga)
        self.assertGreaterEqual(int(gga[7]), 1, gga)  # the APs used
        self.assertEqual(len(rmc), 13, rmc)
        self.assertEqual(rmc[2], "A", rmc)
        stamp = datetime.datetime.strptime(rmc[9] + rmc[1], "%d%m%y%H%M%S.%f").replace(
            tzinfo=datetime.timezone.utc)
        self.assertLess(abs((now - stamp).total_seconds()), 10, (now, stamp))
        # The last fix read and GetPosition's, a moment later: the walker moves 1.4 m/s at most.
        latitude, longitude = degrees(rmc[3], rmc[4]), degrees(rmc[5], rmc[6])
        self.assertAlmostEqual(latitude, position["Latitude"], delta=30 / 111_000)
        self.assertAlmostEqual(longitude, position["Longitude"], delta=30 / 82_000)

    def test_a_reload_moves_the_socket(self):
        moved = os.path.join(self.dir, "moved.sock")
        self.write_conf(moved)
        self.daemon.proc.send_signal(signal.SIGHUP)
        self.daemon.wait_for_log("reloaded:", 20, "no reload")
        self.assertFalse(os.path.exists(self.socket_path))
        self.assertGreaterEqual([line[3:6] for line in read_sentences(moved, 1)].count("RMC"), 1)
        self.write_conf(self.socket_path)  # back, so that tearDown checks it is removed
        self.daemon.proc.send_signal(signal.SIGHUP)
        deadline = time.monotonic() + 20
        while not os.path.exists(self.socket_path):
            self.assertLess(time.monotonic(), deadline, self.daemon.read_log())
            time.sleep(0.05)
        self.assertFalse(os.path.exists(moved))


class SocketActivationTest(unittest.TestCase):
    """systemd's way (etc/rttlocd-nmea.socket): the socket is made by the service manager and
    passed as "nmea"; systemd-socket-activate passes it the same way (LISTEN_FDS, LISTEN_FDNAMES)
    and starts rttlocd at the first connection."""

    def test_rttlocd_serves_the_socket_systemd_passes(self):
        activate = shutil.which("systemd-socket-activate")
        if activate is None:
            self.skipTest("no systemd-socket-activate")
        work = tempfile.mkdtemp(prefix="rttloc-nmea-activate-")
        self.addCleanup(shutil.rmtree, work, True)
        path = os.path.join(work, "nmea.sock")
        conf = os.path.join(work, "rttlocd.conf")
        with open(conf, "w") as f:
            f.write("[Daemon]\nBackend=sim\n")
        bus = harness.Bus("session")
        self.addCleanup(bus.close)
        log_path = os.path.join(work, "rttlocd.log")
        with open(log_path, "w") as log:
            proc = harness.spawn([activate, "-l", path, "--fdname=nmea", harness.RTTLOCD,
                                  "--config", conf, "--bus", bus.address],
                                 stdout=log, stderr=subprocess.STDOUT)
        deadline = time.monotonic() + 20
        while not os.path.exists(path):
            self.assertIsNone(proc.poll(), "systemd-socket-activate exited")
            self.assertLess(time.monotonic(), deadline, "no socket")
            time.sleep(0.05)
        lines = read_sentences(path, 2)  # the first connection starts rttlocd
        code = harness.stop(proc)
        with open(log_path) as f:
            text = f.read()
        self.assertEqual(code, 0, text)
        # Named by its path, as the Manager's NmeaSocket names it.
        self.assertIn(f"NMEA feed on the socket systemd passed (rttlocd-nmea.socket): {path}\n",
                      text)
        self.assertGreaterEqual([line[3:6] for line in lines].count("RMC"), 2, text)
        self.assertTrue(os.path.exists(path))  # the socket is the service manager's, not ours


if __name__ == "__main__":
    unittest.main()
