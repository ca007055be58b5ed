#!/usr/bin/python3
"""Learned offsets persist: rttlocd on the simulated box store whose site file has no offsets
learns them, saves them to its state file, and after kill -9 and a restart has them back at once
(source "restored", the same values). A torn state file is set aside with one warning and the
daemon runs on; a restored offset its first ranges contradict is learned again; another site's
file is ignored, and each Wi-Fi device keeps its own offsets; without a state directory nothing is
written.
With legacy APs (`SimFtmResponders=no`) the ranges are one-sided and their ~2600 m offsets are
learned. `rttlocctl offsets` shows all of it through the public D-Bus API."""
import glob
import json
import os
import shutil
import signal
import sys
import tempfile
import time
import unittest

sys.path.insert(0, os.path.dirname(__file__))
import harness  # noqa: E402

LEARN_SPEED = 10  # the simulation clock against real time while learning
LEARNED = ("initialised", "learned")


def offsets(bus, *extra):
    result = harness.ctl(bus, "offsets", "--json", *extra)
    if result.returncode != 0:
        raise AssertionError(f"rttlocctl offsets failed ({result.returncode}): {result.stderr}")
    return json.loads(result.stdout)


def device_offsets(state, device="rttloc sim"):
    """The offsets a state file (version 3) keeps for one Wi-Fi device, [] if none."""
    for entry in state["devices"]:
        if entry["device"] == device:
            return entry["offsets"]
    return []


def key(entry):
    return (entry["oui"], entry["band"], entry["mode"])


class OffsetsStateTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.sim_dir = tempfile.mkdtemp(prefix="rttloc-offsets-sim-")
        harness.run([harness.RTTLOC, "simulate", "--scenario", "boxstore", "--no-offsets",
                     "--out", cls.sim_dir, "--walks", "1", "--seconds", "5"], check=True,
                    timeout=300)
        cls.site = os.path.join(cls.sim_dir, "boxstore.site.json")
        site = harness.read_json(cls.site)
        assert not site.get("offsets"), "--no-offsets left offsets in the site file"
        cls.site_name = site["name"]
        truth_dir = os.path.join(cls.sim_dir, "truth")
        harness.run([harness.RTTLOC, "simulate", "--scenario", "boxstore", "--out", truth_dir,
                     "--walks", "1", "--seconds", "1"], check=True, timeout=300)
        truth_site = harness.read_json(os.path.join(truth_dir, "boxstore.site.json"))
        cls.true_offsets = {key(o): o["offset_m"] for o in truth_site["offsets"]}

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.sim_dir, ignore_errors=True)

    def setUp(self):
        self.bus = harness.Bus("session")
        self.state_dir = tempfile.mkdtemp(prefix="rttloc-state-")
        self.state_file = os.path.join(self.state_dir, "offsets.json")
        # Beside the state directory, not in it, and named without "..": tearDown removes the
        # directory first, after which a path through it no longer resolves.
        self.config = self.state_dir + ".conf"
        with open(self.config, "w") as f:
            f.write("[Calibration]\nSaveIntervalSec=1\n")

    def tearDown(self):
        self.bus.close()
        shutil.rmtree(self.state_dir, ignore_errors=True)
        if os.path.exists(self.config):
            os.unlink(self.config)

    def start(self, speed, state_directory=True):
        env = {"STATE_DIRECTORY": self.state_dir} if state_directory else {}
        if not state_directory:
            env["STATE_DIRECTORY"] = ""
        return harness.Daemon(self.bus, ["--config", self.config, "--backend", "sim", "--site",
                                         self.site, "--speed", str(speed)], env=env)

    def wait_for_learned_offsets(self, daemon, timeout):
        """Until at least two keys are initialised or learned; the GetOffsets rows. (The sim
        backend ranges two-sided, as nl80211 initiators do: those keys learn from fixes.)"""
        deadline = time.monotonic() + timeout
        while True:
            if daemon.proc.poll() is not None:
                self.fail(f"rttlocd exited ({daemon.proc.returncode}): {daemon.read_log()}")
            rows = offsets(self.bus)
            learned = [r for r in rows if r["source"] in LEARNED]
            if len(learned) >= 2:
                return rows
            if time.monotonic() > deadline:
                self.fail(f"no offsets learned within {timeout} s: {rows}")
            time.sleep(0.5)

    def wait_for_state_file(self, want_keys, timeout=15):
        deadline = time.monotonic() + timeout
        while True:
            if os.path.exists(self.state_file):
                state = harness.read_json(self.state_file)
                # A file the test wrote in an older version stays until the first save.
                if (state.get("version") == 4
                        and want_keys <= {key(e) for e in device_offsets(state)}):
                    return state
            if time.monotonic() > deadline:
                self.fail(f"{self.state_file} never held {want_keys}")
            time.sleep(0.2)

    def test_learned_offsets_come_back_after_kill_9(self):
        daemon = self.start(LEARN_SPEED)
        self.assertIn("no learned offsets yet", daemon.read_log())
        status = harness.ctl(self.bus, "status")
        self.assertEqual(status.returncode, 0, status.stderr)
        self.assertIn("\n  Radio:    rttloc sim (learned offsets are kept for it)\n", status.stdout)
        self.assertNotIn("Ranging:", status.stdout)  # the simulator ranges
        rows = self.wait_for_learned_offsets(daemon, timeout=150)
        learned_keys = {key(r) for r in rows if r["source"] in LEARNED}
        for row in rows:  # GetOffsets counts the places as the state file will
            if row["source"] == "learned" and row["mode"] == "one_sided":
                self.assertGreaterEqual(row["places"], 1, row)
        self.wait_for_state_file(learned_keys)
        daemon.proc.kill()  # SIGKILL: no clean shutdown, only the periodic saves count
        daemon.proc.wait(timeout=10)
        self.bus.wait_for_owner(False, timeout=10)

        state = harness.read_json(self.state_file)
        self.assertEqual(state["format"], "rttloc-offsets")
        self.assertEqual(state["version"], 4)
        self.assertEqual(state["site"], self.site_name)
        self.assertGreater(state["written_usec"], 0)
        self.assertEqual([d["device"] for d in state["devices"]], ["rttloc sim"])
        self.assertGreater(state["devices"][0]["written_usec"], 0)
        saved = {key(e): e for e in device_offsets(state)}
        self.assertTrue(learned_keys <= set(saved), (learned_keys, saved))
        # A one-sided offset refitted from fixes was learned at one place or more.
        for k, entry in saved.items():
            if entry["source"] == "learned" and entry["mode"] == "one_sided":
                self.assertGreaterEqual(entry["places"], 1, entry)
        for entry in saved.values():
            self.assertIn(entry["source"], LEARNED + ("restored",))

        # At real-time pace the first answer comes long before any refit could move an offset.
        restarted = self.start(1)
        rows = {key(r): r for r in offsets(self.bus)}
        for k, entry in saved.items():
            self.assertIn(k, rows, rows)
            got = rows[k]
            self.assertEqual(got["source"], "restored", got)
            self.assertEqual(got["offset_m"], entry["offset_m"], k)
            self.assertEqual(got["sd_m"], entry["sd_m"], k)
            self.assertEqual(got["n"], entry["n"], k)
            self.assertEqual(got["places"], entry["places"], k)
            self.assertEqual(got["mismatch"], entry["mismatch"], k)
        self.assertIn(f"restored {len(saved)} learned offsets from {self.state_file}",
                      restarted.read_log())

        # The AccessPoint objects say which kind of offset their ranges had subtracted.
        deadline = time.monotonic() + 30
        sources = set()
        while "restored" not in sources and time.monotonic() < deadline:
            time.sleep(0.2)
            connection = self.bus.connect()
            manager = connection.get_object(harness.BUS_NAME, harness.ROOT)
            objects = manager.GetManagedObjects(
                dbus_interface="org.freedesktop.DBus.ObjectManager")
            sources = {str(i[harness.AP_IFACE]["OffsetSource"]) for i in objects.values()
                       if harness.AP_IFACE in i}
            connection.close()
        self.assertIn("restored", sources)

        table = harness.ctl(self.bus, "offsets")
        self.assertEqual(table.returncode, 0, table.stderr)
        lines = table.stdout.splitlines()
        self.assertRegex(lines[0], r"^OUI +BAND +MODE +OFFSET_M +SD_M +N +PLACES +SOURCE +MISMATCH$")
        self.assertTrue(any(" restored " in line for line in lines[1:]), table.stdout)
        for line in lines[1:]:
            self.assertRegex(line, r"^[0-9a-f]{2}:[0-9a-f]{2}:[0-9a-f]{2} +\S+ +(one|two)_sided "
                                   r"+-?\d+\.\d\d +\d+\.\d\d +\d+ +\d+ +\S+ +(yes|no)$")

        # A reload (SIGHUP) saves what changed and reads the file back: nothing learned is lost.
        restarted.proc.send_signal(signal.SIGHUP)
        restarted.wait_for_log("reloaded:", 20, "no reload")
        self.assertGreaterEqual(restarted.read_log().count("learned offsets from"), 2)
        rows = {key(r): r for r in offsets(self.bus)}
        for k in saved:
            self.assertIn(rows[k]["source"], ("restored", "learned"), rows[k])
        self.assertEqual(restarted.stop(), 0, restarted.read_log())

    def test_legacy_aps_are_ranged_one_sided_and_their_offsets_learned(self):
        # The simulated APs do not answer 802.11mc: ranges are one-sided, raw ~2400-2700 m, and the
        # site gives no offsets, so positions wait until self-calibration has initialised keys.
        with open(self.config, "w") as f:
            f.write("[Daemon]\nSimFtmResponders=no\n[Calibration]\nSaveIntervalSec=1\n")
        daemon = self.start(LEARN_SPEED)
        deadline = time.monotonic() + 150
        while True:
            if daemon.proc.poll() is not None:
                self.fail(f"rttlocd exited ({daemon.proc.returncode}): {daemon.read_log()}")
            rows = offsets(self.bus)
            interior = [r for r in rows if r["oui"] == "a0:b1:c2" and r["source"] in LEARNED
                        and r["n"] >= 600]
            if len(interior) >= 3:
                break
            if time.monotonic() > deadline:
                self.fail(f"no one-sided offsets learned from 600 results within 150 s: {rows}")
            time.sleep(0.5)
        self.assertTrue(all(r["mode"] == "one_sided" for r in rows), rows)
        for row in interior:  # the store's own vendor, heard from 17 APs
            error_m = abs(row["offset_m"] - self.true_offsets[key(row)])
            print(f"\n{key(row)}: {row['n']} results, {error_m:.2f} m from the simulator's offset, "
                  f"sd {row['sd_m']:.2f} m", file=sys.stderr)
            # (sd_m is how far the learner still lets its steps go, not an interval: a sanitizer
            # build once saw 4.2 m off with sd 0.57 m at 340 results.)
            self.assertLess(error_m, 5.0, row)
        log = daemon.read_log()
        for row in interior:  # each key's first offset is in the journal, once
            first = f"the first offset of {row['oui']} {row['band']} one_sided is "
            self.assertEqual(log.count(first), 1, log)
        fix = json.loads(harness.ctl(self.bus, "position", "--json").stdout)
        self.assertGreater(fix["UsedAps"], 0, fix)
        self.assertEqual(daemon.stop(), 0, daemon.read_log())
        saved = {key(e) for e in device_offsets(harness.read_json(self.state_file))}
        self.assertTrue({key(r) for r in interior} <= saved, saved)

    def test_a_stale_restored_offset_is_found_and_learned_again(self):
        # A state file from before a change of NIC or AP firmware: the store's own vendor's
        # one-sided offsets are 150 m off. Its first ranges say so; it is learned again, saved.
        with open(self.config, "w") as f:
            f.write("[Daemon]\nSimFtmResponders=no\n[Calibration]\nSaveIntervalSec=1\n")
        stale_keys = [k for k in self.true_offsets if k[0] == "a0:b1:c2" and k[2] == "one_sided"
                      and k[1] != "5g-dfs"]
        self.assertEqual(len(stale_keys), 3, self.true_offsets)
        with open(self.state_file, "w") as f:
            json.dump({"format": "rttloc-offsets", "version": 1, "site": self.site_name,
                       "written_usec": 1, "offsets": [
                           {"oui": k[0], "band": k[1], "mode": k[2],
                            "offset_m": self.true_offsets[k] + 150.0, "sd_m": 0.5, "n": 20000,
                            "source": "learned", "mismatch": False} for k in stale_keys]}, f)
        daemon = self.start(LEARN_SPEED)
        deadline = time.monotonic() + 150
        while True:
            if daemon.proc.poll() is not None:
                self.fail(f"rttlocd exited ({daemon.proc.returncode}): {daemon.read_log()}")
            warnings = [line for line in daemon.read_log().splitlines()
                        if "the restored offset of" in line]
            if len(warnings) == len(stale_keys):
                break
            if time.monotonic() > deadline:
                self.fail(f"not all stale offsets found within 150 s: {daemon.read_log()}")
            time.sleep(0.5)
        for line in warnings:
            self.assertRegex(line, r"warning: the restored offset of a0:b1:c2 \S+ one_sided "
                                   r"\(\d+\.\d m\) is \d+\.\d m from what its first \d+ "
                                   r"ranges say \(\d+\.\d m\): learning it again from there$")
        rows = {key(r): r for r in offsets(self.bus)}
        for k in stale_keys:
            self.assertIn(rows[k]["source"], LEARNED, rows[k])
            self.assertLess(abs(rows[k]["offset_m"] - self.true_offsets[k]), 30.0, rows[k])
        self.assertEqual(daemon.stop(), 0, daemon.read_log())
        saved = {key(e): e for e in device_offsets(harness.read_json(self.state_file))}
        for k in stale_keys:
            self.assertLess(abs(saved[k]["offset_m"] - self.true_offsets[k]), 30.0, saved[k])

    def test_rssi_levels_learned_without_ftm_come_back_too(self):
        # Without FTM the scans' levels are all there is: the band's level at 1 m (P0) is learned
        # from them, kept with the device's offsets, and used from the first scan after a restart.
        with open(self.config, "w") as f:
            f.write("[Ranging]\nFtm=no\n[Calibration]\nSaveIntervalSec=1\n")
        daemon = self.start(LEARN_SPEED)
        deadline = time.monotonic() + 60
        while True:
            state = (harness.read_json(self.state_file) if os.path.exists(self.state_file)
                     else {"devices": []})
            p0s = [p for d in state["devices"] for p in d["rssi_p0"]]
            if any(p["ap"] == "*" for p in p0s):
                break
            if time.monotonic() > deadline:
                self.fail(f"no RSSI P0 saved within 60 s: {daemon.read_log()}")
            time.sleep(0.5)
        self.assertEqual(daemon.stop(), 0, daemon.read_log())
        state = harness.read_json(self.state_file)
        self.assertEqual([d["device"] for d in state["devices"]], ["rttloc sim"])
        p0s = state["devices"][0]["rssi_p0"]
        for p in p0s:
            self.assertIn(p["band"], ("2.4GHz", "5GHz"), p)
            self.assertGreater(p["p0_dbm"], -35.0, p)  # learned: the priors are -40 and -46.7 dBm
        restarted = self.start(1)
        self.assertIn(f"restored 0 learned offsets from {self.state_file} (Wi-Fi device "
                      f"'rttloc sim'), and {len(p0s)} RSSI P0s", restarted.read_log())
        status = harness.ctl(self.bus, "status")
        self.assertIn("Ranging:  none: positions come from scan levels alone", status.stdout)
        # rttlocctl offsets --rssi shows them (GetRssiLevels), as the state file names them.
        result = harness.ctl(self.bus, "offsets", "--rssi", "--json")
        self.assertEqual(result.returncode, 0, result.stderr)
        shown = {(r["ap"], r["band"]): r for r in json.loads(result.stdout)}
        for p in p0s:
            self.assertIn((p["ap"], p["band"]), shown, result.stdout)
            self.assertGreaterEqual(shown[(p["ap"], p["band"])]["n"], p["n"], p)
            self.assertLess(abs(shown[(p["ap"], p["band"])]["p0_dbm"] - p["p0_dbm"]), 3.0, p)
        table = harness.ctl(self.bus, "offsets", "--rssi")
        self.assertEqual(table.returncode, 0, table.stderr)
        lines = table.stdout.splitlines()
        self.assertRegex(lines[0], r"^AP +BAND +P0_DBM +SD_DB +N$")
        self.assertEqual(len(lines), 1 + len(shown), table.stdout)
        for line in lines[1:]:
            self.assertRegex(line, r"^\S+ +(2\.4|5|6)GHz +-?\d+\.\d\d +\d+\.\d\d +\d+$")
        self.assertEqual(restarted.stop(), 0, restarted.read_log())

    def test_a_recording_without_ranges_is_positioned_from_its_scans(self):
        # [Ranging] Ftm=auto (the default): a radio that cannot range, here a recording of scans
        # alone (as a NIC without an FTM initiator makes), is positioned from its scan levels.
        lines = harness.read_text(os.path.join(self.sim_dir, "boxstore-1.replay.jsonl")).splitlines()
        recording = os.path.join(self.state_dir, "scans.replay.jsonl")
        with open(recording, "w") as f:
            f.write("\n".join(line for line in lines if '"type":"range"' not in line) + "\n")
        daemon = harness.Daemon(self.bus, ["--config", self.config, "--backend", "replay",
                                           "--replay", recording, "--site", self.site,
                                           "--speed", "4"],
                                env={"STATE_DIRECTORY": self.state_dir})
        deadline = time.monotonic() + 60
        while True:
            position = harness.ctl(self.bus, "position", "--json")
            if position.returncode == 0:
                break
            if time.monotonic() > deadline or daemon.proc.poll() is not None:
                self.fail("no fix from scan levels: " + daemon.read_log())
            time.sleep(0.5)
        self.assertGreaterEqual(json.loads(position.stdout)["UsedAps"], 3, position.stdout)
        self.assertIn("the recording holds no ranges: positioning from scan levels alone",
                      daemon.read_log())
        status = harness.ctl(self.bus, "status")
        self.assertIn("Ranging:  none: positions come from scan levels alone", status.stdout)
        self.assertEqual(daemon.stop(), 0, daemon.read_log())

    def test_while_no_range_is_usable_fixes_come_from_scan_levels(self):
        # A radio that ranges, but after its first burst no AP answers: once no range has been
        # usable for [Rssi] AnsweredWithinSec, fixes come from scan levels alone, and the journal
        # says so. The 5 s recording loops, each round's first burst answered, so the journal's
        # two lines would alternate every round but for their limit of one a minute.
        lines = harness.read_text(os.path.join(self.sim_dir, "boxstore-1.replay.jsonl")).splitlines()
        recording = os.path.join(self.state_dir, "unanswered.replay.jsonl")
        ranges = 0
        with open(recording, "w") as f:
            for line in lines:
                event = json.loads(line)
                if event.get("type") == "range":
                    ranges += 1
                    if ranges > 1:
                        for result in event["results"]:
                            result["status"] = "no_response"
                            for field in ("dist_m", "dist_sd_m", "rssi_dbm", "successes"):
                                result.pop(field, None)
                f.write(json.dumps(event) + "\n")
        with open(self.config, "a") as f:
            f.write("[Rssi]\nAnsweredWithinSec=1\n")
        daemon = harness.Daemon(self.bus, ["--config", self.config, "--backend", "replay",
                                           "--replay", recording, "--site", self.site,
                                           "--speed", "20"],
                                env={"STATE_DIRECTORY": self.state_dir})
        message = ("no FTM range usable in the last 1 s or since the start ([Rssi] "
                   "AnsweredWithinSec: no AP answers, or its offset is still being learned): "
                   "positioning from scan levels alone")
        daemon.wait_for_log(message, 60, "no fix from scan levels")
        position = harness.ctl(self.bus, "position", "--json")
        self.assertEqual(position.returncode, 0, position.stderr)
        self.assertGreaterEqual(json.loads(position.stdout)["UsedAps"], 3, position.stdout)
        self.assertNotIn("the recording holds no ranges", daemon.read_log())
        # ScanLevelsOnly says whether the daemon ranges, and it does.
        self.assertNotIn("Ranging:  none", harness.ctl(self.bus, "status").stdout)
        # A minute of the recording's clock later (3 s at --speed 20), a round's answered burst.
        again = "FTM ranges are usable again: positioning from them"
        daemon.wait_for_log(again, 60, "ranges never usable again")
        time.sleep(1.5)  # some 30 s of rounds more, each with its answered burst
        log = daemon.read_log()
        self.assertEqual(log.count(message), 1, log)
        self.assertEqual(log.count(again), 1, log)
        self.assertEqual(daemon.stop(), 0, daemon.read_log())

    def test_a_torn_state_file_is_set_aside_and_the_daemon_runs_on(self):
        good = json.dumps({"format": "rttloc-offsets", "version": 1, "site": self.site_name,
                           "written_usec": 1, "offsets": [
                               {"oui": "a0:b1:c2", "band": "5g-low", "mode": "one_sided",
                                "offset_m": 2610.0, "sd_m": 1.0, "n": 100, "source": "learned",
                                "mismatch": False}]}, indent=1)
        torn = good[:len(good) // 2]
        with open(self.state_file, "w") as f:
            f.write(torn)
        daemon = self.start(LEARN_SPEED)
        log = daemon.read_log()
        warnings = [line for line in log.splitlines() if "corrupt" in line]
        self.assertEqual(len(warnings), 1, log)
        self.assertIn("warning:", warnings[0])
        self.assertIn("truncated", warnings[0])
        aside = glob.glob(self.state_file + ".corrupt-*")
        self.assertEqual(len(aside), 1, os.listdir(self.state_dir))
        self.assertRegex(aside[0], r"\.corrupt-\d{10}$")
        self.assertIn(f"set aside as {aside[0]}", warnings[0])
        self.assertEqual(harness.read_text(aside[0]), torn)
        self.assertFalse(any(r["source"] == "restored" for r in offsets(self.bus)))
        # ... and it runs on: fixes come, and what it learns is saved to a new, valid file.
        rows = self.wait_for_learned_offsets(daemon, timeout=150)
        self.wait_for_state_file({key(r) for r in rows if r["source"] in LEARNED})
        self.assertEqual(daemon.stop(), 0, daemon.read_log())
        self.assertEqual(harness.read_json(self.state_file)["version"], 4)
        self.assertEqual(harness.read_text(aside[0]), torn)

    def test_each_wifi_device_keeps_its_own_offsets(self):
        # One-sided offsets depend on the initiator's driver and firmware too: offsets another
        # device learned (here a real NIC's, in a version-2 file, read by the simulator) are not
        # restored, and are kept beside this device's. A version-1 file, which does not say, is
        # restored (and checked), and becomes this device's.
        entry = {"oui": "a0:b1:c2", "band": "5g-low", "mode": "one_sided", "offset_m": 2610.0,
                 "sd_m": 1.0, "n": 100, "source": "learned", "mismatch": False}
        with open(self.state_file, "w") as f:
            json.dump({"format": "rttloc-offsets", "version": 2, "site": self.site_name,
                       "device": "iwlwifi 72.daa05125.0", "written_usec": 1,
                       "offsets": [entry]}, f)
        daemon = self.start(LEARN_SPEED)
        log = daemon.read_log()
        self.assertIn(f"{self.state_file} holds no offsets learned with Wi-Fi device 'rttloc sim' "
                      "(only with 'iwlwifi 72.daa05125.0', which are kept): learning starts "
                      "again", log)
        self.assertNotIn("restored 1 learned offsets", log)
        self.assertFalse(any(r["source"] == "restored" for r in offsets(self.bus)))
        rows = self.wait_for_learned_offsets(daemon, timeout=150)
        self.wait_for_state_file({key(r) for r in rows if r["source"] in LEARNED})
        self.assertEqual(daemon.stop(), 0, daemon.read_log())
        state = harness.read_json(self.state_file)
        self.assertEqual(sorted(d["device"] for d in state["devices"]),
                         ["iwlwifi 72.daa05125.0", "rttloc sim"])
        # Kept as it was, written as version 4: an older file's offsets count as learned at 100
        # places.
        self.assertEqual(device_offsets(state, "iwlwifi 72.daa05125.0"), [dict(entry, places=100)])
        self.assertEqual(
            [d["written_usec"] for d in state["devices"] if d["device"] != "rttloc sim"], [1])

        saved = device_offsets(state)
        daemon = self.start(1)
        self.assertIn(f"restored {len(saved)} learned offsets from {self.state_file} "
                      "(Wi-Fi device 'rttloc sim')", daemon.read_log())
        self.assertEqual(daemon.stop(), 0, daemon.read_log())
        self.assertEqual(device_offsets(harness.read_json(self.state_file),
                                        "iwlwifi 72.daa05125.0"), [dict(entry, places=100)])

        with open(self.state_file, "w") as f:
            json.dump({"format": "rttloc-offsets", "version": 1, "site": self.site_name,
                       "written_usec": 1, "offsets": [entry]}, f)
        daemon = self.start(1)
        self.assertIn(f"restored 1 learned offsets from {self.state_file} (learned with a Wi-Fi "
                      "device that did not say which: now kept for 'rttloc sim')",
                      daemon.read_log())
        self.assertEqual([r["source"] for r in offsets(self.bus) if key(r) == key(entry)],
                         ["restored"])
        self.assertEqual(daemon.stop(), 0, daemon.read_log())
        self.assertEqual([d["device"] for d in harness.read_json(self.state_file)["devices"]],
                         ["rttloc sim"])

    def test_a_recordings_wifi_devices_keep_their_own_offsets(self):
        # rttlocd --record writes a device line before each Wi-Fi device's events. Replayed, each
        # device starts from its own offsets, and where the recording changes device (a USB card
        # swapped while rttlocd ran) what was learned is saved as the former's and the latter's
        # are restored.
        first, second = "iwlwifi 72.daa05125.0", "ath11k_pci WLAN.HSP.1.1"
        k = ("a0:b1:c2", "5g-low", "one_sided")
        true_m = self.true_offsets[k]

        def entry(offset_m):
            return {"oui": k[0], "band": k[1], "mode": k[2], "offset_m": offset_m, "sd_m": 0.5,
                    "n": 1000, "source": "learned", "mismatch": False}
        with open(self.state_file, "w") as f:
            json.dump({"format": "rttloc-offsets", "version": 3, "site": self.site_name,
                       "written_usec": 1, "devices": [
                           {"device": first, "written_usec": 1, "offsets": [entry(true_m)],
                            "rssi_p0": []},
                           {"device": second, "written_usec": 1,
                            "offsets": [entry(true_m + 0.5)], "rssi_p0": []}]}, f)
        lines = harness.read_text(os.path.join(self.sim_dir, "boxstore-1.replay.jsonl")).splitlines()
        events = [json.loads(line) for line in lines[1:]]
        swap_at = next(i for i, e in enumerate(events) if e["t"] >= 2.5)
        recording = os.path.join(self.state_dir, "..", os.path.basename(self.state_dir) + ".jsonl")
        with open(recording, "w") as f:
            f.write(lines[0] + "\n")
            f.write(json.dumps({"t": events[0]["t"], "type": "device", "device": first}) + "\n")
            for i, event in enumerate(events):
                if i == swap_at:
                    f.write(json.dumps({"t": event["t"], "type": "device", "device": second}) + "\n")
                f.write(json.dumps(event) + "\n")
        try:
            daemon = harness.Daemon(self.bus, ["--config", self.config, "--backend", "replay",
                                               "--replay", recording, "--site", self.site,
                                               "--speed", "1"],
                                    env={"STATE_DIRECTORY": self.state_dir})
            swapped = (f"the Wi-Fi device changed from '{first}' to '{second}': what was learned "
                       "is kept for the former")
            daemon.wait_for_log(swapped, 30, "no device change")
            log = daemon.read_log()
            self.assertIn(f"restored 1 learned offsets from {self.state_file} (Wi-Fi device "
                          f"'{first}')", log)
            self.assertIn(f"restored 1 learned offsets from {self.state_file} (Wi-Fi device "
                          f"'{second}')", log)
            self.assertLess(log.index(f"(Wi-Fi device '{first}')"), log.index(swapped))
            self.assertLess(log.index(swapped), log.index(f"(Wi-Fi device '{second}')"))
            # Saved at once, before anything can be lost.
            self.assertEqual(sorted(d["device"] for d in
                                    harness.read_json(self.state_file)["devices"]),
                             sorted([first, second]))
            rows = {key(r): r for r in offsets(self.bus)}
            self.assertAlmostEqual(rows[k]["offset_m"], true_m + 0.5, delta=0.25)
            # The Manager's properties follow within a housekeeping round (a second).
            deadline = time.monotonic() + 10
            while True:
                result = harness.run(["gdbus", "call", "--address", self.bus.address, "--dest",
                                      harness.BUS_NAME, "--object-path", harness.ROOT, "--method",
                                      "org.freedesktop.DBus.Properties.Get", harness.MANAGER_IFACE,
                                      "DeviceIdentity"], timeout=20)
                if (result.stdout.strip() == f"(<'{second}'>,)"
                        or time.monotonic() > deadline):
                    break
                time.sleep(0.2)
            self.assertEqual(result.stdout.strip(), f"(<'{second}'>,)", result.stderr)
            self.assertEqual(daemon.stop(), 0, daemon.read_log())
            state = harness.read_json(self.state_file)
            for device, offset_m in ((first, true_m), (second, true_m + 0.5)):
                saved = {key(e): e for e in device_offsets(state, device)}
                self.assertAlmostEqual(saved[k]["offset_m"], offset_m, delta=0.25, msg=device)
        finally:
            os.unlink(recording)

    def test_a_recording_of_the_simulator_names_it_as_its_device(self):
        # So that the recording, replayed, keeps its learned offsets as the simulator's.
        recording = os.path.join(self.state_dir, "session.replay.jsonl")
        daemon = harness.Daemon(self.bus, ["--config", self.config, "--backend", "sim", "--site",
                                           self.site, "--speed", str(LEARN_SPEED), "--record",
                                           recording], env={"STATE_DIRECTORY": self.state_dir})
        deadline = time.monotonic() + 30
        while '"type":"range"' not in harness.read_text(recording):
            if time.monotonic() > deadline:
                self.fail("nothing recorded: " + daemon.read_log())
            time.sleep(0.2)
        self.assertEqual(daemon.stop(), 0, daemon.read_log())
        lines = [json.loads(line) for line in harness.read_text(recording).splitlines()]
        self.assertEqual(lines[0]["format"], "rttloc-replay")
        self.assertEqual(lines[1], {"t": lines[1]["t"], "type": "device", "device": "rttloc sim"})
        self.assertEqual([line for line in lines if line.get("type") == "device"], [lines[1]])
        self.assertLessEqual(lines[1]["t"], lines[2]["t"])

    def test_rttlocctl_offsets_forget_forgets_them_in_the_daemon_and_on_disk(self):
        entry = {"oui": "a0:b1:c2", "band": "5g-low", "mode": "one_sided", "offset_m": 2610.0,
                 "sd_m": 1.0, "n": 100, "source": "learned", "mismatch": False}
        with open(self.state_file, "w") as f:
            json.dump({"format": "rttloc-offsets", "version": 3, "site": self.site_name,
                       "written_usec": 1, "devices": [
                           {"device": "rttloc sim", "written_usec": 1, "offsets": [entry],
                            "rssi_p0": []},
                           {"device": "iwlwifi 72.daa05125.0", "written_usec": 1,
                            "offsets": [entry], "rssi_p0": []}]}, f)
        daemon = self.start(1)
        self.assertEqual([r["source"] for r in offsets(self.bus) if key(r) == key(entry)],
                         ["restored"])
        result = harness.ctl(self.bus, "offsets", "--forget")
        self.assertEqual(result.returncode, 0, result.stderr)
        self.assertEqual(result.stdout,
                         "forgot 2 learned offsets: learning starts again from the next ranges\n")
        self.assertIn("forgot 2 learned offsets (every Wi-Fi device's, on site "
                      f"'{self.site_name}'), as Manager.ForgetOffsets asked", daemon.read_log())
        self.assertFalse(any(r["source"] in LEARNED + ("restored",) for r in offsets(self.bus)))
        state = harness.read_json(self.state_file)
        self.assertEqual([(d["device"], d["offsets"]) for d in state["devices"]],
                         [("rttloc sim", [])])
        self.assertEqual(daemon.stop(), 0, daemon.read_log())
        both = harness.ctl(self.bus, "offsets", "--forget", "--json")
        self.assertNotEqual(both.returncode, 0)
        self.assertIn("--json excludes --forget", both.stderr)

    def test_another_sites_offsets_are_ignored(self):
        other = {"format": "rttloc-offsets", "version": 1, "site": "Hotel", "written_usec": 1,
                 "offsets": [{"oui": "a0:b1:c2", "band": "5g-low", "mode": "one_sided",
                              "offset_m": 2610.0, "sd_m": 1.0, "n": 100, "source": "learned",
                              "mismatch": False}]}
        with open(self.state_file, "w") as f:
            json.dump(other, f)
        daemon = self.start(1)
        self.assertIn("learned on site 'Hotel'", daemon.read_log())
        self.assertFalse(any(r["source"] == "restored" for r in offsets(self.bus)))
        self.assertEqual(os.listdir(self.state_dir), ["offsets.json"])
        self.assertEqual(daemon.stop(), 0, daemon.read_log())

    def test_without_a_state_directory_nothing_is_written(self):
        daemon = self.start(LEARN_SPEED, state_directory=False)
        self.assertIn("not kept across restarts", daemon.read_log())
        self.wait_for_learned_offsets(daemon, timeout=150)
        time.sleep(2)  # two save intervals
        self.assertEqual(daemon.stop(), 0, daemon.read_log())
        self.assertEqual(os.listdir(self.state_dir), [])

    def test_rttlocctl_offsets_says_why_it_cannot_answer(self):
        absent = harness.ctl(self.bus, "offsets")
        self.assertEqual(absent.returncode, 1)
        self.assertRegex(absent.stderr, r"^rttlocctl: rttlocd is not running on .*\n$")
        system_bus = harness.Bus("system")
        try:
            daemon = harness.Daemon(system_bus, ["--backend", "sim", "--site", self.site])
            denied = harness.ctl(system_bus, "offsets", user="nobody")
            self.assertEqual(denied.returncode, 1)
            self.assertRegex(denied.stderr, r"^rttlocctl: access denied by .*policy")
            self.assertEqual(daemon.stop(), 0, daemon.read_log())
        finally:
            system_bus.close()


if __name__ == "__main__":
    unittest.main()
