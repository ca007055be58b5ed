#!/usr/bin/python3
"""GeoClue reads rttlocd's NMEA feed: rttlocd on the simulated store, GeoClue (Debian's, with only
its NMEA source on and nmea-socket= set to rttlocd's socket) and its demo agent on a private
system bus, and GeoClue's own client, where-am-i, prints the positions rttlocd published. GeoClue
reads its configuration from /etc/geoclue/geoclue.conf only, so the test's copy is bind-mounted
there in a private mount namespace (root); the machine's file is not touched. Skipped without
geoclue-2.0 and geoclue-2-demo, or without root."""
import json
import os
import re
import shutil
import sys
import tempfile
import unittest

sys.path.insert(0, os.path.dirname(__file__))
import harness  # noqa: E402

GEOCLUE = "/usr/libexec/geoclue"
DEMOS = "/usr/libexec/geoclue-2.0/demos"
CONF = "/etc/geoclue/geoclue.conf"

BUS_CONF = """<!DOCTYPE busconfig PUBLIC "-//freedesktop//DTD D-BUS Bus Configuration 1.0//EN"
 "http://www.freedesktop.org/standards/dbus/1.0/busconfig.dtd">
<busconfig>
  <type>system</type>
  <listen>unix:path={dir}/bus</listen>
  <auth>EXTERNAL</auth>
  <policy context="default"><allow user="*"/><allow own="*"/>
    <allow send_destination="*"/><allow receive_sender="*"/></policy>
</busconfig>
"""

# Everything in one private mount namespace: the bus, rttlocd, GeoClue, its agent, where-am-i.
SCRIPT = """set -u
cd "$1"
mount --bind "$1/geoclue.conf" {conf}
dbus-daemon --config-file="$1/bus.conf" --nofork > bus.log 2>&1 &
pids=$!
for i in $(seq 50); do [ -S bus ] && break; sleep 0.1; done
export DBUS_SYSTEM_BUS_ADDRESS="unix:path=$1/bus"
"{rttlocd}" --config "$1/rttlocd.conf" --bus "$DBUS_SYSTEM_BUS_ADDRESS" > rttlocd.log 2>&1 &
pids="$! $pids"
for i in $(seq 100); do [ -S nmea.sock ] && break; sleep 0.1; done
{geoclue} -t 0 > geoclue.log 2>&1 &
pids="$! $pids"
sleep 1
{demos}/agent > agent.log 2>&1 &
pids="$! $pids"
sleep 1
timeout 20 {demos}/where-am-i -a 8 -t 10 > where.log 2>&1
"{rttlocctl}" --bus "$DBUS_SYSTEM_BUS_ADDRESS" position --json > position.json
kill $pids 2>/dev/null
wait
"""


class GeoClueTest(unittest.TestCase):
    def test_where_am_i_prints_rttlocds_positions(self):
        for program in (GEOCLUE, DEMOS + "/agent", DEMOS + "/where-am-i"):
            if not os.access(program, os.X_OK):
                self.skipTest(f"no {program} (geoclue-2.0, geoclue-2-demo)")
        if os.geteuid() != 0 or harness.run(["unshare", "--mount", "true"]).returncode != 0:
            self.skipTest("a private mount namespace for GeoClue's configuration needs root")
        work = tempfile.mkdtemp(prefix="rttloc-geoclue-")
        self.addCleanup(shutil.rmtree, work, True)
        with open(os.path.join(work, "bus.conf"), "w") as f:
            f.write(BUS_CONF.format(dir=work))
        with open(os.path.join(work, "rttlocd.conf"), "w") as f:
            f.write(f"[Daemon]\nBackend=sim\nNmeaSocket={work}/nmea.sock\n")
        # The shipped configuration with the NMEA source on, at rttlocd's socket, and the sources
        # that would ask the network or a modem off.
        section = None
        lines = []
        with open(CONF) as f:
            for line in f.read().splitlines():
                if line.startswith("["):
                    section = line
                if line == "enable=true" and section != "[network-nmea]":
                    line = "enable=false"
                lines.append(line)
                if line == "[network-nmea]":
                    lines.append(f"nmea-socket={work}/nmea.sock")
        with open(os.path.join(work, "geoclue.conf"), "w") as f:
            f.write("\n".join(lines) + "\n")
        script = SCRIPT.format(conf=CONF, rttlocd=harness.RTTLOCD, rttlocctl=harness.RTTLOCCTL,
                               geoclue=GEOCLUE, demos=DEMOS)
        result = harness.run(["unshare", "--mount", "--propagation", "private", "sh", "-c",
                              script, "sh", work], timeout=90)

        def log(name):
            with open(os.path.join(work, name)) as f:
                return f.read()

        where = log("where.log")
        context = f"{result.stderr}\nwhere-am-i:\n{where}\nrttlocd:\n{log('rttlocd.log')}"
        found = re.findall(r"Latitude:\s+(-?[\d.]+)°\s+Longitude:\s+(-?[\d.]+)°\s+"
                           r"Accuracy:\s+([\d.]+) meters", where)
        self.assertGreaterEqual(len(found), 3, context)
        position = json.loads(log("position.json"))
        latitude, longitude, accuracy = (float(v) for v in found[-1])
        # GeoClue's last and rttlocd's current position, moments apart (walking at 1.4 m/s).
        self.assertAlmostEqual(latitude, position["Latitude"], delta=30 / 111_000, msg=context)
        self.assertAlmostEqual(longitude, position["Longitude"], delta=30 / 82_000, msg=context)
        # GeoClue's reading of rttlocd's HDOP, one of its buckets.
        self.assertIn(accuracy, (1.0, 3.0, 50.0, 100.0, 300.0), context)


if __name__ == "__main__":
    unittest.main()
