<!DOCTYPE node PUBLIC "-//freedesktop//DTD D-BUS Object Introspection 1.0//EN"
 "http://www.freedesktop.org/standards/dbus/1.0/introspect.dtd">
<!--
  The D-Bus API of rttlocd (DESIGN.md sec. 6), bus name org.rttloc.Locator1. This file is the
  source of truth: docs/dbus-api.md documents every member listed here (a test checks that), and a
  test introspects the running daemon and compares it with this file. Object paths:
    /org/rttloc/Locator1                       Manager (and org.freedesktop.DBus.ObjectManager)
    /org/rttloc/Locator1/Position              Position
    /org/rttloc/Locator1/Device/<ifindex>      Device, one per Wi-Fi interface (nl80211 backend)
    /org/rttloc/Locator1/AccessPoint/<hex12>   AccessPoint, one per site BSSID seen recently
  Properties without an EmitsChangedSignal annotation emit PropertiesChanged.
-->
<node>
  <interface name="org.rttloc.Locator1.Manager">
    <property name="Version" type="s" access="read">
      <annotation name="org.freedesktop.DBus.Property.EmitsChangedSignal" value="const"/>
    </property>
    <property name="State" type="s" access="read"/>
    <property name="StateReason" type="s" access="read"/>
    <property name="Backend" type="s" access="read"/>
    <property name="SiteName" type="s" access="read"/>
    <property name="Georeferenced" type="b" access="read"/>
    <property name="DeviceIdentity" type="s" access="read"/>
    <property name="ScanLevelsOnly" type="b" access="read"/>
    <property name="NmeaSocket" type="s" access="read"/>
    <property name="NmeaClients" type="u" access="read"/>
    <method name="GetPosition">
      <arg name="fix" type="a{sv}" direction="out"/>
    </method>
    <method name="GetPosterior">
      <arg name="max_cells" type="u" direction="in"/>
      <arg name="grid" type="a{sv}" direction="out"/>
    </method>
    <method name="GetSite">
      <arg name="site_json" type="s" direction="out"/>
    </method>
    <method name="GetOffsets">
      <arg name="offsets" type="a(sssddtusb)" direction="out"/>
    </method>
    <method name="GetRssiLevels">
      <arg name="levels" type="a(ssddt)" direction="out"/>
    </method>
    <method name="Reload">
    </method>
    <method name="ForgetOffsets">
      <arg name="forgotten" type="u" direction="out"/>
    </method>
  </interface>
  <interface name="org.rttloc.Locator1.Position">
    <property name="Fix" type="(tdddiddddu)" access="read"/>
    <property name="X" type="d" access="read"/>
    <property name="Y" type="d" access="read"/>
    <property name="Z" type="d" access="read"/>
    <property name="Level" type="i" access="read"/>
    <property name="Accuracy" type="d" access="read"/>
    <property name="Latitude" type="d" access="read"/>
    <property name="Longitude" type="d" access="read"/>
    <property name="Altitude" type="d" access="read"/>
    <property name="TimestampUSec" type="t" access="read"/>
    <signal name="Updated">
      <arg name="fix" type="a{sv}"/>
    </signal>
  </interface>
  <interface name="org.rttloc.Locator1.Device">
    <property name="Name" type="s" access="read"/>
    <property name="Address" type="s" access="read"/>
    <property name="Wiphy" type="u" access="read"/>
    <property name="FtmInitiator" type="b" access="read"/>
    <property name="MaxPeers" type="u" access="read"/>
    <property name="Bandwidths" type="as" access="read"/>
    <property name="RangingModes" type="as" access="read"/>
    <property name="State" type="s" access="read"/>
  </interface>
  <interface name="org.rttloc.Locator1.AccessPoint">
    <property name="Address" type="s" access="read">
      <annotation name="org.freedesktop.DBus.Property.EmitsChangedSignal" value="const"/>
    </property>
    <property name="Id" type="s" access="read">
      <annotation name="org.freedesktop.DBus.Property.EmitsChangedSignal" value="const"/>
    </property>
    <property name="FrequencyMHz" type="u" access="read"/>
    <property name="Position" type="(ddd)" access="read"/>
    <property name="Level" type="i" access="read"/>
    <property name="Band" type="s" access="read"/>
    <property name="OffsetMeters" type="d" access="read"/>
    <property name="OffsetSource" type="s" access="read"/>
    <property name="LastSeenUSec" type="t" access="read"/>
    <property name="LastRangeMeters" type="d" access="read"/>
    <property name="State" type="s" access="read"/>
  </interface>
</node>
