#!/bin/sh
# Checks on bookworm's 6.1, whose mac80211_hwsim has no peer measurement: the scan path and its IEs,
# the split wiphy dump, the documented `unsupported` state (Ftm=yes), positions from scan levels
# alone (Ftm=auto, the default), the kernel's -EOPNOTSUPP, and an interface name that is not UTF-8.
echo "CHECKS 6"
. /etc/guest-lib.sh

insmod /lib/modules/mac80211_hwsim.ko radios=2
sleep 1
hostapd -B /etc/hostapd-0.conf >/tmp/hostapd.log 2>&1 || { echo "INFO hostapd failed"; cat /tmp/hostapd.log; }
ip link set wlan1 up
sleep 3

rttloc-kprobe --iface wlan1 scan >/tmp/scan.txt 2>&1
check "6.1 scan finds the AP (BSSID, frequency, SSID, FTM bit)" /tmp/scan.txt \
  '^bss 02:00:00:00:00:00 freq 2412 signal -30.0 bw 20 ftm 1 ssid rttloc-ap0$'
check "6.1 capabilities read from the split wiphy dump (no FTM initiator)" /tmp/scan.txt \
  '^device wlan1 ifindex [0-9]+ address 02:00:00:00:01:00 wiphy 1 ftm_initiator no max_peers 0 bandwidths - state unsupported$'

rttloc-kprobe --iface wlan1 locate /etc/site.json 4 >/tmp/locate.txt 2>&1
# The pipeline, told by Capabilities() that no mode can be ranged, asks for nothing; the radio
# reports the state with its reason and keeps scanning (RSSI stays available). Through rttlocd with
# [Ranging] Ftm=yes: Manager.State and the Device object, read with busctl.
name="6.1 ranging reports the documented unsupported state"
ok=1
if grep -q '^health unsupported: wlan1 (phy1): the driver offers no FTM initiator (no peer-measurement' /tmp/locate.txt &&
   grep -qE '^counters scans [1-9][0-9]* measurements 0 ' /tmp/locate.txt &&
   ! grep -q '^fix ' /tmp/locate.txt; then :; else
  ok=0; sed 's/^/INFO   /' /tmp/locate.txt | head -40
fi
printf '[Ranging]\nFtm=yes\n' >/tmp/ftm-yes.conf
if have_daemon; then
  if start_daemon --config /tmp/ftm-yes.conf; then
    sleep 4
    dev=/org/rttloc/Locator1/Device/$(cat /sys/class/net/wlan1/ifindex)
    state=$(prop /org/rttloc/Locator1 Manager State)
    ftm=$(prop "$dev" Device FtmInitiator)
    dstate=$(prop "$dev" Device State)
    echo "INFO busctl: Manager.State $state; $dev FtmInitiator $ftm, State $dstate"
    [ "$state" = 's "unsupported"' ] && [ "$ftm" = "b false" ] && [ "$dstate" = 's "unsupported"' ] || ok=0
    kill -0 "$daemon" 2>/dev/null || { ok=0; echo "INFO rttlocd exited"; }
    stop_daemon
  else
    ok=0
  fi
  name="$name (rttlocd over D-Bus too)"
fi
if [ "$ok" -eq 1 ]; then pass "$name"; else fail "$name" "see above"; sed 's/^/INFO   rttlocd: /' /tmp/rttlocd.log 2>/dev/null | tail -15; fi

rttloc-kprobe --iface wlan1 raw 02:00:00:00:00:00 2412 20 >/tmp/raw.txt 2>&1
check "6.1 PEER_MEASUREMENT_START is refused with EOPNOTSUPP" /tmp/raw.txt \
  'reason: PEER_MEASUREMENT_START: Operation not supported \(-95\)'

