"""Shared pieces of the integration tests: private dbus-daemons, rttlocd instances and clients,
all started so that they die with the test (their own process group, SIGKILL when the test process
dies, a kill on exit) and never wait without a timeout.

The tests get the programs from the environment CTest sets: RTTLOCD, RTTLOCCTL, RTTLOC (the
offline tool), RTTLOC_SOURCE_DIR and RTTLOC_BUILD_DIR.
"""
import atexit
import ctypes
import grp
import json
import os
import shutil
import signal
import socket
import subprocess
import tempfile
import time
import warnings

import dbus  # python3-dbus: one of the clients "we did not write"

BUS_NAME = "org.rttloc.Locator1"
ROOT = "/org/rttloc/Locator1"
POSITION = ROOT + "/Position"
MANAGER_IFACE = "org.rttloc.Locator1.Manager"
POSITION_IFACE = "org.rttloc.Locator1.Position"
AP_IFACE = "org.rttloc.Locator1.AccessPoint"
NOBODY = 65534

RTTLOCD = os.environ.get("RTTLOCD", "rttlocd")
RTTLOCCTL = os.environ.get("RTTLOCCTL", "rttlocctl")
RTTLOC = os.environ.get("RTTLOC", "rttloc")
SOURCE_DIR = os.environ.get("RTTLOC_SOURCE_DIR", os.path.join(os.path.dirname(__file__), "..", ".."))
BUILD_DIR = os.environ.get("RTTLOC_BUILD_DIR", "")

warnings.simplefilter("ignore", ResourceWarning)  # pipes and logs of killed children

_children = []
_PR_SET_PDEATHSIG = 1


def _die_with_parent():
    # Runs in the child before exec: SIGKILL when the test process goes (a CTest timeout).
    ctypes.CDLL("libc.so.6", use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)
    os.setpgid(0, 0)


def _cleanup():
    for proc in reversed(_children):
        if proc.poll() is None:
            try:
                os.killpg(proc.pid, signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                pass
            try:
                proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                pass


atexit.register(_cleanup)
signal.signal(signal.SIGTERM, lambda *_: (_cleanup(), os._exit(143)))


def as_nobody(cmd):
    return ["setpriv", f"--reuid={NOBODY}", f"--regid={NOBODY}", "--clear-groups", "--"] + cmd


def as_group_member(cmd, gid):
    """`cmd` as uid nobody whose one supplementary group is `gid`: a member who is not root."""
    return ["setpriv", f"--reuid={NOBODY}", f"--regid={NOBODY}", f"--groups={gid}", "--"] + cmd


def _free_gid():
    used = {g.gr_gid for g in grp.getgrall()}
    return next(gid for gid in range(64990, 60000, -1) if gid not in used)


def spawn(cmd, stdout=None, stderr=None, env=None):
    proc = subprocess.Popen(cmd, stdout=stdout, stderr=stderr, env=env, preexec_fn=_die_with_parent,
                            stdin=subprocess.DEVNULL)
    _children.append(proc)
    return proc


def run(cmd, timeout=30, env=None, check=False):
    """Runs a command to completion; its output as text. Never waits more than `timeout`."""
    result = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=env,
                            preexec_fn=_die_with_parent, stdin=subprocess.DEVNULL)
    if check and result.returncode != 0:
        raise AssertionError(f"{cmd} failed ({result.returncode}): {result.stderr}")
    return result


def stop(proc, sig=signal.SIGTERM, timeout=10):
    """Signals a process and waits for it; its exit code (SIGKILL after `timeout`)."""
    if proc.poll() is None:
        proc.send_signal(sig)
        try:
            return proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=5)
            raise AssertionError(f"{proc.args[0]} ignored signal {sig} for {timeout} s")
    return proc.returncode


# The default policy of Debian's /usr/share/dbus-1/system.conf: what a real system bus does
# before a service's own policy file is read.
SYSTEM_DEFAULT_POLICY = """
  <policy context="default">
    <allow user="*"/>
    <deny own="*"/>
    <deny send_type="method_call"/>
    <allow send_type="signal"/>
    <allow send_requested_reply="true" send_type="method_return"/>
    <allow send_requested_reply="true" send_type="error"/>
    <allow receive_type="method_call"/>
    <allow receive_type="method_return"/>
    <allow receive_type="error"/>
    <allow receive_type="signal"/>
    <allow send_destination="org.freedesktop.DBus" send_interface="org.freedesktop.DBus"/>
    <allow send_destination="org.freedesktop.DBus"
           send_interface="org.freedesktop.DBus.Introspectable"/>
    <allow send_destination="org.freedesktop.DBus"
           send_interface="org.freedesktop.DBus.Properties"/>
    <deny send_destination="org.freedesktop.DBus" send_interface="org.freedesktop.DBus"
          send_member="UpdateActivationEnvironment"/>
  </policy>
"""

