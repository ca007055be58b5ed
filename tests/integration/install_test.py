#!/usr/bin/python3
"""`cmake --install` with DESTDIR puts every file where Debian expects it; the unit passes
`systemd-analyze verify` and rates 2.0 or better in `systemd-analyze security --offline=yes`; the
sysusers.d file creates the rttloc user and group."""
import os
import re
import shutil
import sys
import tempfile
import unittest

sys.path.insert(0, os.path.dirname(__file__))
import harness  # noqa: E402

SYSCONFDIR = os.environ.get("RTTLOC_INSTALL_SYSCONFDIR", "/etc")
PREFIX = "/usr"


class InstallTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.dest = tempfile.mkdtemp(prefix="rttloc-install-")
        env = dict(os.environ, DESTDIR=cls.dest)
        result = harness.run(["cmake", "--install", harness.BUILD_DIR, "--prefix", PREFIX],
                             env=env, timeout=120)
        if result.returncode != 0:
            raise AssertionError(result.stdout + result.stderr)
        cls.unit = os.path.join(cls.dest, "usr/lib/systemd/system/rttlocd.service")

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.dest, ignore_errors=True)

    def test_files_land_where_debian_expects_them(self):
        for path in ["usr/sbin/rttlocd", "usr/bin/rttlocctl", "usr/bin/rttloc",
                     "usr/lib/systemd/system/rttlocd.service", "usr/lib/sysusers.d/rttloc.conf",
                     "usr/share/dbus-1/system.d/org.rttloc.Locator1.conf",
                     "usr/share/dbus-1/system-services/org.rttloc.Locator1.service",
                     "usr/share/dbus-1/interfaces/org.rttloc.Locator1.xml",
                     "usr/share/rttloc/sites/boxstore.site.json",
                     "usr/share/doc/rttloc/daemon.md", "usr/share/doc/rttloc/dbus-api.md",
                     SYSCONFDIR.lstrip("/") + "/rttloc/rttlocd.conf"]:
            self.assertTrue(os.path.isfile(os.path.join(self.dest, path)), path)
        for program in ["usr/sbin/rttlocd", "usr/bin/rttlocctl"]:
            self.assertTrue(os.access(os.path.join(self.dest, program), os.X_OK), program)
        result = harness.run([os.path.join(self.dest, "usr/sbin/rttlocd"), "--version"])
        self.assertRegex(result.stdout, r"^rttlocd \d+\.\d+\.\d+$")

    def test_unit_is_notify_with_bus_name_watchdog_and_only_cap_net_admin(self):
        unit = harness.read_text(self.unit)
        for line in ["Type=notify", "BusName=org.rttloc.Locator1", "User=rttloc",
                     "AmbientCapabilities=CAP_NET_ADMIN", "CapabilityBoundingSet=CAP_NET_ADMIN",
                     "ProtectSystem=strict", "StateDirectory=rttloc", "RuntimeDirectory=rttloc",
                     "ConfigurationDirectory=rttloc", "NoNewPrivileges=yes",
                     "Alias=dbus-org.rttloc.Locator1.service"]:
            self.assertIn("\n" + line + "\n", unit)
        self.assertRegex(unit, r"\nWatchdogSec=\d+s\n")
        self.assertNotIn("DynamicUser", unit)

    def test_systemd_analyze_verify_is_clean(self):
        # verify checks that ExecStart= exists: point it at the binary that was built.
        copy = os.path.join(self.dest, "rttlocd.service")
        text = re.sub(r"(?m)^ExecStart=.*$", "ExecStart=" + harness.RTTLOCD,
                      harness.read_text(self.unit))
        with open(copy, "w") as f:
            f.write(text)
        result = harness.run(["systemd-analyze", "verify", copy], timeout=60)
        self.assertEqual(result.returncode, 0, result.stderr)
        self.assertEqual(result.stderr.strip(), "")

    def test_systemd_analyze_security_rates_2_or_better(self):
        result = harness.run(["systemd-analyze", "security", "--offline=yes", self.unit], timeout=60)
        self.assertEqual(result.returncode, 0, result.stderr)
        match = re.search(r"Overall exposure level for rttlocd.service: (\d+\.\d+)", result.stdout)
        self.assertIsNotNone(match, result.stdout)
        print(f"\nsystemd-analyze security --offline=yes: {match.group(1)}", file=sys.stderr)
        self.assertLessEqual(float(match.group(1)), 2.0)

    def test_sysusers_creates_the_rttloc_user_and_group(self):
        result = harness.run(["systemd-sysusers", "--root", self.dest, "--dry-run",
                              os.path.join(self.dest, "usr/lib/sysusers.d/rttloc.conf")])
        self.assertEqual(result.returncode, 0, result.stderr)
        out = result.stdout + result.stderr
        self.assertIn("rttloc", out)
        self.assertRegex(out, r"(?i)creating (group|user).*rttloc")

    def test_dbus_activation_names_the_units_alias(self):
        service = harness.read_text(os.path.join(
            self.dest, "usr/share/dbus-1/system-services/org.rttloc.Locator1.service"))
        self.assertIn("Name=org.rttloc.Locator1\n", service)
        self.assertIn("SystemdService=dbus-org.rttloc.Locator1.service\n", service)


if __name__ == "__main__":
    unittest.main()
