#!/bin/sh
# Checks on bookworm-backports' 6.12, whose mac80211_hwsim can have PMSR radios answered by a
# userspace medium: capabilities, scans through the medium, the kernel's extack text, ranging to a
# position against the scenario's truth, a medium killed mid-measurement, and a radio that goes
# away and comes back.
echo "CHECKS 7"
pass() { echo "RESULT PASS $1"; }
fail() { echo "RESULT FAIL $1: $2"; }
check() {  # <name> <file> <pattern>
  if grep -qE "$3" "$2"; then pass "$1"; else fail "$1" "no line matching '$3'"; sed 's/^/INFO   /' "$2" | tail -40; fi
}
wait_for() {  # <file> <pattern> <seconds>
  n=0
  while ! grep -qE "$2" "$1" 2>/dev/null; do
    n=$((n + 1))
    [ "$n" -gt $(($3 * 5)) ] && return 1
    sleep 0.2
  done
  return 0
}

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

rttloc-kprobe locate /etc/site.json 25 /tmp/medium1.log >/tmp/locate.txt 2>&1
grep -E '^(compared|counters)' /tmp/locate.txt | sed 's/^/INFO /'
tail -3 /tmp/medium1.log | sed 's/^/INFO medium: /'
if awk '/^compared/ { ok = ($2 >= 10 && $4 >= 0 && $4 < 2.0) } END { exit ok ? 0 : 1 }' /tmp/locate.txt; then
  pass "6.12 ranging through the kernel gives a position within 2 m of the truth"
else
  fail "6.12 ranging through the kernel gives a position within 2 m of the truth" "see below"
  grep -vE '^(error|fix) ' /tmp/locate.txt | sed 's/^/INFO   /' | tail -40
  grep -E '^(error|fix) ' /tmp/locate.txt | tail -10 | sed 's/^/INFO   /'
fi
kill "$medium"; wait "$medium" 2>/dev/null

# A medium that stops answering, then is killed with a measurement pending; then the radio is
# deleted and created again (hwsim's abort bug leaves it busy otherwise) and a new medium serves it.
hwsim-medium medium /etc/scenario.txt 0,1,2,3,$idx --hang-after 6 >/tmp/medium2.log 2>&1 &
medium=$!
wait_for /tmp/medium2.log '^registered' 10
rttloc-kprobe locate /etc/site.json 60 /tmp/medium3.log >/tmp/locate2.txt 2>&1 &
probe=$!
wait_for /tmp/medium2.log '^hanging' 30 && kill -9 "$medium"
wait_for /tmp/locate2.txt '^last_error .*measurement timed out' 10
sleep 3
if kill -0 "$probe" 2>/dev/null && grep -q '^last_error .*measurement timed out' /tmp/locate2.txt; then
  pass "6.12 killing the medium mid-measurement is reported and the backend keeps working"
  recovered_name="6.12 a radio that goes away and comes back is no-device, then used again"
  hwsim-medium del-radio "$idx"
  wait_for /tmp/locate2.txt '^health no-device' 10 || echo "INFO no no-device state seen"
  idx2=$(hwsim-medium new-radio)
  sleep 1
  sta2=$(for d in /sys/class/net/wlan*; do n=${d##*/}; [ -e "$d/phy80211/name" ] && \
         [ "$(cat $d/phy80211/name)" = "phy$idx2" ] && echo "$n"; done | head -1)
  echo "INFO new PMSR radio $idx2 interface ${sta2:-none}"
  ip link set "$sta2" up
  hwsim-medium medium /etc/scenario.txt 0,1,2,3,$idx2 >/tmp/medium3.log 2>&1 &
  medium=$!
  if wait_for /tmp/locate2.txt "^device $sta2 .* state (idle|ranging)" 20 &&
     grep -q '^health no-device' /tmp/locate2.txt &&
     wait_for /tmp/medium3.log '^answered' 20; then
    sleep 4
    after=$(awk -v n="$(grep -c '' /tmp/medium3.log)" '/^fix /' /tmp/locate2.txt | wc -l)
    pass "$recovered_name"
  else
    fail "$recovered_name" "see below"
    grep -vE '^(error|fix) ' /tmp/locate2.txt | sed 's/^/INFO   /' | tail -30
  fi
else
  fail "6.12 killing the medium mid-measurement is reported and the backend keeps working" "see below"
  sed 's/^/INFO   /' /tmp/locate2.txt | grep -v ' fix ' | tail -30
  fail "6.12 a radio that goes away and comes back is no-device, then used again" "not reached"
fi
kill "$probe" 2>/dev/null; wait "$probe" 2>/dev/null
kill "$medium" 2>/dev/null
grep -E '^(counters|compared)' /tmp/locate2.txt | sed 's/^/INFO /'
