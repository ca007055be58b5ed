#include "daemon/nmea.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <sstream>
#include <vector>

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

// "ddmm.mmmmm" and its hemisphere back to degrees.
double Degrees(const std::string& field, const std::string& hemisphere) {
  const size_t dot = field.find('.');
  const double value = std::stod(field.substr(0, dot - 2)) + std::stod(field.substr(dot - 2)) / 60;
  return hemisphere == "S" || hemisphere == "W" ? -value : value;
}

std::vector<std::string> Fields(const std::string& sentence) {
  std::vector<std::string> fields;
  std::stringstream stream(sentence.substr(1, sentence.find('*') - 1));
  std::string field;
  while (std::getline(stream, field, ',')) fields.push_back(field);
  if (sentence[sentence.find('*') - 1] == ',') fields.push_back("");
  return fields;
}

TEST(NmeaTest, AnyFixReadsBackAsItWasWritten) {
  std::mt19937_64 rng(20261224);
  std::uniform_real_distribution<double> latitude(-89.999, 89.999), longitude(-179.999, 179.999);
  std::uniform_real_distribution<double> accuracy(0.05, 400.0);
  for (int i = 0; i < 2000; ++i) {
    NmeaFix fix;
    fix.utc_usec = 1798108245'120000 + rng() % 4'000'000'000'000ull;
    fix.latitude_deg = latitude(rng);
    fix.longitude_deg = longitude(rng);
    fix.accuracy_m = accuracy(rng);
    fix.used_aps = static_cast<uint32_t>(rng() % 40);
    if (i % 2 == 0) fix.altitude_m = accuracy(rng) - 100.0;
    std::stringstream epoch(FormatNmeaEpoch(fix));
    std::vector<std::string> sentences;
    for (std::string line; std::getline(epoch, line);) {
      ASSERT_EQ(line.back(), '\r');
      line.pop_back();
      ASSERT_LE(line.size(), 82u) << line;  // NMEA 0183's longest sentence
      const size_t star = line.find('*');
      ASSERT_EQ(line.substr(star + 1), NmeaChecksum(line.substr(1, star - 1))) << line;
      sentences.push_back(line);
    }
    ASSERT_EQ(sentences.size(), 3u);
    const std::vector<std::string> gga = Fields(sentences[0]), rmc = Fields(sentences[2]);
    ASSERT_EQ(gga.size(), 15u) << sentences[0];
    ASSERT_EQ(rmc.size(), 13u) << sentences[2];
    for (const auto& fields : {gga, rmc}) {
      const size_t at = fields == gga ? 2 : 3;
      EXPECT_NEAR(Degrees(fields[at], fields[at + 1]), fix.latitude_deg, 1e-6) << sentences[0];
      EXPECT_NEAR(Degrees(fields[at + 2], fields[at + 3]), fix.longitude_deg, 1e-6);
    }
    EXPECT_EQ(gga[1], rmc[1]);
    EXPECT_EQ(std::stoi(gga[7]), static_cast<int>(fix.used_aps));
    EXPECT_DOUBLE_EQ(std::stod(gga[8]), NmeaHdop(fix.accuracy_m));
    if (fix.altitude_m) {
      EXPECT_NEAR(std::stod(gga[9]), *fix.altitude_m, 0.005);
    } else {
      EXPECT_EQ(gga[9], "");
    }
  }
}

TEST(NmeaTest, ChecksumIsTheXorOfTheBody) {
  EXPECT_EQ(NmeaChecksum(""), "00");
  EXPECT_EQ(NmeaChecksum("A"), "41");
  EXPECT_EQ(NmeaChecksum("AB"), "03");
}

}  // namespace
}  // namespace rttloc::daemon
