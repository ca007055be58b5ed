#!/usr/bin/python3
"""`cmake --install` with DESTDIR of the build as configured (no --prefix override, so the files
rendered at configure time are the ones checked): the unit's ExecStart is the installed rttlocd and
the configuration is where rttlocd reads it; with CMAKE_INSTALL_PREFIX=/usr (as tests/run
configures) every file is where Debian expects it. The unit as installed passes `systemd-analyze
verify` and rates 2.0 or better in `systemd-analyze security --offline=yes`; the sysusers.d
file creates the rttloc user and group."""
import os
import re
import shutil
import sys
import tempfile
import unittest

sys.path.insert(0, os.path.dirname(__file__))
import harness  # noqa: E402

# The build's GNUInstallDirs values (tests/CMakeLists.txt passes them).
PREFIX = os.environ.get("RTTLOC_INSTALL_PREFIX", "/usr")
SBINDIR = os.environ.get("RTTLOC_INSTALL_SBINDIR", PREFIX + "/sbin")
SYSCONFDIR = os.environ.get("RTTLOC_INSTALL_SYSCONFDIR", "/etc")


def relative(path):
    return path.lstrip("/")


class InstallTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.dest = tempfile.mkdtemp(prefix="rttloc-install-")
        env = dict(os.environ, DESTDIR=cls.dest)
        result = harness.run(["cmake", "--install", harness.BUILD_DIR], env=env, timeout=120)
        if result.returncode != 0:
            raise AssertionError(result.stdout + result.stderr)
        cls.unit = os.path.join(cls.dest, relative(PREFIX), "lib/systemd/system/rttlocd.service")
        cls.nmea_socket = os.path.join(os.path.dirname(cls.unit), "rttlocd-nmea.socket")

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.dest, ignore_errors=True)

    def test_files_land_where_debian_expects_them(self):
        if PREFIX != "/usr":
            self.skipTest(f"built for {PREFIX}: Debian's layout needs -DCMAKE_INSTALL_PREFIX=/usr, "
                          "as tests/run configures")
        self.assertEqual(SBINDIR, "/usr/sbin")
        self.assertEqual(SYSCONFDIR, "/etc")
        for path in ["usr/sbin/rttlocd", "usr/bin/rttlocctl", "usr/bin/rttloc",
                     "usr/lib/systemd/system/rttlocd.service",
                     "usr/lib/systemd/system/rttlocd-nmea.socket", "usr/lib/sysusers.d/rttloc.conf",
                     "usr/share/dbus-1/system.d/org.rttloc.Locator1.conf",
                     "usr/share/dbus-1/system-services/org.rttloc.Locator1.service",
                     "usr/share/dbus-1/interfaces/org.rttloc.Locator1.xml",
                     "usr/share/rttloc/sites/boxstore.site.json",
                     "usr/share/doc/rttloc/daemon.md", "usr/share/doc/rttloc/dbus-api.md",
                     "usr/share/man/man8/rttlocd.8", "usr/share/man/man5/rttlocd.conf.5",
                     "usr/share/man/man1/rttlocctl.1", "usr/share/man/man1/rttloc.1",
                     "etc/rttloc/rttlocd.conf"]:
            self.assertTrue(os.path.isfile(os.path.join(self.dest, path)), path)
        for program in ["usr/sbin/rttlocd", "usr/bin/rttlocctl"]:
            self.assertTrue(os.access(os.path.join(self.dest, program), os.X_OK), program)
        result = harness.run([os.path.join(self.dest, "usr/sbin/rttlocd"), "--version"])
        self.assertRegex(result.stdout, r"^rttlocd \d+\.\d+\.\d+$")
        self.assertIn("\nExecStart=/usr/sbin/rttlocd\n", harness.read_text(self.unit))

    def test_the_units_execstart_and_config_are_the_installed_ones(self):
        unit = harness.read_text(self.unit)
        exec_start = re.search(r"(?m)^ExecStart=(\S+)", unit).group(1)
        self.assertEqual(exec_start, SBINDIR + "/rttlocd")
        installed = os.path.join(self.dest, relative(exec_start))
        self.assertTrue(os.access(installed, os.X_OK), installed)
        for doc in re.search(r"(?m)^Documentation=(.*)$", unit).group(1).split():
            self.assertTrue(doc.startswith("file://"), doc)
            self.assertTrue(os.path.isfile(os.path.join(self.dest, relative(doc[7:]))), doc)
        config = SYSCONFDIR + "/rttloc/rttlocd.conf"
        self.assertTrue(os.path.isfile(os.path.join(self.dest, relative(config))), config)
        # The installed rttlocd reads it there (outside systemd: no CONFIGURATION_DIRECTORY).
        env = {k: v for k, v in os.environ.items() if k != "CONFIGURATION_DIRECTORY"}
        result = harness.run([installed, "--help"], env=env)
        self.assertIn(f"(default: {config})", " ".join(result.stdout.split()))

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
        # verify checks that ExecStart= exists, and the unit names SBINDIR/rttlocd as installed.
        # Unless this machine has it, a private mount namespace shows the installed SBINDIR there
        # (the machine's files stay untouched; --root would also hide sysinit.target and /bin/kill).
        verify = ["systemd-analyze", "verify", self.unit, self.nmea_socket]
        if not os.path.isfile(SBINDIR + "/rttlocd"):
            if os.geteuid() != 0 or not os.path.isdir(SBINDIR) or \
                    harness.run(["unshare", "--mount", "true"]).returncode != 0:
                self.skipTest(f"{SBINDIR}/rttlocd is not installed here and no private mount "
                              "namespace can show the installed one")
            verify = ["unshare", "--mount", "--propagation", "private", "sh", "-c",
                      'mount --bind "$0" "$1" && shift && exec "$@"',
                      os.path.join(self.dest, relative(SBINDIR)), SBINDIR] + verify
        result = harness.run(verify, timeout=60)
        self.assertEqual(result.returncode, 0, result.stderr)
        self.assertEqual(result.stderr.strip(), "")

    def test_the_nmea_socket_is_passed_to_rttlocd_as_nmea(self):
        socket_unit = harness.read_text(self.nmea_socket)
        for line in ["Service=rttlocd.service", "FileDescriptorName=nmea", "SocketMode=0660",
                     "SocketGroup=geoclue", "ListenStream=/run/rttloc-nmea.sock"]:
            self.assertIn("\n" + line + "\n", socket_unit)
        for doc in re.search(r"(?m)^Documentation=(.*)$", socket_unit).group(1).split():
            self.assertTrue(os.path.isfile(os.path.join(self.dest, relative(doc[7:]))), doc)

    def test_systemd_analyze_security_rates_2_or_better(self):
        result = harness.run(["systemd-analyze", "security", "--offline=yes", self.unit], timeout=60)
        self.assertEqual(result.returncode, 0, result.stderr)
        match = re.search(r"Overall exposure level for rttlocd.service: (\d+\.\d+)", result.stdout)
        self.assertIsNotNone(match, result.stdout)
        print(f"\nsystemd-analyze security --offline=yes: {match.group(1)}", file=sys.stderr)
        self.assertLessEqual(float(match.group(1)), 2.0)

    def test_sysusers_creates_the_rttloc_user_and_group(self):
        result = harness.run(["systemd-sysusers", "--root", self.dest, "--dry-run",
                              os.path.join(self.dest, relative(PREFIX),
                                           "lib/sysusers.d/rttloc.conf")])
        self.assertEqual(result.returncode, 0, result.stderr)
        out = result.stdout + result.stderr
        self.assertIn("rttloc", out)
        self.assertRegex(out, r"(?i)creating (group|user).*rttloc")

    def test_dbus_activation_names_the_units_alias(self):
        service = harness.read_text(os.path.join(
            self.dest, relative(PREFIX), "share/dbus-1/system-services/org.rttloc.Locator1.service"))
        self.assertIn("Name=org.rttloc.Locator1\n", service)
        self.assertIn("SystemdService=dbus-org.rttloc.Locator1.service\n", service)


if __name__ == "__main__":
    unittest.main()
