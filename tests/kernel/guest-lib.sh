# Shell helpers shared by the guest checks (sourced by /test.sh).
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

bus=unix:path=/run/rttloc-bus
have_daemon() { [ -x /bin/rttlocd ] && [ -x /bin/busctl ] && [ -x /bin/dbus-daemon ]; }
prop() {  # <object> <interface> <property>: busctl's value, e.g. 's "idle"'
  busctl --address="$bus" get-property org.rttloc.Locator1 "$1" "org.rttloc.Locator1.$2" "$3" 2>/dev/null
}
start_daemon() {  # [rttlocd options]: starts dbus-daemon and rttlocd (nl80211 backend, the test site)
  [ -S /run/rttloc-bus ] || dbus-daemon --config-file=/etc/rttloc-bus.conf --fork --nopidfile >/tmp/dbus.log 2>&1
  rttlocd --backend nl80211 --site /etc/site.json --bus "$bus" --log-level debug "$@" >/tmp/rttlocd.log 2>&1 &
  daemon=$!
  n=0
  until prop /org/rttloc/Locator1 Manager State >/dev/null; do
    n=$((n + 1))
    [ "$n" -gt 75 ] && { echo "INFO rttlocd did not come up"; sed 's/^/INFO   rttlocd: /' /tmp/rttlocd.log | tail -20; return 1; }
    sleep 0.2
  done
  return 0
}
stop_daemon() { kill "$daemon" 2>/dev/null; wait "$daemon" 2>/dev/null; }
