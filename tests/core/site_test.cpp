#include "core/site.h"

#include <gtest/gtest.h>

#include <string>

namespace rttloc::core {
namespace {

const char* kGoodSite = R"({
  "format": "rttloc-site", "version": 1,
  "name": "Box store",
  "georef": {"lat": 42.36, "lon": -71.09, "alt_m": 10.0, "heading_deg": 0.0},
  "floors": [{"level": 1, "z_m": 4.0, "name": "Upper"}, {"level": 0, "z_m": 0.0, "name": "Ground"}],
  "bounds": {"min": [0.0, 0.0], "max": [82.0, 107.0]},
  "obstacles": [{"level": 0, "polygon": [[10, 10], [12, 10], [12, 40], [10, 40]], "kind": "shelf"}],
  "walls": [{"level": 0, "from": [0, 50], "to": [30, 50]}],
  "aps": [{"id": "ap-01", "position": [20.0, 30.0, 6.5], "level": 0,
           "bssids": ["a0:b1:c2:00:00:01", "a0:b1:c2:00:00:11"]}],
  "offsets": [{"oui": "a0:b1:c2", "band": "5g-low", "mode": "one_sided", "offset_m": 2612.0}],
  "known_points": [{"id": "p1", "position": [5, 5], "level": 0}]
})";

TEST(SiteTest, ParsesTheDesignExample) {
  auto site = ParseSite(kGoodSite, "store.site.json");
  ASSERT_TRUE(site.has_value()) << site.error().ToString();
  EXPECT_EQ(site->name, "Box store");
  ASSERT_TRUE(site->georef.has_value());
  EXPECT_DOUBLE_EQ(site->georef->lat_deg, 42.36);
  ASSERT_EQ(site->floors.size(), 2u);
  EXPECT_EQ(site->floors[0].level, 0);  // sorted by level
  EXPECT_DOUBLE_EQ(site->AbsoluteZ(1, 1.5), 5.5);
  EXPECT_EQ(site->bounds_max, Eigen::Vector2d(82.0, 107.0));
  ASSERT_EQ(site->obstacles.size(), 1u);
  EXPECT_EQ(site->obstacles[0].polygon.size(), 4u);
  ASSERT_EQ(site->aps.size(), 1u);
  EXPECT_EQ(site->aps[0].bssids[1].ToString(), "a0:b1:c2:00:00:11");
  ASSERT_EQ(site->offsets.size(), 1u);
  EXPECT_EQ(site->offsets[0].key.band, SubBand::k5gLow);
  EXPECT_EQ(site->offsets[0].key.mode, RangingMode::kOneSided);
  EXPECT_DOUBLE_EQ(site->offsets[0].offset_m, 2612.0);
  ASSERT_EQ(site->known_points.size(), 1u);
}

TEST(SiteTest, SerialisationRoundTrips) {
  auto site = ParseSite(kGoodSite, "a");
  ASSERT_TRUE(site.has_value());
  auto again = ParseSite(SiteToJson(*site), "b");
  ASSERT_TRUE(again.has_value()) << again.error().ToString();
  EXPECT_EQ(SiteToJson(*again), SiteToJson(*site));
  EXPECT_EQ(again->aps[0].position, site->aps[0].position);
  EXPECT_EQ(again->walls[0].to, site->walls[0].to);
}

// Replaces the first occurrence of `from` in the good site and expects an error mentioning every
// fragment in `want`.
void ExpectRejected(const std::string& from, const std::string& to,
                    std::initializer_list<const char*> want) {
  std::string text = kGoodSite;
  const size_t at = text.find(from);
  ASSERT_NE(at, std::string::npos) << from;
  text.replace(at, from.size(), to);
  auto site = ParseSite(text, "bad.site.json");
  ASSERT_FALSE(site.has_value()) << "accepted: " << to;
  const std::string message = site.error().ToString();
  EXPECT_NE(message.find("bad.site.json"), std::string::npos) << message;
  for (const char* fragment : want) {
    EXPECT_NE(message.find(fragment), std::string::npos) << message << " lacks " << fragment;
  }
}

