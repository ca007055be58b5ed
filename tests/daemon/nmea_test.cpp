#include "daemon/nmea.h"

#include <gtest/gtest.h>

namespace rttloc::daemon {
namespace {

// 2026-12-24 10:30:45.12 UTC. The checksums were worked out apart from this code.
constexpr uint64_t kMorningUsec = 1798108245'120000;

TEST(NmeaTest, AFixIsGgaGstAndRmcWithTheirChecksums) {
  NmeaFix fix;
  fix.utc_usec = kMorningUsec + 9999;  // hundredths are cut, not rounded
  fix.latitude_deg = 42.3601875;
  fix.longitude_deg = -71.0948269;
  fix.altitude_m = 12.34;
  fix.accuracy_m = 2.4;
  fix.used_aps = 7;
  EXPECT_EQ(FormatNmeaEpoch(fix),
            "$GPGGA,103045.12,4221.61125,N,07105.68961,W,1,07,3.0,12.34,M,,M,,*67\r\n"
            "$GPGST,103045.12,,1.59,1.59,0.0,1.59,1.59,*57\r\n"
            "$GPRMC,103045.12,A,4221.61125,N,07105.68961,W,,,241226,,,A*4A\r\n");
}

TEST(NmeaTest, MinutesThatRoundToSixtyCarryIntoTheDegrees) {
  NmeaFix fix;
  fix.latitude_deg = 10.9999999999;
  fix.longitude_deg = 0.0;
  fix.accuracy_m = 500.0;
  const std::string epoch = FormatNmeaEpoch(fix);
  EXPECT_EQ(epoch.substr(0, epoch.find("\r\n")),
            "$GPGGA,000000.00,1100.00000,N,00000.00000,E,1,00,25.0,,M,,M,,*6B");
  EXPECT_NE(epoch.find(",010170,"), std::string::npos) << epoch;  // the epoch's date
}

TEST(NmeaTest, SouthAndWestAndManyAps) {
  NmeaFix fix;
  fix.utc_usec = kMorningUsec;
  fix.latitude_deg = -33.8688;
  fix.longitude_deg = -151.2093;
  fix.accuracy_m = 0.6;
  fix.used_aps = 250;
  const std::string epoch = FormatNmeaEpoch(fix);
  EXPECT_NE(epoch.find(",3352.12800,S,15112.55800,W,1,99,1.5,,M,"), std::string::npos) << epoch;
}

TEST(NmeaTest, HdopNeverClaimsMoreThanTheRadiusInGeoCluesReading) {
  // GeoClue's reading of HDOP: <= 1 -> 0 m, <= 2 -> 1 m, <= 5 -> 3 m, <= 10 -> 50 m,
  // <= 20 -> 100 m, else 300 m.
  auto geoclue_m = [](double hdop) {
    if (hdop <= 1) return 0.0;
    if (hdop <= 2) return 1.0;
    if (hdop <= 5) return 3.0;
    if (hdop <= 10) return 50.0;
    if (hdop <= 20) return 100.0;
    return 300.0;
  };
  for (double accuracy_m : {0.1, 1.0, 1.01, 2.9, 3.0, 3.2, 49.0, 50.0, 51.0, 100.0, 180.0}) {
    EXPECT_GE(geoclue_m(NmeaHdop(accuracy_m)), accuracy_m) << accuracy_m;
    EXPECT_GT(NmeaHdop(accuracy_m), 1.0) << accuracy_m;  // never GeoClue's 0 m
  }
  EXPECT_EQ(geoclue_m(NmeaHdop(2.5)), 3.0);
  EXPECT_EQ(geoclue_m(NmeaHdop(0.8)), 1.0);
}

TEST(NmeaTest, ChecksumIsTheXorOfTheBody) {
  EXPECT_EQ(NmeaChecksum(""), "00");
  EXPECT_EQ(NmeaChecksum("A"), "41");
  EXPECT_EQ(NmeaChecksum("AB"), "03");
}

}  // namespace
}  // namespace rttloc::daemon