# [Ranging] Ftm=auto (the default): a NIC without an FTM initiator positions from scan levels
# alone, so every machine gets a coarse position. One AP here: a fix, not an accurate one. The
# band's level at 1 m is learned from 5 levels (InitLevels) instead of 100, to be quick.
name="6.1 with Ftm=auto a NIC without an FTM initiator positions from scan levels"
ok=1
if have_daemon; then
  printf '[Rssi]\nInitLevels=5\n[Scan]\nIntervalSec=1\n' >/tmp/auto.conf
  if start_daemon --config /tmp/auto.conf; then
    n=0
    until prop /org/rttloc/Locator1 Manager State | grep -q '"ranging"'; do
      n=$((n + 1)); [ "$n" -gt 150 ] && break; sleep 0.2
    done
    state=$(prop /org/rttloc/Locator1 Manager State)
    levels_only=$(prop /org/rttloc/Locator1 Manager ScanLevelsOnly)
    busctl --address="$bus" call org.rttloc.Locator1 /org/rttloc/Locator1 \
      org.rttloc.Locator1.Manager GetPosition >/tmp/rssi-position.txt 2>&1
    echo "INFO busctl: Manager.State $state, ScanLevelsOnly $levels_only; GetPosition $(cat /tmp/rssi-position.txt)"
    [ "$state" = 's "ranging"' ] && [ "$levels_only" = "b true" ] || ok=0
    grep -q '"UsedAps" u 1' /tmp/rssi-position.txt || ok=0
    grep -q 'the driver offers no FTM initiator .*: positioning from scan levels alone' \
      /tmp/rttlocd.log || { ok=0; echo "INFO no log line of positioning from scan levels"; }
    stop_daemon
  else
    ok=0
  fi
  name="$name (rttlocd over D-Bus: State ranging, GetPosition)"
else
  echo "INFO rttlocd was not built"
  ok=0
fi
if [ "$ok" -eq 1 ]; then pass "$name"; else fail "$name" "see above"; sed 's/^/INFO   rttlocd: /' /tmp/rttlocd.log 2>/dev/null | tail -15; fi

# Linux names may hold any byte but '/', ':' and white space; D-Bus refuses broken UTF-8. The name
# is shown escaped (the probe's device line, the Device object and Manager.StateReason) and still
# works as the bytes it is (--iface, the ethtool ioctl).
odd=$(printf 'wl\351n1')
ip link set wlan1 down && ip link set wlan1 name "$odd" && ip link set "$odd" up
sleep 1
name="6.1 an interface whose name is not UTF-8 is shown escaped"
ok=1
rttloc-kprobe --iface "$odd" device >/tmp/odd.txt 2>&1
grep -qE '^device wl\\xe9n1 ifindex [0-9]+ ' /tmp/odd.txt || { ok=0; sed 's/^/INFO   /' /tmp/odd.txt; }
if have_daemon; then
  if start_daemon --config /tmp/ftm-yes.conf; then  # its StateReason names the interface
    sleep 2
    dname=$(prop "/org/rttloc/Locator1/Device/$(cat "/sys/class/net/$odd/ifindex")" Device Name)
    reason=$(prop /org/rttloc/Locator1 Manager StateReason)
    echo "INFO busctl: Device.Name $dname; Manager.StateReason $reason"
    echo "$dname" | grep -qE '^s "wl\\+xe9n1"$' || ok=0
    echo "$reason" | grep -qE 'wl\\+xe9n1 \(phy1\): the driver offers no FTM initiator' || ok=0
    grep -q 'ETHTOOL_GDRVINFO' /tmp/rttlocd.log && { ok=0; grep 'ETHTOOL' /tmp/rttlocd.log | sed 's/^/INFO   /'; }
    stop_daemon
  else
    ok=0
  fi
  name="$name (rttlocd over D-Bus too)"
fi
if [ "$ok" -eq 1 ]; then pass "$name"; else fail "$name" "see above"; sed 's/^/INFO   rttlocd: /' /tmp/rttlocd.log 2>/dev/null | tail -15; fi
