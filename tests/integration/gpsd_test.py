#!/usr/bin/python3
"""gpsd reads rttlocd's NMEA feed through socat (gpsd takes serial devices and network sources,
not a Unix socket): rttlocd on the simulated store, socat bridging its socket to a pty, gpsd on
the pty (its own port, no hotplug), and gpspipe's TPV and GST reports carry rttlocd's position
and its error as GST says it. Skipped without gpsd, gpspipe (gpsd-clients) and socat, which
tests/run does not install (Debian's gpsd package starts a system-wide gpsd.socket)."""
import json
import os
import shutil
import sys
import tempfile
import unittest

sys.path.insert(0, os.path.dirname(__file__))
import harness  # noqa: E402

SCRIPT = """set -u
cd "$1"
"{rttlocd}" --config "$1/rttlocd.conf" --bus "$2" > rttlocd.log 2>&1 &
pids=$!
for i in $(seq 100); do [ -S nmea.sock ] && break; sleep 0.1; done
socat UNIX-CONNECT:"$1/nmea.sock" PTY,link="$1/gps0",raw,echo=0 > socat.log 2>&1 &
pids="$! $pids"
for i in $(seq 50); do [ -e gps0 ] && break; sleep 0.1; done
gpsd -N -n -S {port} -F "$1/gpsd.sock" "$1/gps0" > gpsd.log 2>&1 &
pids="$! $pids"
sleep 1
timeout 20 gpspipe -w -n 16 localhost:{port} > pipe.log 2>&1
"{rttlocctl}" --bus "$2" position --json > position.json
kill $pids 2>/dev/null
wait
"""


class GpsdTest(unittest.TestCase):
    def test_gpspipe_reports_rttlocds_positions_and_errors(self):
        for program in ("gpsd", "gpspipe", "socat"):
            if shutil.which(program) is None:
                self.skipTest(f"no {program}")
        work = tempfile.mkdtemp(prefix="rttloc-gpsd-")
        self.addCleanup(shutil.rmtree, work, True)
        with open(os.path.join(work, "rttlocd.conf"), "w") as f:
            f.write(f"[Daemon]\nBackend=sim\nNmeaSocket={work}/nmea.sock\n")
        bus = harness.Bus("session")
        self.addCleanup(bus.close)
        port = 29470 + os.getpid() % 500  # not gpsd's 2947, which a system gpsd may hold
        script = SCRIPT.format(rttlocd=harness.RTTLOCD, rttlocctl=harness.RTTLOCCTL, port=port)
        result = harness.run(["sh", "-c", script, "sh", work, bus.address], timeout=60)

        def log(name):
            with open(os.path.join(work, name)) as f:
                return f.read()

        context = f"{result.stderr}\ngpspipe:\n{log('pipe.log')}\ngpsd:\n{log('gpsd.log')}"
        reports = [json.loads(line) for line in log("pipe.log").splitlines()
                   if line.startswith("{")]
        tpv = [r for r in reports if r["class"] == "TPV" and "lat" in r]
        gst = [r for r in reports if r["class"] == "GST" and "lat" in r]
        self.assertGreaterEqual(len(tpv), 2, context)
        self.assertGreaterEqual(len(gst), 2, context)
        self.assertEqual(tpv[-1]["mode"], 3, context)  # latitude, longitude and altitude
        position = json.loads(log("position.json"))
        self.assertAlmostEqual(tpv[-1]["lat"], position["Latitude"], delta=30 / 111_000)
        self.assertAlmostEqual(tpv[-1]["lon"], position["Longitude"], delta=30 / 82_000)
        # GST's 1-sigma metres: the 68% radius / 1.51, so a few metres on the simulated store.
        for report in gst:
            self.assertEqual(report["lat"], report["lon"], report)
            self.assertGreater(report["lat"], 0.1, report)
            self.assertLess(report["lat"], 30.0, report)


if __name__ == "__main__":
    unittest.main()
