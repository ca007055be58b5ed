#!/bin/sh
# Checks on bookworm-backports' 6.12, whose mac80211_hwsim can have PMSR radios answered by a
# userspace medium: capabilities, scans through the medium, the kernel's extack text, ranging to a
# position against the scenario's truth, a medium killed mid-measurement, and a radio that goes
# away and comes back.
echo "CHECKS 9"
. /etc/guest-lib.sh

insmod /lib/modules/mac80211_hwsim.ko radios=4
sleep 1
hostapd -B /etc/hostapd-0.conf /etc/hostapd-1.conf /etc/hostapd-2.conf /etc/hostapd-3.conf >/tmp/hostapd.log 2>&1 ||
  { echo "INFO hostapd failed"; cat /tmp/hostapd.log; }
idx=$(hwsim-medium new-radio)
echo "INFO PMSR radio $idx"
sleep 1
sta=$(for d in /sys/class/net/wlan*; do n=${d##*/}; grep -q "^DEVTYPE=wlan" "$d/uevent" 2>/dev/null; \
      [ -e "/sys/class/net/$n/phy80211/name" ] && [ "$(cat /sys/class/net/$n/phy80211/name)" = "phy$idx" ] && echo "$n"; done | head -1)
echo "INFO PMSR interface ${sta:-none}"
ip link set "$sta" up
sleep 1

rttloc-kprobe device >/tmp/device.txt 2>&1
check "6.12 capabilities of the PMSR radio (FTM initiator, 4 peers, widths)" /tmp/device.txt \
  "^device $sta ifindex [0-9]+ address 02:00:00:00:0$idx:00 wiphy $idx ftm_initiator yes max_peers 4 bandwidths 20-noht,20,40,80 state idle\$"

hwsim-medium medium /etc/scenario.txt 0,1,2,3,$idx >/tmp/medium1.log 2>&1 &
medium=$!
wait_for /tmp/medium1.log '^registered' 10 || echo "INFO the medium did not register"
sleep 2
rttloc-kprobe scan >/tmp/scan.txt 2>&1
n=0
for i in 0 1 2 3; do
  ch=2412; [ "$i" -ge 2 ] && ch=2437
  grep -qE "^bss 02:00:00:00:0$i:00 freq $ch signal [-0-9.]+ bw 20 ftm 1 ssid rttloc-ap$i\$" /tmp/scan.txt && n=$((n + 1))
done
if [ "$n" -eq 4 ]; then pass "6.12 scan through the medium finds the 4 APs"; else
  fail "6.12 scan through the medium finds the 4 APs" "found $n"; sed 's/^/INFO   /' /tmp/scan.txt; fi

rttloc-kprobe raw 02:00:00:00:00:00 2412 40 >/tmp/raw.txt 2>&1
check "6.12 a request the kernel rejects carries its extack text" /tmp/raw.txt \
  'reason: PEER_MEASUREMENT_START: Invalid argument \(-22\): invalid channel definition'

if [ -x /bin/rttlocctl ]; then
  rttlocctl range 02:00:00:00:00:00 02:00:00:00:02:00 >/tmp/ctl-range.txt 2>&1
  sed 's/^/INFO rttlocctl range: /' /tmp/ctl-range.txt
  if grep -qE '^Peer 02:00:00:00:00:00: status=success @[0-9.]+ s \[boottime\]$' /tmp/ctl-range.txt &&
     grep -qE 'mode two_sided, attempts 2, successes 2, distance [0-9]+\.[0-9]{3} m \(sd [0-9.]+ m\), rssi -[0-9]+\.[0-9] dBm$' /tmp/ctl-range.txt; then
    pass "6.12 rttlocctl range prints each peer with metres and signed RSSI"
  else
    fail "6.12 rttlocctl range prints each peer with metres and signed RSSI" "see the output above"
  fi
else
  fail "6.12 rttlocctl range prints each peer with metres and signed RSSI" "rttlocctl was not built"
fi

# The position: from rttlocd over D-Bus (GetPosition, read with busctl) when it is built, else from
# the probe running the same pipeline; both against the medium's truth.
name="6.12 ranging through the kernel gives a position within 2 m of the truth"
if have_daemon; then
  name="$name (rttlocd over D-Bus: Device properties, GetPosition)"
  mkdir -p /tmp/state
  export STATE_DIRECTORY=/tmp/state  # as systemd's StateDirectory= would
  if start_daemon --record /tmp/session.replay.jsonl; then
    dev=/org/rttloc/Locator1/Device/$(cat /sys/class/net/$sta/ifindex)
    n=0
    until [ -n "$(prop "$dev" Device FtmInitiator)" ] || [ "$n" -gt 50 ]; do n=$((n + 1)); sleep 0.2; done
    caps="$(prop "$dev" Device FtmInitiator); $(prop "$dev" Device MaxPeers); $(prop "$dev" Device Bandwidths); $(prop "$dev" Device RangingModes)"
    echo "INFO busctl: $dev FtmInitiator; MaxPeers; Bandwidths; RangingModes: $caps"
    sleep 25
    echo "INFO busctl: Manager.State $(prop /org/rttloc/Locator1 Manager State)"
    identity=$(prop /org/rttloc/Locator1 Manager DeviceIdentity)
    echo "INFO busctl: Manager.DeviceIdentity $identity"
    busctl --address="$bus" call org.rttloc.Locator1 /org/rttloc/Locator1 org.rttloc.Locator1.Manager GetPosition \
      >/tmp/position.txt 2>&1
    truth=$(grep '^truth ' /tmp/medium1.log | tail -1)
    echo "INFO GetPosition: $(cat /tmp/position.txt)"
    echo "INFO medium: $truth"
    # GetPosition's a{sv}: ... "X" d <x> "Y" d <y> ...; the truth line: truth <t> <x> <y> <z>.
    err=$( (tr ' ' '\n' </tmp/position.txt; echo "$truth" | tr ' ' '\n') | awk '
      prev2 == "\"X\"" { x = $1 } prev2 == "\"Y\"" { y = $1 }
      prev == "truth" { t = 1 } t == 2 { tx = $1 } t == 3 { ty = $1 } t > 0 { t++ }
      { prev2 = prev; prev = $1 }
      END { if (x == "" || y == "" || tx == "" || ty == "") print "none";
            else printf "%.4f", (x - tx) * (x - tx) + (y - ty) * (y - ty) }')
    # (busybox awk has no sqrt: compare the squared error with (2 m)^2.)
    echo "INFO squared position error ${err:-none} m^2"
    # hwsim's PMSR radio measures 802.11mc only: RangingModes is two-sided alone.
    if [ "$caps" = 'b true; u 4; as 4 "20-noht" "20" "40" "80"; as 1 "two_sided"' ] && [ -n "$err" ] && [ "$err" != none ] &&
       awk -v e="$err" 'BEGIN { exit !(e < 4.0) }'; then
      pass "$name"
    else
      fail "$name" "squared error ${err:-none} m^2, Device: $caps"; sed 's/^/INFO   rttlocd: /' /tmp/rttlocd.log | tail -20
    fi
    stop_daemon
    # The learned offsets are saved under the device they were learned with: ETHTOOL_GDRVINFO's
    # driver and firmware, which cfg80211 answers for hwsim as for any Wi-Fi netdev, and which
    # the Manager publishes.
    device=$(grep '"device"' /tmp/state/offsets.json 2>/dev/null)
    echo "INFO offsets.json: ${device:-no device line} ($(grep -c '"oui"' /tmp/state/offsets.json 2>/dev/null) offsets)"
    grep "Wi-Fi device" /tmp/rttlocd.log | sed 's/^/INFO   rttlocd: /'
    if echo "$device" | grep -q '"device": "mac80211_hwsim ' &&
       echo "$identity" | grep -q '^s "mac80211_hwsim ' &&
       grep -q "learned offsets are kept for Wi-Fi device 'mac80211_hwsim " /tmp/rttlocd.log; then
      pass "6.12 learned offsets are saved under the Wi-Fi device's driver and firmware"
    else
      fail "6.12 learned offsets are saved under the Wi-Fi device's driver and firmware" "see above"
    fi
    # --record: the session as a replay (header, the scans with the four APs, successful ranges).
    rec=/tmp/session.replay.jsonl
    ranges=$(grep '"type":"range"' "$rec" 2>/dev/null | grep -c '"status":"success"')
    echo "INFO --record: $(grep -c '' "$rec" 2>/dev/null) lines, $ranges with successful ranges; first: $(head -1 "$rec" 2>/dev/null)"
    seen=$(grep '"type":"scan"' "$rec" 2>/dev/null | grep -c '"seen_s":')
    echo "INFO --record: $seen scan lines carry the kernel's last-seen times (seen_s)"
    # The Wi-Fi device goes first, before its events: a replay keeps its offsets apart.
    echo "INFO --record: second line: $(sed -n 2p "$rec" 2>/dev/null)"
    if head -1 "$rec" | grep -q '"format":"rttloc-replay"' && [ "${ranges:-0}" -ge 10 ] &&
       grep '"type":"scan"' "$rec" | grep -q '02:00:00:00:03:00' && [ "${seen:-0}" -ge 1 ] &&
       sed -n 2p "$rec" | grep '"type":"device"' | grep -q '"device":"mac80211_hwsim '; then
      pass "6.12 rttlocd --record writes the session as a replay"
    else
      fail "6.12 rttlocd --record writes the session as a replay" "see above"; head -3 "$rec" | sed 's/^/INFO   /'
    fi
  else
    fail "$name" "rttlocd did not start"
    fail "6.12 rttlocd --record writes the session as a replay" "rttlocd did not start"
    fail "6.12 learned offsets are saved under the Wi-Fi device's driver and firmware" "rttlocd did not start"
  fi
  unset STATE_DIRECTORY
else
  fail "6.12 rttlocd --record writes the session as a replay" "rttlocd was not built"
  fail "6.12 learned offsets are saved under the Wi-Fi device's driver and firmware" "rttlocd was not built"
  rttloc-kprobe locate /etc/site.json 25 /tmp/medium1.log >/tmp/locate.txt 2>&1
  grep -E '^(compared|counters)' /tmp/locate.txt | sed 's/^/INFO /'
  if awk '/^compared/ { ok = ($2 >= 10 && $4 >= 0 && $4 < 2.0) } END { exit ok ? 0 : 1 }' /tmp/locate.txt; then
    pass "$name"
  else
    fail "$name" "see below"
    grep -vE '^(error|fix) ' /tmp/locate.txt | sed 's/^/INFO   /' | tail -40
  fi
fi
tail -2 /tmp/medium1.log | sed 's/^/INFO medium: /'
kill "$medium"; wait "$medium" 2>/dev/null

# A medium that stops answering, then is killed with a measurement pending; then the radio is
# deleted and created again (hwsim's abort bug leaves it busy otherwise) and a new medium serves it.
hwsim-medium medium /etc/scenario.txt 0,1,2,3,$idx --hang-after 6 >/tmp/medium2.log 2>&1 &
medium=$!
wait_for /tmp/medium2.log '^registered' 10
new_radio() {  # creates the PMSR radio again, brings its interface up, starts a medium for it
  idx2=$(hwsim-medium new-radio)
  sleep 1
  sta2=$(for d in /sys/class/net/wlan*; do n=${d##*/}; [ -e "$d/phy80211/name" ] && \
         [ "$(cat $d/phy80211/name)" = "phy$idx2" ] && echo "$n"; done | head -1)
  echo "INFO new PMSR radio $idx2 interface ${sta2:-none}"
  ip link set "$sta2" up
  hwsim-medium medium /etc/scenario.txt 0,1,2,3,$idx2 >/tmp/medium3.log 2>&1 &
  medium=$!
}
kill_name="6.12 killing the medium mid-measurement is reported and the backend keeps working"
back_name="6.12 a radio that goes away and comes back is no-device, then used again"
if have_daemon; then
  kill_name="$kill_name (rttlocd: the watchdog's reason recorded, State over D-Bus)"
  back_name="$back_name (rttlocd: State over D-Bus)"
  state_is() {  # <pattern> <seconds>
    n=0
    until prop /org/rttloc/Locator1 Manager State | grep -qE "$1"; do
      n=$((n + 1)); [ "$n" -gt $(($2 * 5)) ] && return 1; sleep 0.2
    done
  }
  manager() { echo "State $(prop /org/rttloc/Locator1 Manager State), StateReason $(prop /org/rttloc/Locator1 Manager StateReason), ScanLevelsOnly $(prop /org/rttloc/Locator1 Manager ScanLevelsOnly)"; }
  # Recorded, so the results the daemon got (the watchdog's reason among them) can be read back.
  start_daemon --record /tmp/kill.replay.jsonl
  wait_for /tmp/medium2.log '^hanging' 30 && kill -9 "$medium"
  if state_is '"degraded"' 30 && kill -0 "$daemon" 2>/dev/null &&
     grep -q '"reason":"measurement timed out' /tmp/kill.replay.jsonl; then
    echo "INFO busctl after the kill: $(manager)"
    grep -o '"reason":"[^"]*"' /tmp/kill.replay.jsonl | sort | uniq -c | sed 's/^/INFO recorded: /'
    pass "$kill_name"
    hwsim-medium del-radio "$idx"
    # Without a device nothing is positioned: not from scan levels either (Ftm=auto).
    if state_is '"no-device"' 15 && [ "$(prop /org/rttloc/Locator1 Manager ScanLevelsOnly)" = "b false" ]; then
      echo "INFO busctl after deleting the radio: $(manager)"
      new_radio
      if state_is '"ranging"' 45 && [ "$(prop /org/rttloc/Locator1 Manager ScanLevelsOnly)" = "b false" ]; then
        echo "INFO busctl after the radio came back: $(manager)"
        pass "$back_name"
      else
        fail "$back_name" "never ranging again: $(manager)"; sed 's/^/INFO   rttlocd: /' /tmp/rttlocd.log | tail -20
      fi
    else
      fail "$back_name" "no no-device state: $(manager)"
    fi
  else
    fail "$kill_name" "$(manager)"; sed 's/^/INFO   rttlocd: /' /tmp/rttlocd.log | tail -20
    fail "$back_name" "not reached"
  fi
  stop_daemon
  kill "$medium" 2>/dev/null
  exit 0
fi
rttloc-kprobe locate /etc/site.json 60 /tmp/medium3.log >/tmp/locate2.txt 2>&1 &
probe=$!
wait_for /tmp/medium2.log '^hanging' 30 && kill -9 "$medium"
wait_for /tmp/locate2.txt '^last_error .*measurement timed out' 10
sleep 3
if kill -0 "$probe" 2>/dev/null && grep -q '^last_error .*measurement timed out' /tmp/locate2.txt; then
  pass "$kill_name"
  recovered_name="$back_name"
  hwsim-medium del-radio "$idx"
  wait_for /tmp/locate2.txt '^health no-device' 10 || echo "INFO no no-device state seen"
  new_radio
  if wait_for /tmp/locate2.txt "^device $sta2 .* state (idle|ranging)" 20 &&
     grep -q '^health no-device' /tmp/locate2.txt &&
     wait_for /tmp/medium3.log '^answered' 20; then
    sleep 4
    pass "$recovered_name"
  else
    fail "$recovered_name" "see below"
    grep -vE '^(error|fix) ' /tmp/locate2.txt | sed 's/^/INFO   /' | tail -30
  fi
else
  fail "$kill_name" "see below"
  sed 's/^/INFO   /' /tmp/locate2.txt | grep -v ' fix ' | tail -30
  fail "$back_name" "not reached"
fi
kill "$probe" 2>/dev/null; wait "$probe" 2>/dev/null
kill "$medium" 2>/dev/null
grep -E '^(counters|compared)' /tmp/locate2.txt | sed 's/^/INFO /'