SESSION_POLICY = """
  <policy context="default">
    <allow user="*"/>
    <allow send_destination="*" eavesdrop="true"/>
    <allow eavesdrop="true"/>
    <allow own="*"/>
  </policy>
"""


class Bus:
    """A private dbus-daemon on a socket in a fresh folder that every user can reach.

    kind "system": the system bus's default policy plus the shipped org.rttloc.Locator1.conf, as
    installed; kind "session": everything allowed.

    rttloc_group: the shipped policy's group rttloc must exist for dbus-daemon to apply it. When
    the machine has none, the bus runs in its own mount namespace whose /etc/group is a copy with
    a throwaway rttloc group added (the machine's files stay untouched); `rttloc_gid` is its gid,
    None (with `rttloc_note` saying why) when that cannot be done."""

    def __init__(self, kind="system", rttloc_group=False):
        self.dir = tempfile.mkdtemp(prefix="rttloc-bus-")
        self.rttloc_gid = None
        self.rttloc_note = "not asked for"
        prefix = []
        if rttloc_group:
            try:
                self.rttloc_gid = grp.getgrnam("rttloc").gr_gid
                self.rttloc_note = "the machine's group rttloc"
            except KeyError:
                if os.geteuid() != 0 or run(["unshare", "--mount", "true"]).returncode != 0:
                    self.rttloc_note = "no group rttloc, and no private mount namespace for one"
                else:
                    self.rttloc_gid = _free_gid()
                    self.rttloc_note = f"a private group rttloc ({self.rttloc_gid})"
                    group_file = os.path.join(self.dir, "group")
                    shutil.copyfile("/etc/group", group_file)
                    with open(group_file, "a") as f:
                        f.write(f"rttloc:x:{self.rttloc_gid}:\n")
                    os.chmod(group_file, 0o644)
                    prefix = ["unshare", "--mount", "--propagation", "private", "sh", "-c",
                              'mount --bind "$0" /etc/group && exec "$@"', group_file]
        os.chmod(self.dir, 0o755)
        socket_path = os.path.join(self.dir, "bus")
        self.address = "unix:path=" + socket_path
        policy = SYSTEM_DEFAULT_POLICY if kind == "system" else SESSION_POLICY
        include = ""
        if kind == "system":
            include = "<include>%s</include>" % os.path.join(
                SOURCE_DIR, "etc", "dbus-1", "org.rttloc.Locator1.conf")
        config = os.path.join(self.dir, "bus.conf")
        with open(config, "w") as f:
            f.write(f"""<!DOCTYPE busconfig PUBLIC "-//freedesktop//DTD D-BUS Bus Configuration 1.0//EN"
 "http://www.freedesktop.org/standards/dbus/1.0/busconfig.dtd">
<busconfig>
  <type>{'system' if kind == 'system' else 'session'}</type>
  <listen>{self.address}</listen>
  <auth>EXTERNAL</auth>
  {policy}
  {include}
</busconfig>
""")
        self.log = open(os.path.join(self.dir, "dbus-daemon.log"), "w")
        self.proc = spawn(prefix + ["dbus-daemon", "--nofork", "--nopidfile",
                                    f"--config-file={config}"],
                          stdout=self.log, stderr=subprocess.STDOUT)
        deadline = time.monotonic() + 10
        while not os.path.exists(socket_path):
            if self.proc.poll() is not None or time.monotonic() > deadline:
                raise AssertionError("dbus-daemon did not start: " + self.read_log())
            time.sleep(0.02)
        os.chmod(socket_path, 0o777)

    def read_log(self):
        if not self.log.closed:
            self.log.flush()
        with open(os.path.join(self.dir, "dbus-daemon.log")) as f:
            return f.read()

    def connect(self):
        return dbus.bus.BusConnection(self.address)

    def has_owner(self):
        connection = self.connect()
        try:
            return bool(connection.name_has_owner(BUS_NAME))
        finally:
            connection.close()

    def wait_for_owner(self, present=True, timeout=20, daemon=None):
        deadline = time.monotonic() + timeout
        while self.has_owner() != present:
            if daemon is not None and daemon.proc.poll() is not None:
                raise AssertionError(f"rttlocd exited ({daemon.proc.returncode}): {daemon.read_log()}")
            if time.monotonic() > deadline:
                raise AssertionError(f"{BUS_NAME} {'never appeared' if present else 'stayed'} "
                                     f"within {timeout} s")
            time.sleep(0.05)

    def close(self):
        if self.proc.poll() is None:
            stop(self.proc, timeout=5)
        self.log.close()
        shutil.rmtree(self.dir, ignore_errors=True)