TEST(SiteTest, RejectsBadInputNamingTheKey) {
  ExpectRejected("\"rttloc-site\"", "\"rttloc-replay\"", {"format"});
  ExpectRejected("\"version\": 1", "\"version\": 2", {"version", "unsupported"});
  ExpectRejected("\"name\": \"Box store\",", "", {"name", "missing"});
  ExpectRejected("\"name\": \"Box store\"", "\"name\": 7", {"name", "string"});
  ExpectRejected("\"lat\": 42.36", "\"lat\": 142.36", {"georef.lat"});
  ExpectRejected("\"heading_deg\": 0.0", "\"heading_deg\": 360", {"heading_deg"});
  ExpectRejected("\"floors\": [", "\"floors\": [], \"x\": [", {"floors"});
  ExpectRejected("{\"level\": 1, \"z_m\": 4.0", "{\"level\": 0, \"z_m\": 4.0", {"appears twice"});
  ExpectRejected("\"max\": [82.0, 107.0]", "\"max\": [82.0, -1]", {"bounds", "max"});
  ExpectRejected("\"max\": [82.0, 107.0]", "\"max\": [82.0]", {"bounds.max", "2 numbers"});
  ExpectRejected("[[10, 10], [12, 10], [12, 40], [10, 40]]", "[[10, 10], [12, 10]]",
                 {"obstacles[0].polygon"});
  ExpectRejected("[[10, 10], [12, 10]", "[[10, \"a\"], [12, 10]", {"obstacles[0].polygon[0][1]"});
  ExpectRejected("\"from\": [0, 50], \"to\": [30, 50]", "\"from\": [0, 50], \"to\": [0, 50]",
                 {"walls[0]", "same point"});
  ExpectRejected("{\"level\": 0, \"from\"", "{\"level\": 5, \"from\"",
                 {"walls[0].level", "level 5"});
  ExpectRejected("\"id\": \"ap-01\"", "\"id\": \"\"", {"aps[0].id"});
  ExpectRejected("[20.0, 30.0, 6.5]", "[20.0, 30.0]", {"aps[0].position", "3 numbers"});
  ExpectRejected("\"a0:b1:c2:00:00:11\"", "\"a0:b1:c2:00:00:1\"", {"aps[0].bssids[1]", "MAC"});
  ExpectRejected("\"a0:b1:c2:00:00:11\"", "\"a0:b1:c2:00:00:01\"",
                 {"aps[0].bssids[1]", "already belongs"});
  ExpectRejected("\"oui\": \"a0:b1:c2\"", "\"oui\": \"a0:b1\"", {"offsets[0].oui"});
  ExpectRejected("\"band\": \"5g-low\"", "\"band\": \"5g\"", {"offsets[0].band", "5g"});
  ExpectRejected("\"mode\": \"one_sided\"", "\"mode\": \"both\"", {"offsets[0].mode"});
  ExpectRejected("\"offset_m\": 2612.0", "\"offset_m\": \"far\"", {"offsets[0].offset_m"});
  ExpectRejected("\"kind\": \"shelf\"", "\"kind\": \"shelf\", \"colour\": 1",
                 {"obstacles[0].colour", "unknown key"});
  ExpectRejected("\"name\": \"Box store\"", "\"name\": \"Box store\", \"extra\": true",
                 {"extra", "unknown key"});
  ExpectRejected("\"position\": [5, 5]", "\"position\": [5, 5, 1]", {"known_points[0].position"});
  // A number no double holds is an error value too, not an exception.
  ExpectRejected("\"offset_m\": 2612.0", "\"offset_m\": 1e999", {"invalid JSON", "overflow"});
}

TEST(SiteTest, RejectsMalformedJsonWithLineAndColumn) {
  auto site = ParseSite("{\n  \"format\": \"rttloc-site\",\n  \"version\": 1,,\n}", "x.site.json");
  ASSERT_FALSE(site.has_value());
  EXPECT_NE(site.error().message.find("x.site.json: line 3"), std::string::npos)
      << site.error().message;
  EXPECT_FALSE(ParseSite("", "empty.json").has_value());
  EXPECT_FALSE(ParseSite("[1, 2]", "array.json").has_value());
}

TEST(SiteTest, MissingFileIsNamed) {
  auto site = LoadSite("/nonexistent/dir/s.site.json");
  ASSERT_FALSE(site.has_value());
  EXPECT_NE(site.error().ToString().find("/nonexistent/dir/s.site.json"), std::string::npos);
}

}  // namespace
}  // namespace rttloc::core
