#!/usr/bin/env python3
"""End-to-end test of the offline tool `rttloc`: simulate -> evaluate (grid and baselines) -> render
-> calibrate, import of a real venue, and clear one-line errors for bad input.

Usage: rttloc_tool_test.py RTTLOC DATA_DIR"""
import json
import os
import subprocess
import sys
import tempfile
import xml.dom.minidom

RTTLOC, DATA = sys.argv[1], sys.argv[2]
ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
failures = []


def run(*args, ok=True):
    result = subprocess.run([RTTLOC, *args], capture_output=True, text=True, timeout=600)
    if ok and result.returncode != 0:
        raise SystemExit(f"rttloc {' '.join(args)} failed ({result.returncode}):\n{result.stderr}")
    return result


def check(condition, what):
    print(("ok   " if condition else "FAIL ") + what)
    if not condition:
        failures.append(what)


def expect_error(args, fragments, what):
    result = run(*args, ok=False)
    message = result.stderr.strip()
    check(result.returncode != 0 and message.count("\n") == 0 and
          all(f in message for f in fragments), f"{what}: {message!r}")


with tempfile.TemporaryDirectory() as work:
    out = os.path.join(work, "sim")
    run("simulate", "--scenario", "boxstore", "--out", out, "--seconds", "30", "--seed", "3")
    site = os.path.join(out, "boxstore.site.json")
    replay = os.path.join(out, "boxstore-1.replay.jsonl")
    check(os.path.exists(site) and os.path.exists(replay), "simulate writes the site and a replay")

    report = json.loads(run("evaluate", "--site", site, "--replay", replay, "--json").stdout)
    check(set(report["error_m"]) >= {"median", "p90", "p95", "rms", "max"} and
          set(report["update_ms"]) >= {"median", "p99"}, "evaluate --json has the DESIGN keys")
    check(100 <= report["fixes"] <= 121, f"one fix per 0.25 s epoch ({report['fixes']})")
    check(0 < report["error_m"]["median"] < 10, f"grid median {report['error_m']['median']:.2f} m")

    slow = os.path.join(work, "slow")
    run("simulate", "--scenario", "boxstore", "--out", slow, "--seconds", "30", "--seed", "3",
        "--range-period", "1.25")
    slow_replay = os.path.join(slow, "boxstore-1.replay.jsonl")
    round_times = [json.loads(line)["t"] for line in open(slow_replay) if '"type":"range"' in line]
    check(len(round_times) == 24 and
          all(abs(b - a - 1.25) < 1e-9 for a, b in zip(round_times, round_times[1:])),
          f"simulate --range-period 1.25 ranges every 1.25 s ({len(round_times)} rounds in 30 s)")
    expect_error(["simulate", "--scenario", "boxstore", "--out", slow, "--range-period", "0"],
                 ["range period", "0.01 to 60 s"], "simulate --range-period 0 is refused")

    wls = json.loads(run("evaluate", "--site", site, "--replay", replay, "--json",
                         "--method", "wls").stdout)
    check(wls["fixes"] > 0 and wls["method"] == "wls", "evaluate --method wls runs")
    # [Ranging] Ftm=auto (the default) positions a recording without ranges (a NIC without an FTM
    # initiator) from its scan levels, as --no-ftm does from the first scan; Ftm=yes waits for
    # ranges that never come.
    scans_only = os.path.join(work, "scans-only.replay.jsonl")
    with open(scans_only, "w") as f:
        f.writelines(line for line in open(replay) if '"type":"range"' not in line)
    auto = json.loads(run("evaluate", "--site", site, "--replay", scans_only, "--json").stdout)
    ftm_yes = os.path.join(work, "ftm-yes.conf")
    open(ftm_yes, "w").write("[Ranging]\nFtm=yes\n")
    waits = json.loads(run("evaluate", "--site", site, "--replay", scans_only, "--json",
                           "--config", ftm_yes).stdout)
    no_ftm = json.loads(run("evaluate", "--site", site, "--replay", scans_only, "--json",
                            "--no-ftm").stdout)
    check(auto["ftm"] == "auto" and auto["fixes"] > 0 and not auto["replays"][0]["ranged"] and
          (auto["fixes"], auto["error_m"]) == (no_ftm["fixes"], no_ftm["error_m"]) and
          auto["replays"][0]["rssi_used"] > 0 and report["replays"][0]["ranged"] and
          waits["ftm"] == "yes" and waits["fixes"] == 0,
          f"Ftm=auto positions a recording without ranges from its scans ({auto['fixes']} fixes, "
          f"median {auto['error_m']['median']}), Ftm=yes does not ({waits['fixes']})")
    # Per replay, the RSSI P0s in use at its end: the band families' common ones ("*") are fitted
    # from the floor within the first scans, near the simulated APs' level at 1 m, and name the
    # site's APs otherwise.
    site_ids = {ap["id"] for ap in json.load(open(site))["aps"]}
    p0s = auto["replays"][0]["rssi_p0"]
    common = {p0["band"]: p0 for p0 in p0s if p0["ap"] == "*"}
    check(set(common) == {"2.4GHz", "5GHz"} and
          all(-35 < p0["p0_dbm"] < -10 and p0["n"] >= 100 for p0 in common.values()) and
          all(p0["ap"] == "*" or p0["ap"] in site_ids for p0 in p0s),
          "evaluate --json gives each replay's RSSI P0s: " +
          str([(p0["ap"], p0["band"], round(p0["p0_dbm"], 1)) for p0 in p0s][:4]))
    table = run("evaluate", "--site", site, "--replay", replay, replay).stdout
    check(table.count("boxstore-1.replay.jsonl") == 2 and "all" in table,
          "evaluate prints a table row per replay and a total")

    svg = os.path.join(work, "map.svg")
    run("render", "--site", site, "--replay", replay, "--at", "20", "--svg", svg)
    document = xml.dom.minidom.parse(svg)
    check(document.documentElement.tagName == "svg" and "AP responding" in open(svg).read(),
          "render writes a well-formed SVG with the legend")

    calibrated = os.path.join(work, "calibrated.site.json")
    offsets = json.loads(run("calibrate", "--replay", replay, "--json", "--out", calibrated).stdout)
    truth = {(o["oui"], o["band"], o["mode"]): o["offset_m"]
             for o in json.load(open(site))["offsets"]}
    fitted = {(o["oui"], o["band"], o["mode"]): o["offset_m"] for o in offsets["offsets"]}
    common = [k for k in fitted if k in truth]
    check(len(common) >= 3, f"calibrate fits the offsets it has ranges for ({len(common)})")
    interior = [k for k in common if k[0] == "a0:b1:c2"]  # most APs: thousands of ranges in 30 s
    worst = max(abs(fitted[k] - truth[k]) for k in interior)
    check(len(interior) >= 3 and worst < 1.5,
          f"30 s of one-sided ranges fit the interior OUI's offsets within 1.5 m ({worst:.2f} m)")
    check(json.load(open(calibrated))["offsets"], "calibrate --out writes the offsets block")

    # The RSSI model's walls and obstacles (docs/models.md section 8): the simulated store's levels
    # lose 0.6 dB per shelf face crossed and fall with n = 2.3 (docs/simulator.md); its 30 s cross
    # thousands of shelf faces, few counters and walls.
    rssi = json.loads(run("calibrate", "--rssi", "--replay", replay, "--json").stdout)["rssi"]
    shelf = rssi["obstacles"]["shelf"]
    check(shelf["edges_crossed"] > 1000 and abs(shelf["loss_db"] - 0.6) < 0.25 and
          2.0 < rssi["PathLossExponent"] < 2.8 and rssi["walls_crossed"] > 0 and
          rssi["MaxCrossingLossDb"] == 60 and
          rssi["levels"] > 300 and rssi["ShadowingDb"] > 0,
          f"calibrate --rssi fits the shelves' loss ({shelf['loss_db']:.2f} dB per face) and the "
          f"exponent ({rssi['PathLossExponent']:.2f})")
    # Intervals of a bootstrap over clusters (one AP near one place), each around its fit.
    ci95 = [(rssi["PathLossExponent_ci95"], rssi["PathLossExponent"]),
            (shelf["ci95_db"], shelf["loss_db"])]
    check(rssi["clusters"] >= 10 and
          all(pair is not None and pair[0] <= value <= pair[1] for pair, value in ci95),
          f"calibrate --rssi gives 95% intervals about its fits ({ci95})")
    lines = run("calibrate", "--rssi", "--replay", replay).stdout
    fitted_conf = os.path.join(work, "rssi.conf")
    open(fitted_conf, "w").write(lines[lines.index("[Rssi]"):lines.index("site ")])
    with_losses = json.loads(run("evaluate", "--site", site, "--replay", replay, "--json",
                                 "--no-ftm", "--config", fitted_conf).stdout)
    check(with_losses["fixes"] > 0 and "ObstacleLossDb=" in lines,
          "calibrate --rssi prints rttlocd.conf lines that evaluate --config takes")
    # --rssi-out writes them, with the comments they rest on, as a drop-in of rttlocd.conf.
    main_conf = os.path.join(work, "main.conf")
    open(main_conf, "w").write(open(os.path.join(ROOT, "etc", "rttlocd.conf")).read())
    os.mkdir(main_conf + ".d")
    drop_in = os.path.join(main_conf + ".d", "50-rssi.conf")
    run("calibrate", "--rssi", "--replay", replay, "--rssi-out", drop_in, "--json")
    through_drop_in = json.loads(run("evaluate", "--site", site, "--replay", replay, "--json",
                                     "--no-ftm", "--config", main_conf).stdout)
    check(open(drop_in).read().startswith("# RSSI path loss") and
          through_drop_in["error_m"] == with_losses["error_m"],
          "calibrate --rssi-out writes a drop-in that rttlocd.conf.d/ applies")
    expect_error(["calibrate", "--rssi", "--replay", replay, "--rssi-out",
                  os.path.join(work, "no-such-folder", "50-rssi.conf")],
                 ["no-such-folder/50-rssi.conf", "cannot create"],
                 "calibrate --rssi-out into a folder that is not there is refused")
    expect_error(["calibrate", "--replay", replay, "--rssi-out", drop_in], ["needs --rssi"],
                 "calibrate --rssi-out without --rssi is refused")
    # A NIC without FTM walked with truth: scan levels and no ranges.
    levels_only = json.loads(run("calibrate", "--rssi", "--site", site, "--replay", scans_only,
                                 "--json").stdout)
    check(levels_only["rssi"] == rssi and "offsets" not in levels_only,
          "calibrate --rssi fits a recording without ranges, as it does with them")
    expect_error(["calibrate", "--rssi", "--site", site, "--replay", scans_only, "--out",
                  os.path.join(work, "never.site.json")],
                 ["no successful ranges"], "calibrate --rssi --out without ranges is refused")

    blind = os.path.join(work, "blind")
    run("simulate", "--scenario", "boxstore", "--out", blind, "--seconds", "30", "--no-offsets")
    own = json.loads(run("calibrate", "--self", "--replay",
                         os.path.join(blind, "boxstore-1.replay.jsonl"), "--json").stdout)
    learned = {(o["oui"], o["band"], o["mode"]): o["offset_m"] for o in own["offsets"]}
    blind_interior = [k for k in interior if k in learned]
    blind_worst = max(abs(learned[k] - truth[k]) for k in blind_interior)
    check(len(blind_interior) >= 3 and blind_worst < 3.0,
          f"calibrate --self without truth or offsets gets the interior OUI within 3 m "
          f"({blind_worst:.2f} m)")

    rounds = json.loads(run("calibrate", "--self", "--iterations", "2", "--replay",
                            os.path.join(blind, "boxstore-1.replay.jsonl"), "--json").stdout)
    relearned = {(o["oui"], o["band"], o["mode"]): o["offset_m"] for o in rounds["offsets"]}
    rounds_worst = max(abs(relearned[k] - truth[k]) for k in blind_interior if k in relearned)
    check(rounds["iterations"] == 2 and relearned != learned and rounds_worst < 3.0,
          f"calibrate --self --iterations 2 refits against fixes made with its first offsets "
          f"({rounds_worst:.2f} m)")
    expect_error(["calibrate", "--iterations", "2", "--replay", replay], ["--iterations", "--self"],
                 "calibrate --iterations without --self is refused")

    blind_site = os.path.join(blind, "boxstore.site.json")
    blind_replay = os.path.join(blind, "boxstore-1.replay.jsonl")
    state = os.path.join(work, "offsets.json")
    offsets_trace = os.path.join(work, "offsets.jsonl")
    first = json.loads(run("evaluate", "--site", blind_site, "--replay", blind_replay, "--json",
                           "--save-state", state, "--offsets-trace", offsets_trace).stdout)
    saved = json.load(open(state))
    final = {(o["oui"], o["band"], o["mode"]): o for o in first["offsets"]
             if o["source"] in ("initialised", "learned")}
    learned_keys = set(final)
    check(saved["format"] == "rttloc-offsets" and saved["site"] == json.load(open(blind_site))["name"]
          and [d["device"] for d in saved["devices"]] == [""]
          and {(o["oui"], o["band"], o["mode"]) for o in saved["devices"][0]["offsets"]}
          == learned_keys and len(learned_keys) >= 3,
          f"evaluate --save-state writes the {len(learned_keys)} offsets it learned as a state file")
    changes = [json.loads(line) for line in open(offsets_trace)]
    last_change, firsts, ordered = {}, set(), True
    for change in changes:
        k = (change["oui"], change["band"], change["mode"])
        ordered &= k not in last_change or change["t"] >= last_change[k]["t"]
        last_change[k] = change
        if change["first"]:
            firsts.add(k)
    check(changes and ordered and learned_keys <= firsts
          and all(last_change[k]["offset_m"] == o["offset_m"] and last_change[k]["n"] == o["n"]
                  for k, o in final.items()),
          f"evaluate --offsets-trace writes each key's first offset and every change after, in "
          f"order, ending with the offsets --json reports ({len(changes)} changes, "
          f"{len(firsts)} first, {len(final)} keys)")
    again = json.loads(run("evaluate", "--site", blind_site, "--replay", blind_replay, "--json",
                           "--state", state).stdout)
    check(again["fixes"] > first["fixes"],
          f"evaluate --state starts from the saved offsets: fixes at once ({again['fixes']} "
          f"against {first['fixes']})")
    chained = json.loads(run("evaluate", "--site", blind_site, "--replay", blind_replay,
                             blind_replay, "--json", "--chain").stdout)["replays"]
    check([(r["fixes"], r["error_m"]) for r in chained] ==
          [(first["fixes"], first["error_m"]), (again["fixes"], again["error_m"])],
          "evaluate --chain starts the second replay from what the first ended with, as "
          "--save-state then --state do")
    unchained = json.loads(run("evaluate", "--site", blind_site, "--replay", blind_replay,
                               blind_replay, "--json").stdout)["replays"]
    check(unchained[1]["fixes"] == first["fixes"],
          "without --chain every replay starts from nothing learned")
    # A recording that names its Wi-Fi device (rttlocd --record writes a device line) saves its
    # offsets under that device, and does not start from another device's.
    lines = open(blind_replay).read().splitlines()
    first_t = json.loads(lines[1])["t"]
    named_replay = os.path.join(work, "named.replay.jsonl")
    with open(named_replay, "w") as f:
        f.write("\n".join([lines[0], json.dumps({"t": first_t, "type": "device",
                                                 "device": "iwlwifi 72.daa05125.0"})]
                          + lines[1:]) + "\n")
    named_state = os.path.join(work, "named.json")
    named = json.loads(run("evaluate", "--site", blind_site, "--replay", named_replay, "--json",
                           "--state", state, "--save-state", named_state).stdout)
    check(named["fixes"] == again["fixes"] and
          [d["device"] for d in json.load(open(named_state))["devices"]] ==
          ["iwlwifi 72.daa05125.0"],
          "evaluate --state gives a named recording an unnamed state's offsets, and --save-state "
          "keeps them under its device")
    other_state = os.path.join(work, "other.json")
    other = json.load(open(named_state))
    other["devices"][0]["device"] = "ath11k_pci WLAN.HSP.1.1"
    json.dump(other, open(other_state, "w"))
    result = run("evaluate", "--site", blind_site, "--replay", named_replay, "--json", "--state",
                 other_state)
    check(json.loads(result.stdout)["fixes"] == first["fixes"] and
          f"{other_state} holds no offsets learned with Wi-Fi device 'iwlwifi 72.daa05125.0' "
          "(only with 'ath11k_pci WLAN.HSP.1.1', which are kept)" in result.stderr,
          f"evaluate --state does not start a recording from another device's offsets: "
          f"{result.stderr.strip()!r}")
    # A recording whose Wi-Fi device changes midway (a card swapped while rttlocd ran) is replayed
    # as rttlocd replays it: each device starts from its own offsets, what was learned with the
    # first is kept for it, and --save-state keeps both.
    first_device, second_device = "iwlwifi 72.daa05125.0", "ath11k_pci WLAN.HSP.1.1"
    k = ("a0:b1:c2", "2g4", "one_sided")

    def entry(offset_m):
        return {"oui": k[0], "band": k[1], "mode": k[2], "offset_m": offset_m, "sd_m": 0.5,
                "n": 1000, "source": "learned", "mismatch": False}
    both_state = os.path.join(work, "both.json")
    json.dump({"format": "rttloc-offsets", "version": 3, "site": saved["site"], "written_usec": 1,
               "devices": [{"device": d, "written_usec": 1, "offsets": [entry(m)], "rssi_p0": []}
                           for d, m in ((first_device, truth[k]),
                                        (second_device, truth[k] + 3.0))]},
              open(both_state, "w"))
    swapped_replay = os.path.join(work, "swapped.replay.jsonl")
    with open(swapped_replay, "w") as f:
        f.write(lines[0] + "\n")
        f.write(json.dumps({"t": first_t, "type": "device", "device": first_device}) + "\n")
        events = lines[1:]
        swap_at = next(i for i, e in enumerate(events) if json.loads(e)["t"] >= first_t + 15)
        for i, event in enumerate(events):
            if i == swap_at:
                f.write(json.dumps({"t": json.loads(event)["t"], "type": "device",
                                    "device": second_device}) + "\n")
            f.write(event + "\n")
    both_saved = os.path.join(work, "both-saved.json")
    result = run("evaluate", "--site", blind_site, "--replay", swapped_replay, "--json", "--state",
                 both_state, "--save-state", both_saved)
    restored = [result.stderr.find(f"restored 1 learned offsets from {both_state} (Wi-Fi device "
                                   f"'{d}')") for d in (first_device, second_device)]
    change = result.stderr.find(f"warning: {swapped_replay}: the Wi-Fi device changed from "
                                f"'{first_device}' to '{second_device}'")
    at_end = {(o["oui"], o["band"], o["mode"]): o["offset_m"]
              for o in json.loads(result.stdout)["offsets"]}
    kept = {d["device"]: {(o["oui"], o["band"], o["mode"]): o["offset_m"] for o in d["offsets"]}
            for d in json.load(open(both_saved))["devices"]}
    # The second device's +3 m is learned down from for 15 s (its 1000 results weigh against
    # some 300 new ones); the first device's learning alone would end near 0.
    check(0 <= restored[0] < change < restored[1] and 1.5 < at_end[k] - truth[k] < 3.0 and
          sorted(kept) == sorted([first_device, second_device]) and
          abs(kept[first_device][k] - truth[k]) < 1.0 and kept[second_device][k] == at_end[k],
          f"evaluate follows a recording's change of Wi-Fi device as rttlocd does (at the end "
          f"{at_end[k] - truth[k]:+.2f} m, kept {kept.get(first_device, {}).get(k, 0) - truth[k]:+.2f}"
          f" m for the first): {result.stderr.strip()!r}")
    other_replay = os.path.join(work, "other.replay.jsonl")
    open(other_replay, "w").write(open(named_replay).read().replace(
        "iwlwifi 72.daa05125.0", "ath11k_pci WLAN.HSP.1.1"))
    result = run("calibrate", "--site", blind_site, "--replay", named_replay, other_replay,
                 "--json")
    check("the replays come from 2 Wi-Fi devices ('iwlwifi 72.daa05125.0', 'ath11k_pci "
          "WLAN.HSP.1.1'); one-sided offsets depend on the device" in result.stderr,
          f"calibrate warns when its replays come from several Wi-Fi devices: "
          f"{result.stderr.strip()!r}")
    alone = run("calibrate", "--site", blind_site, "--replay", named_replay, "--json")
    check(alone.stderr == "", f"calibrate says nothing of one device: {alone.stderr.strip()!r}")
    elsewhere = os.path.join(work, "elsewhere.json")
    json.dump(dict(saved, site="Elsewhere"), open(elsewhere, "w"))
    expect_error(["evaluate", "--site", blind_site, "--replay", blind_replay, "--state", elsewhere],
                 ["elsewhere.json", "Elsewhere"], "evaluate --state refuses another site's state")
    torn = os.path.join(work, "torn.json")
    open(torn, "w").write(open(state).read()[:40])
    expect_error(["evaluate", "--site", blind_site, "--replay", blind_replay, "--state", torn],
                 ["torn.json"], "evaluate --state names a torn state file")

    survey = os.path.join(work, "survey")
    run("simulate", "--scenario", "boxstore", "--out", survey, "--walks", "0", "--survey", "5",
        "--dwell", "2", "--ap-to-ap")
    points = json.loads(run("calibrate", "--replay",
                            os.path.join(survey, "boxstore-survey5.replay.jsonl"), "--json",
                            "--points-needed", "1").stdout)["points_needed"]
    check(points["tolerance_m"] == 1 and points["keys"] and
          all(1 <= k["median_needed"] <= k["points"] <= 5 for k in points["keys"]),
          "a 5-point survey reports the points each offset needed")
    check(os.path.exists(os.path.join(survey, "boxstore-ap-to-ap.replay.jsonl")) and
          not os.path.exists(os.path.join(survey, "boxstore-1.replay.jsonl")),
          "simulate --walks 0 --ap-to-ap writes the AP-to-AP survey only")

    venue = os.path.join(work, "lab")
    summary = run("import", "rtt-walks", os.path.join(DATA, "rtt-walks", "Laboratory"),
                  "--out", venue).stdout
    check("10 walks" in summary and "10380 epochs" in summary, "import reports the venue")
    # The walk for the venue, chosen on its first circle: Laboratory's estimates lag with the
    # adaptive walk, and the walk at full speed is better there (docs/models.md section 4). Each
    # candidate's figures are what evaluate gives with the same offsets and walk.
    circle = [os.path.join(venue, f"Laboratory-1{phone}.replay.jsonl") for phone in ("13", "24")]
    lab_site = os.path.join(work, "lab-circle.site.json")
    walk = json.loads(run("calibrate", "--walk", "--replay", *circle, "--json",
                          "--out", lab_site).stdout)["walk"]
    scores = {c["AdaptiveSpeed"]: c for c in walk["candidates"]}
    full_speed = os.path.join(work, "full-speed.conf")
    open(full_speed, "w").write("[Motion]\nAdaptiveSpeed=no\n")
    same = True
    for name, extra in (("yes", []), ("no", ["--config", full_speed])):
        evaluated = json.loads(run("evaluate", "--site", lab_site, "--replay", *circle, "--json",
                                   *extra).stdout)
        same = same and name in scores and (scores[name]["fixes"], scores[name]["median_m"],
                                            scores[name]["p90_m"]) == (
            evaluated["fixes"], evaluated["error_m"]["median"], evaluated["error_m"]["p90"])
    check(same and set(scores) == {"yes", "no"} and walk["AdaptiveSpeed"] == "no" and
          scores["no"]["median_m"] < scores["yes"]["median_m"],
          "calibrate --walk chooses Laboratory's walk on its first circle, scored as evaluate "
          f"scores it ({[(n, round(c['median_m'], 2)) for n, c in scores.items()]})")
    expect_error(["calibrate", "--walk", "--self", "--replay", *circle], ["--walk", "--self"],
                 "calibrate --walk --self is refused")

    uji = os.path.join(work, "uji")
    summary = run("import", "uji-rtt-eval", os.path.join(DATA, "uji-rtt-eval"), "--out", uji).stdout
    check("04_P1-rtt.csv: 1 points, 817 ranges, 3 failed" in summary and
          "01_rtt-poco.csv: 8 points, 1370 ranges" in summary, "import uji-rtt-eval reports its files")
    lab = [os.path.join(uji, f"uji-lab-{p}.replay.jsonl") for p in ("P1", "P2", "P3")]
    fit = json.loads(run("calibrate", "--replay", *lab, "--json", "--points-needed", "0.5").stdout)
    keys = {(o["oui"], o["mode"]) for o in fit["offsets"]}
    check(keys == {("90:ca:fa", "two_sided"), ("24:e5:0f", "two_sided")},
          f"calibrate fits one offset per OUI of the lab ({sorted(keys)})")
    check(all(k["points"] == 3 for k in fit["points_needed"]["keys"]),
          "three replays at three points count as three known points")
    wrong = run("evaluate", "--site", site, "--replay", lab[0], "--json")
    check(json.loads(wrong.stdout)["fixes"] == 0 and
          "none of its 4 BSSIDs is an AP of site" in wrong.stderr,
          "evaluate on the wrong site ends with no fix and says why")
    poco = json.loads(run("calibrate", "--replay", os.path.join(uji, "uji-poco.replay.jsonl"),
                          "--json").stdout)["offsets"]
    check(len(poco) == 1 and 1.0 < poco[0]["offset_m"] < 2.0,
          f"the POCO's offset from tape-measured distances is 1-2 m ({poco})")

    expect_error(["evaluate", "--site", os.path.join(work, "nope.site.json"), "--replay", replay],
                 ["nope.site.json"], "a missing site is named")
    broken = os.path.join(work, "broken.replay.jsonl")
    lines = open(replay).read().splitlines()
    lines[3] = lines[3].replace('"type"', '"tipe"', 1)
    open(broken, "w").write("\n".join(lines) + "\n")
    expect_error(["evaluate", "--site", site, "--replay", broken], ["broken.replay.jsonl:4"],
                 "a bad replay line is named by file and line")
    bad_conf = os.path.join(work, "bad.conf")
    open(bad_conf, "w").write("[Grid]\nCellMeters=zero\n")
    expect_error(["evaluate", "--site", site, "--replay", replay, "--config", bad_conf],
                 ["bad.conf:2", "CellMeters"], "a bad config value is named by file, line, key")
    expect_error(["render", "--site", site, "--replay", replay, "--at", "999", "--svg", svg],
                 ["--at"], "render refuses a time outside the replay")
    bad_site = os.path.join(work, "bad.site.json")
    data = json.load(open(site))
    data["aps"][0]["position"] = [1, 2]
    json.dump(data, open(bad_site, "w"))
    expect_error(["evaluate", "--site", bad_site, "--replay", replay],
                 ["bad.site.json", "aps[0].position"], "a bad site value is named by key")

print(f"{len(failures)} failed" if failures else "all passed")
sys.exit(1 if failures else 0)