# rttlocd's last start-up line: "rttlocd VERSION: sim backend, site '...', ..." (daemon.cpp).
STARTED_LINE = " backend, site '"


class Daemon:
    """rttlocd on `bus` with `args`; its stderr goes to a log file."""

    def __init__(self, bus, args, env=None, wait=True, bus_arg=None):
        self.bus = bus
        self.log_path = tempfile.mktemp(prefix="rttlocd-", suffix=".log", dir=bus.dir)
        self.log = open(self.log_path, "w")
        full_env = dict(os.environ)
        for key in ("NOTIFY_SOCKET", "WATCHDOG_USEC", "WATCHDOG_PID", "JOURNAL_STREAM"):
            full_env.pop(key, None)
        if env:
            full_env.update(env)
        if "--config" not in args:
            args = ["--config", "/dev/null"] + args  # hermetic: not the machine's rttlocd.conf
        self.proc = spawn([RTTLOCD, "--bus", bus_arg or bus.address] + args, stdout=self.log,
                          stderr=subprocess.STDOUT, env=full_env)
        if wait:
            # Not the bus name alone: just after a daemon exits, the bus may still list it as the
            # owner, and the name is taken before start-up's last lines (restored offsets) are
            # written. The start-up line comes after both.
            self.wait_for_log(STARTED_LINE, 20, "rttlocd did not finish starting")
            bus.wait_for_owner(True, daemon=self)

    def read_log(self):
        if not self.log.closed:
            self.log.flush()
        with open(self.log_path) as f:
            return f.read()

    def wait_for_log(self, text, timeout, what):
        """Waits for `text` in the log; fails naming `what`, with the log, when it has not come
        within `timeout` s or the daemon has exited."""
        deadline = time.monotonic() + timeout
        while text not in self.read_log():
            if self.proc.poll() is not None:
                raise AssertionError(f"{what}: rttlocd exited ({self.proc.returncode}): "
                                     f"{self.read_log()}")
            if time.monotonic() > deadline:
                raise AssertionError(f"{what}: not within {timeout} s: {self.read_log()}")
            time.sleep(0.05)

    def stop(self, sig=signal.SIGTERM):
        code = stop(self.proc, sig)
        self.log.close()
        return code


def ctl(bus, *args, user=None, timeout=30):
    cmd = [RTTLOCCTL, "--bus", bus.address] + list(args)
    return run(as_nobody(cmd) if user == "nobody" else cmd, timeout=timeout)


class Venue:
    """One rtt-walks venue imported at test time, with offsets fitted on one walk."""

    def __init__(self, venue="Laboratory", fit_walk="113"):
        self.venue = venue
        self.dir = tempfile.mkdtemp(prefix="rttloc-venue-")
        run([RTTLOC, "import", "rtt-walks", os.path.join(SOURCE_DIR, "data", "rtt-walks", venue),
             "--out", self.dir], check=True, timeout=60)
        self.site = os.path.join(self.dir, venue + ".site.json")
        self.calibrated_site = os.path.join(self.dir, venue + "-calibrated.site.json")
        run([RTTLOC, "calibrate", "--replay", self.replay(fit_walk), "--out", self.calibrated_site],
            check=True, timeout=120)

    def replay(self, walk):
        return os.path.join(self.dir, f"{self.venue}-{walk}.replay.jsonl")

    def close(self):
        shutil.rmtree(self.dir, ignore_errors=True)


def read_json(path):
    with open(path) as f:
        return json.load(f)


def read_text(path):
    with open(path) as f:
        return f.read()


def read_replay(path):
    """(range events with at least one success: their t), truth samples [(t, x, y)]."""
    ranges, truth = [], []
    with open(path) as f:
        next(f)
        for line in f:
            event = json.loads(line)
            if event["type"] == "range" and any(r["status"] == "success" for r in event["results"]):
                ranges.append(event["t"])
            elif event["type"] == "truth":
                truth.append((event["t"], event["position"][0], event["position"][1]))
    return ranges, truth


class NotifySocket:
    """A datagram socket standing in for systemd's $NOTIFY_SOCKET."""

    def __init__(self, directory):
        self.path = os.path.join(directory, "notify.sock")
        self.sock = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
        self.sock.bind(self.path)

    def receive(self, timeout):
        self.sock.settimeout(timeout)
        try:
            return self.sock.recv(4096).decode()
        except socket.timeout:
            return None

    def wait_for(self, predicate, timeout):
        """Messages until one satisfies `predicate` (returned with those before it) or timeout."""
        seen = []
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            message = self.receive(max(0.01, deadline - time.monotonic()))
            if message is None:
                break
            seen.append(message)
            if predicate(message):
                return message, seen
        return None, seen

    def close(self):
        self.sock.close()
