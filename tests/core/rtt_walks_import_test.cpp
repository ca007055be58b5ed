#include "core/import/rtt_walks.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "core/file_io.h"
#include "tests/core/temp_dir.h"

namespace rttloc::core {
namespace {

namespace fs = std::filesystem;
using ::testing::ElementsAre;
using ::testing::HasSubstr;
using ::testing::StartsWith;

// Header of a walk file with the given APs, Canteen style (quoted "[x, y]" ground truth).
std::string WalkHeader(std::initializer_list<int> aps, const std::string& truth_columns) {
  std::string header = "M1 Time Stamp (ms)";
  for (int k : aps) {
    const std::string ap = "AP" + std::to_string(k);
    header += "," + ap + " True Distance (m)," + ap + " RTT Distance (m)," + ap + " RTT std (m)," +
              ap + " RSS (dBm)";
  }
  return header + ",AccX," + truth_columns;
}

class RttWalksImportTest : public ::testing::Test {
 protected:
  void Write(const fs::path& relative, const std::string& text) {
    const fs::path path = root_ / relative;
    fs::create_directories(path.parent_path());
    std::ofstream out(path, std::ios::binary);
    out << text;
  }

  // A minimal valid venue "V" with two APs, into which a test drops one bad walk file.
  fs::path SmallVenue(const std::string& walk_text) {
    Write("V/AP_idx_V.csv", ",x,y\nAP1,0,0\nAP2,4,0\n");
    Write("V/1/113.csv", walk_text);
    return root_ / "V";
  }

  // The quirky venue: a folder name with a space, BOM + CRLF AP table, a placeholder AP3 that is
  // never ranged, AP1 really at (0, 0) and ranged, walks in nested folders with spaces, one with
  // quoted truth and CRLF, one ("..24") keeping the M1 prefix with split truth columns, shuffled
  // columns, LF line ends and a different set of AP columns.
  fs::path QuirkyVenue() {
    Write("Conference Room/AP_idx_Conference Room.csv",
          "\xEF\xBB\xBF,x,y\r\nAP1,0,0\r\nAP2,4,0\r\nAP3,10000,10000\r\nAP4,4,4\r\n");
    Write("Conference Room/c 1/113.csv",
          WalkHeader({1, 2, 3}, "M1 Ground Truth") + "\r\n" +
              "0.0,3,3.5,0.1,-50,5,5.6,0.2,-60,0,0,0,0,0.1,\"[0, 3]\"\r\n" +
              "1500,0,0,0,0,4.242640687,4.9,0.3,-61,0,0,0,0,0.1,\"[1, 3]\"\r\n" +
              "2500,3.605551275,4.0,0,-52,3.605551275,4.1,0.15,-58,0,0,0,0,0.1,\"[2, 3]\"\r\n" +
              "7000,0,0,0,0,0,0,0,0,0,0,0,0,0.1,\"[2, 4]\"\r\n" +
              "9500,5.147815070,5.5,0.1,-53,4.743416490,4.8,0.1,-57,0,0,0,0,0.1,\"[ 2.5 , 4.5 "
              "]\"\r\n");
    Write("Conference Room/c 2/sub dir/224.csv",
          "user,M1 Ground Truth_x,M1 Ground Truth_y,AP4 RSS (dBm),AP4 RTT std (m),"
          "AP4 RTT Distance (m),AP4 True Distance (m),AP1 True Distance (m),AP1 RTT Distance (m),"
          "AP1 RTT std (m),AP1 RSS (dBm),M1 Time Stamp (ms),AP2 True Distance (m),"
          "AP2 RTT Distance (m),AP2 RTT std (m),AP2 RSS (dBm),circle\n"
          "2,4,1,-45,0.05,3.2,3,4.123105626,4.5,0.1,-55,100,1,1.3,0.1,-40,2\n"
          "2,4,1.5,-47,0.06,2.9,2.5,0,0,0,0,100,1.5,1.7,0.1,-41,2\n");
    return root_ / "Conference Room";
  }

  test::TempDir temp_{"rttloc_rtt_walks_"};
  const fs::path root_ = temp_.path();
};

TEST_F(RttWalksImportTest, BuildsTheSiteFromTheApTableAndTheWalks) {
  auto venue = ImportRttWalksVenue(QuirkyVenue());
  ASSERT_TRUE(venue) << venue.error().message;
  EXPECT_EQ(venue->name, "Conference Room");
  EXPECT_EQ(venue->site_file, "Conference_Room.site.json");
  const Site& site = venue->site;
  EXPECT_EQ(site.name, "Conference Room");
  ASSERT_EQ(site.floors.size(), 1u);
  EXPECT_EQ(site.floors[0].level, 0);
  EXPECT_EQ(site.floors[0].z_m, 0.0);
  EXPECT_TRUE(site.obstacles.empty());
  EXPECT_TRUE(site.walls.empty());
  EXPECT_TRUE(site.offsets.empty());
  EXPECT_FALSE(site.georef);
  ASSERT_EQ(site.aps.size(), 3u);
  EXPECT_EQ(site.aps[0].id, "AP1");
  EXPECT_EQ(site.aps[0].position, Eigen::Vector3d(0, 0, 1.2));  // really at (0, 0): kept
  EXPECT_EQ(site.aps[1].id, "AP2");
  EXPECT_EQ(site.aps[1].position, Eigen::Vector3d(4, 0, 1.2));
  EXPECT_EQ(site.aps[2].id, "AP4");
  EXPECT_EQ(site.aps[2].position, Eigen::Vector3d(4, 4, 1.2));
  EXPECT_THAT(site.aps[0].bssids, ElementsAre(*ParseMac("02:72:74:00:00:01")));
  EXPECT_THAT(site.aps[2].bssids, ElementsAre(*ParseMac("02:72:74:00:00:04")));
  for (const SiteAp& ap : site.aps) EXPECT_EQ(ap.level, 0);
  // APs (0,0)-(4,4) and truth (0,1)-(4,4.5), plus 3 m.
  EXPECT_EQ(site.bounds_min, Eigen::Vector2d(-3, -3));
  EXPECT_EQ(site.bounds_max, Eigen::Vector2d(7, 7.5));
  EXPECT_THAT(venue->dropped_aps, ElementsAre("AP3"));
  EXPECT_THAT(venue->warnings,
              ElementsAre("Conference Room: AP3 at (10000, 10000) in AP_idx_Conference Room.csv "
                          "was never ranged in any walk: dropped as a placeholder"));
  EXPECT_EQ(venue->epochs, 7u);
  EXPECT_EQ(venue->ranges, 12u);
}

TEST_F(RttWalksImportTest, FindsNestedWalksInPathOrderAndNamesTheirReplays) {
  auto venue = ImportRttWalksVenue(QuirkyVenue());
  ASSERT_TRUE(venue) << venue.error().message;
  ASSERT_EQ(venue->walks.size(), 2u);
  EXPECT_EQ(venue->walks[0].relative, "c 1/113.csv");
  EXPECT_EQ(venue->walks[0].replay_file, "Conference_Room-113.replay.jsonl");
  EXPECT_EQ(venue->walks[0].epochs, 5u);
  EXPECT_EQ(venue->walks[0].ranges, 7u);
  EXPECT_EQ(venue->walks[1].relative, "c 2/sub dir/224.csv");
  EXPECT_EQ(venue->walks[1].replay_file, "Conference_Room-224.replay.jsonl");
  EXPECT_EQ(venue->walks[1].epochs, 2u);
  EXPECT_EQ(venue->walks[1].ranges, 5u);
  const ReplayHeader& header = venue->walks[1].replay.header;
  EXPECT_EQ(header.site, "Conference_Room.site.json");
  EXPECT_THAT(header.source, HasSubstr("github.com/haiyaoyu/RTT-Indoor-localization-data-set"));
  EXPECT_THAT(header.source, HasSubstr("Conference Room/c 2/sub dir/224.csv"));
  EXPECT_THAT(header.source, HasSubstr("scans synthesised"));
}

TEST_F(RttWalksImportTest, EachEpochBecomesARangeEventAndATruthLine) {
  auto venue = ImportRttWalksVenue(QuirkyVenue());
  ASSERT_TRUE(venue) << venue.error().message;
  const Replay& replay = venue->walks[0].replay;
  ASSERT_EQ(replay.ranges.size(), 5u);
  ASSERT_EQ(replay.truth.size(), 5u);
  const double times_s[] = {0.0, 1.5, 2.5, 7.0, 9.5};
  for (size_t i = 0; i < 5; ++i) {
    EXPECT_EQ(replay.ranges[i].t_s, times_s[i]);
    EXPECT_EQ(replay.truth[i].t_s, times_s[i]);
    EXPECT_EQ(replay.truth[i].level, 0);
  }
  EXPECT_EQ(replay.truth[0].position, Eigen::Vector3d(0, 3, 1.2));
  EXPECT_EQ(replay.truth[4].position, Eigen::Vector3d(2.5, 4.5, 1.2));  // "[ 2.5 , 4.5 ]"

  // Epoch 0: AP1 and AP2 ranged, AP3 all zero (not ranged).
  ASSERT_EQ(replay.ranges[0].results.size(), 2u);
  const RangeResult& ap1 = replay.ranges[0].results[0];
  EXPECT_EQ(ap1.bssid, *ParseMac("02:72:74:00:00:01"));
  EXPECT_EQ(ap1.status, RangeStatus::kSuccess);
  EXPECT_EQ(ap1.mode, RangingMode::kTwoSided);
  EXPECT_EQ(ap1.freq_mhz, 5180);
  EXPECT_EQ(ap1.bw_mhz, 80);
  EXPECT_EQ(ap1.dist_m, 3.5);
  EXPECT_EQ(ap1.dist_sd_m, 0.1);
  EXPECT_EQ(ap1.rssi_dbm, -50.0);
  const RangeResult& ap2 = replay.ranges[0].results[1];
  EXPECT_EQ(ap2.bssid, *ParseMac("02:72:74:00:00:02"));
  EXPECT_EQ(ap2.dist_m, 5.6);
  EXPECT_EQ(ap2.dist_sd_m, 0.2);
  EXPECT_EQ(ap2.rssi_dbm, -60.0);
  // Epoch 1: AP1's four fields are zero, so only AP2.
  ASSERT_EQ(replay.ranges[1].results.size(), 1u);
  EXPECT_EQ(replay.ranges[1].results[0].bssid, *ParseMac("02:72:74:00:00:02"));
  // Epoch 2: a zero std alone does not make AP1 unranged.
  ASSERT_EQ(replay.ranges[2].results.size(), 2u);
  EXPECT_EQ(replay.ranges[2].results[0].dist_sd_m, 0.0);
  // Epoch 3: nothing ranged: an empty range event, truth still there.
  EXPECT_TRUE(replay.ranges[3].results.empty());
  EXPECT_EQ(replay.truth[3].position, Eigen::Vector3d(2, 4, 1.2));
}

TEST_F(RttWalksImportTest, ReadsSplitTruthAndShuffledColumnsByName) {
  auto venue = ImportRttWalksVenue(QuirkyVenue());
  ASSERT_TRUE(venue) << venue.error().message;
  const Replay& replay = venue->walks[1].replay;
  ASSERT_EQ(replay.ranges.size(), 2u);
  EXPECT_EQ(replay.ranges[0].t_s, 0.1);
  EXPECT_EQ(replay.ranges[1].t_s, 0.1);  // equal timestamps are in order
  EXPECT_EQ(replay.truth[0].position, Eigen::Vector3d(4, 1, 1.2));
  EXPECT_EQ(replay.truth[1].position, Eigen::Vector3d(4, 1.5, 1.2));
  // Results come in AP order whatever the column order: AP1, AP2, AP4.
  const auto& results = replay.ranges[0].results;
  ASSERT_EQ(results.size(), 3u);
  EXPECT_EQ(results[0].bssid, RttWalksBssid(1));
  EXPECT_EQ(results[0].dist_m, 4.5);
  EXPECT_EQ(results[0].dist_sd_m, 0.1);
  EXPECT_EQ(results[0].rssi_dbm, -55.0);
  EXPECT_EQ(results[1].bssid, RttWalksBssid(2));
  EXPECT_EQ(results[1].dist_m, 1.3);
  EXPECT_EQ(results[1].rssi_dbm, -40.0);
  EXPECT_EQ(results[2].bssid, RttWalksBssid(4));
  EXPECT_EQ(results[2].dist_m, 3.2);
  EXPECT_EQ(results[2].dist_sd_m, 0.05);
  EXPECT_EQ(results[2].rssi_dbm, -45.0);
  ASSERT_EQ(replay.ranges[1].results.size(), 2u);  // AP1 all zero
  EXPECT_EQ(replay.ranges[1].results[0].bssid, RttWalksBssid(2));
  EXPECT_EQ(replay.ranges[1].results[1].bssid, RttWalksBssid(4));
}

TEST_F(RttWalksImportTest, SynthesisesAScanEveryThreeSecondsFromTheRangesSinceTheLast) {
  auto venue = ImportRttWalksVenue(QuirkyVenue());
  ASSERT_TRUE(venue) << venue.error().message;
  const Replay& replay = venue->walks[0].replay;
  // Epochs at 0, 1.5, 2.5, 7.0 (empty), 9.5: scans at 0, 3, 6, 9 (12 is past the end).
  ASSERT_EQ(replay.scans.size(), 4u);
  EXPECT_EQ(replay.scans[0].t_s, 0.0);
  ASSERT_EQ(replay.scans[0].bss.size(), 2u);
  EXPECT_EQ(replay.scans[0].bss[0].bssid, RttWalksBssid(1));
  EXPECT_EQ(replay.scans[0].bss[0].signal_dbm, -50.0);
  EXPECT_EQ(replay.scans[0].bss[1].bssid, RttWalksBssid(2));
  EXPECT_EQ(replay.scans[0].bss[1].signal_dbm, -60.0);
  for (const ScanBss& bss : replay.scans[0].bss) {
    EXPECT_EQ(bss.freq_mhz, 5180);
    EXPECT_EQ(bss.bw_mhz, 80);
    EXPECT_TRUE(bss.ftm_responder);
    EXPECT_EQ(bss.ssid, "");
  }
  // (0, 3]: epochs 1.5 and 2.5; each AP at its latest RSS.
  EXPECT_EQ(replay.scans[1].t_s, 3.0);
  ASSERT_EQ(replay.scans[1].bss.size(), 2u);
  EXPECT_EQ(replay.scans[1].bss[0].bssid, RttWalksBssid(1));
  EXPECT_EQ(replay.scans[1].bss[0].signal_dbm, -52.0);
  EXPECT_EQ(replay.scans[1].bss[1].bssid, RttWalksBssid(2));
  EXPECT_EQ(replay.scans[1].bss[1].signal_dbm, -58.0);
  // (3, 6] has no epoch and (6, 9] only the empty one: nothing heard.
  EXPECT_EQ(replay.scans[2].t_s, 6.0);
  EXPECT_TRUE(replay.scans[2].bss.empty());
  EXPECT_EQ(replay.scans[3].t_s, 9.0);
  EXPECT_TRUE(replay.scans[3].bss.empty());

  // The other walk starts at 0.1 s and ends there: one scan holding both of its epochs.
  const Replay& other = venue->walks[1].replay;
  ASSERT_EQ(other.scans.size(), 1u);
  EXPECT_EQ(other.scans[0].t_s, 0.1);
  ASSERT_EQ(other.scans[0].bss.size(), 3u);
  EXPECT_EQ(other.scans[0].bss[0].signal_dbm, -55.0);  // AP1, only in the first epoch
  EXPECT_EQ(other.scans[0].bss[1].signal_dbm, -41.0);  // AP2, latest
  EXPECT_EQ(other.scans[0].bss[2].signal_dbm, -47.0);  // AP4, latest
}

TEST_F(RttWalksImportTest, WrittenFilesLoadBackUnchanged) {
  auto venue = ImportRttWalksVenue(QuirkyVenue());
  ASSERT_TRUE(venue) << venue.error().message;
  const fs::path out = root_ / "out";
  fs::create_directories(out);
  auto written = WriteRttWalksVenue(*venue, out);
  ASSERT_TRUE(written) << written.error().message;
  EXPECT_THAT(*written, ElementsAre(out / "Conference_Room.site.json",
                                    out / "Conference_Room-113.replay.jsonl",
                                    out / "Conference_Room-224.replay.jsonl"));
  auto site = LoadSite(out / "Conference_Room.site.json");
  ASSERT_TRUE(site) << site.error().message;
  EXPECT_EQ(SiteToJson(*site), SiteToJson(venue->site));
  auto replay = LoadReplay(out / "Conference_Room-113.replay.jsonl");
  ASSERT_TRUE(replay) << replay.error().message;
  EXPECT_EQ(ReplaySitePath(*replay, out / "Conference_Room-113.replay.jsonl"),
            out / "Conference_Room.site.json");
  EXPECT_EQ(ReplayToText(*replay), ReplayToText(venue->walks[0].replay));
  EXPECT_EQ(replay->scans.size(), 4u);
  EXPECT_EQ(replay->ranges.size(), 5u);
  EXPECT_EQ(replay->truth.size(), 5u);
}

TEST_F(RttWalksImportTest, FallsBackToTheOnlyApIdxFileAndAcceptsATrailingSlash) {
  Write("Office/AP_idx_office_renamed.csv", ",x,y\nAP1,1,2\n");
  Write("Office/113.csv", WalkHeader({1}, "M1 Ground Truth") + "\n0,1,1.2,0.1,-50,0,\"[1, 1]\"\n");
  auto venue = ImportRttWalksVenue(root_.string() + "/Office/");
  ASSERT_TRUE(venue) << venue.error().message;
  EXPECT_EQ(venue->name, "Office");
  ASSERT_EQ(venue->walks.size(), 1u);
  EXPECT_EQ(venue->walks[0].relative, "113.csv");  // a walk directly in the venue folder
  EXPECT_EQ(venue->site.aps.size(), 1u);
  EXPECT_TRUE(venue->warnings.empty());
}

TEST_F(RttWalksImportTest, MatchesColumnNamesIgnoringCaseAndExtraBlanks) {
  Write("V/AP_idx_V.csv", ",X,Y\nap 1,0,0\n");
  Write("V/1/113.csv",
        "m2 time  stamp (MS), AP1 true distance (m),AP1 RTT distance (m),AP1 rtt STD (m),"
        "ap1 rss (dbm),AP1 Azimuth,M2 ground truth\n0,1,1.2,0.1,-50,7,\"[0, 1]\"\n");
  auto venue = ImportRttWalksVenue(root_ / "V");
  ASSERT_TRUE(venue) << venue.error().message;
  ASSERT_EQ(venue->walks.size(), 1u);
  ASSERT_EQ(venue->walks[0].replay.ranges.size(), 1u);
  const auto& results = venue->walks[0].replay.ranges[0].results;
  ASSERT_EQ(results.size(), 1u);
  EXPECT_EQ(results[0].dist_m, 1.2);
  EXPECT_EQ(results[0].dist_sd_m, 0.1);
  EXPECT_EQ(results[0].rssi_dbm, -50.0);
}

TEST_F(RttWalksImportTest, RejectsADuplicateColumn) {
  const fs::path venue_dir = SmallVenue(WalkHeader({1}, "M1 Ground Truth,AP1 RSS (dBm)") +
                                        "\n0,1,1.2,0.1,-50,0,\"[0, 1]\",-50\n");
  auto venue = ImportRttWalksVenue(venue_dir);
  ASSERT_FALSE(venue);
  EXPECT_EQ(venue.error().message, (venue_dir / "1/113.csv").string() +
                                       ":1: column 8 ('AP1 RSS (dBm)'): duplicate of column 5 "
                                       "('AP1 RSS (dBm)')");
}

TEST_F(RttWalksImportTest, WarnsWhenApCoordinatesDisagreeWithTrueDistance) {
  // AP2 is listed at (4, 0) but the True Distance column puts it 1 m further away.
  Write("V/AP_idx_V.csv", ",x,y\nAP1,0,0\nAP2,4,0\n");
  Write("V/1/113.csv", WalkHeader({1, 2}, "M1 Ground Truth") + "\n" +
                           "0,3,3.1,0.1,-50,6,6.1,0.1,-50,0,\"[0, 3]\"\n" +
                           "1,3,3.1,0.1,-50,5.25,6.1,0.1,-50,0,\"[0, 3]\"\n" +
                           "2,3,3.1,0.1,-50,6,6.1,0.1,-50,0,\"[0, 3]\"\n");
  auto venue = ImportRttWalksVenue(root_ / "V");
  ASSERT_TRUE(venue) << venue.error().message;
  EXPECT_THAT(venue->warnings,
              ElementsAre("V: AP2 at (4, 0) in AP_idx_V.csv disagrees with the True Distance "
                          "column: median |distance to ground truth - True Distance| = 1 m over 3 "
                          "ranges (tolerance 0.3 m)"));
  EXPECT_EQ(venue->site.aps.size(), 2u);  // a warning, not a drop
}

TEST_F(RttWalksImportTest, SkipsAWalkWithNoEpochsWithAWarning) {
  Write("V/AP_idx_V.csv", ",x,y\nAP1,0,0\n");
  Write("V/1/113.csv", WalkHeader({1}, "M1 Ground Truth") + "\n0,1,1.2,0.1,-50,0,\"[0, 1]\"\n");
  Write("V/2/213.csv", WalkHeader({1}, "M1 Ground Truth") + "\n");
  auto venue = ImportRttWalksVenue(root_ / "V");
  ASSERT_TRUE(venue) << venue.error().message;
  ASSERT_EQ(venue->walks.size(), 1u);
  EXPECT_THAT(venue->warnings, ElementsAre("V: 2/213.csv has no epochs; skipped"));
}

// Bad input: each error names the file and the line (and column where one applies).

TEST_F(RttWalksImportTest, RejectsAVenueWithoutAnApTable) {
  Write("V/1/113.csv", WalkHeader({1}, "M1 Ground Truth") + "\n0,1,1.2,0.1,-50,0,\"[0, 1]\"\n");
  auto venue = ImportRttWalksVenue(root_ / "V");
  ASSERT_FALSE(venue);
  EXPECT_EQ(venue.error().code, ErrorCode::kNotFound);
  EXPECT_EQ(venue.error().message,
            (root_ / "V").string() + ": no AP table (want AP_idx_V.csv or one AP_idx*.csv)");
}

TEST_F(RttWalksImportTest, RejectsAMissingVenueFolder) {
  auto venue = ImportRttWalksVenue(root_ / "nowhere");
  ASSERT_FALSE(venue);
  EXPECT_EQ(venue.error().message, (root_ / "nowhere").string() + ": not a directory");
}

TEST_F(RttWalksImportTest, RejectsAWalkWithoutATimeColumn) {
  const fs::path venue_dir = SmallVenue(
      "AP1 True Distance (m),AP1 RTT Distance (m),AP1 RTT std (m),AP1 RSS (dBm),M1 Ground Truth\n"
      "1,1.2,0.1,-50,\"[0, 1]\"\n");
  auto venue = ImportRttWalksVenue(venue_dir);
  ASSERT_FALSE(venue);
  EXPECT_EQ(venue.error().message, (venue_dir / "1/113.csv").string() +
                                       ":1: no time column (want 'M<n> Time Stamp (ms)')");
}

TEST_F(RttWalksImportTest, RejectsAWalkWithoutGroundTruth) {
  const fs::path venue_dir =
      SmallVenue(WalkHeader({1}, "M1 Ground Truth_x") + "\n0,1,1.2,0.1,-50,0,1\n");
  auto venue = ImportRttWalksVenue(venue_dir);
  ASSERT_FALSE(venue);
  EXPECT_EQ(venue.error().message, (venue_dir / "1/113.csv").string() +
                                       ":1: has 'M<n> Ground Truth_x' but no matching '_y' column");
}

TEST_F(RttWalksImportTest, RejectsAnApWithoutAllFourColumns) {
  const fs::path venue_dir = SmallVenue(
      "M1 Time Stamp (ms),AP1 True Distance (m),AP1 RTT Distance (m),AP1 RTT std (m),"
      "M1 Ground Truth\n0,1,1.2,0.1,\"[0, 1]\"\n");
  auto venue = ImportRttWalksVenue(venue_dir);
  ASSERT_FALSE(venue);
  EXPECT_EQ(venue.error().message,
            (venue_dir / "1/113.csv").string() + ":1: AP1 has no 'AP1 RSS (dBm)' column");
}

TEST_F(RttWalksImportTest, RejectsANonNumericFieldNamingLineAndColumn) {
  const fs::path venue_dir =
      SmallVenue(WalkHeader({1}, "M1 Ground Truth") +
                 "\n0,1,1.2,0.1,-50,0,\"[0, 1]\"\n1,1,abc,0.1,-50,0,\"[0, 1]\"\n");
  auto venue = ImportRttWalksVenue(venue_dir);
  ASSERT_FALSE(venue);
  EXPECT_EQ(venue.error().code, ErrorCode::kParse);
  EXPECT_EQ(venue.error().message,
            (venue_dir / "1/113.csv").string() +
                ":3: column 3 ('AP1 RTT Distance (m)'): 'abc' is not a number");
}

TEST_F(RttWalksImportTest, RejectsAMalformedGroundTruthPoint) {
  const fs::path venue_dir =
      SmallVenue(WalkHeader({1}, "M1 Ground Truth") + "\n0,1,1.2,0.1,-50,0,\"[0; 1]\"\n");
  auto venue = ImportRttWalksVenue(venue_dir);
  ASSERT_FALSE(venue);
  EXPECT_EQ(venue.error().message,
            (venue_dir / "1/113.csv").string() +
                ":2: column 7 ('M1 Ground Truth'): '[0; 1]' is not an [x, y] point");
}

TEST_F(RttWalksImportTest, RejectsARowWithTheWrongNumberOfFields) {
  const fs::path venue_dir =
      SmallVenue(WalkHeader({1}, "M1 Ground Truth") +
                 "\n0,1,1.2,0.1,-50,0,\"[0, 1]\"\n1,1,1.2,0.1,-50,\"[0, 1]\"\n");
  auto venue = ImportRttWalksVenue(venue_dir);
  ASSERT_FALSE(venue);
  EXPECT_EQ(venue.error().message,
            (venue_dir / "1/113.csv").string() + ":3: 6 fields, want 7 as in the header");
}

TEST_F(RttWalksImportTest, RejectsAnApMissingFromTheApTable) {
  const fs::path venue_dir = SmallVenue(WalkHeader({1, 9}, "M1 Ground Truth") +
                                        "\n0,1,1.2,0.1,-50,1,1.2,0.1,-50,0,\"[0, 1]\"\n");
  auto venue = ImportRttWalksVenue(venue_dir);
  ASSERT_FALSE(venue);
  EXPECT_EQ(venue.error().message, (venue_dir / "1/113.csv").string() +
                                       ":1: column 6 ('AP9 True Distance (m)'): AP9 is not in the "
                                       "AP table " +
                                       (venue_dir / "AP_idx_V.csv").string());
}

TEST_F(RttWalksImportTest, RejectsAnUnterminatedQuote) {
  const fs::path venue_dir =
      SmallVenue(WalkHeader({1}, "M1 Ground Truth") +
                 "\n0,1,1.2,0.1,-50,0,\"[0, 1]\"\n1,1,1.2,0.1,-50,0,\"[0, 1]\n");
  auto venue = ImportRttWalksVenue(venue_dir);
  ASSERT_FALSE(venue);
  EXPECT_THAT(venue.error().message,
              StartsWith((venue_dir / "1/113.csv").string() + ":3: column 7: unterminated quote"));
}

TEST_F(RttWalksImportTest, RejectsTimeGoingBackRatherThanSorting) {
  const fs::path venue_dir =
      SmallVenue(WalkHeader({1}, "M1 Ground Truth") + "\n" + "0,1,1.2,0.1,-50,0,\"[0, 1]\"\n" +
                 "500,1,1.2,0.1,-50,0,\"[0, 1]\"\n" + "250,1,1.2,0.1,-50,0,\"[0, 1]\"\n");
  auto venue = ImportRttWalksVenue(venue_dir);
  ASSERT_FALSE(venue);
  EXPECT_EQ(venue.error().message,
            (venue_dir / "1/113.csv").string() +
                ":4: column 1 ('M1 Time Stamp (ms)'): time goes back (250 ms after 500 ms at line "
                "3); a walk file must be in time order");
}

TEST_F(RttWalksImportTest, RejectsANegativeStandardDeviation) {
  const fs::path venue_dir =
      SmallVenue(WalkHeader({1}, "M1 Ground Truth") + "\n0,1,1.2,-0.1,-50,0,\"[0, 1]\"\n");
  auto venue = ImportRttWalksVenue(venue_dir);
  ASSERT_FALSE(venue);
  EXPECT_EQ(venue.error().message, (venue_dir / "1/113.csv").string() +
                                       ":2: column 4 ('AP1 RTT std (m)'): a standard deviation "
                                       "must not be negative");
}

TEST_F(RttWalksImportTest, RejectsABadApTableRow) {
  Write("V/AP_idx_V.csv", ",x,y\nAP1,0,0\nAP2,four,0\n");
  Write("V/1/113.csv", WalkHeader({1}, "M1 Ground Truth") + "\n0,1,1.2,0.1,-50,0,\"[0, 1]\"\n");
  auto venue = ImportRttWalksVenue(root_ / "V");
  ASSERT_FALSE(venue);
  EXPECT_EQ(venue.error().message,
            (root_ / "V/AP_idx_V.csv").string() + ":3: column 2 ('x'): 'four' is not a number");

  Write("V/AP_idx_V.csv", ",x,y\nAP1,0,0\nAP1,1,0\n");
  venue = ImportRttWalksVenue(root_ / "V");
  ASSERT_FALSE(venue);
  EXPECT_EQ(venue.error().message, (root_ / "V/AP_idx_V.csv").string() +
                                       ":3: column 1 (''): AP1 appears twice (first at line 2)");

  Write("V/AP_idx_V.csv", ",x,y\nRouter,0,0\n");
  venue = ImportRttWalksVenue(root_ / "V");
  ASSERT_FALSE(venue);
  EXPECT_THAT(venue.error().message, StartsWith((root_ / "V/AP_idx_V.csv").string() +
                                                ":2: column 1 (''): 'Router' is not an AP name"));
}

TEST_F(RttWalksImportTest, RejectsAVenueWhoseApsWereNeverRanged) {
  const fs::path venue_dir =
      SmallVenue(WalkHeader({1}, "M1 Ground Truth") + "\n0,0,0,0,0,0,\"[0, 1]\"\n");
  auto venue = ImportRttWalksVenue(venue_dir);
  ASSERT_FALSE(venue);
  EXPECT_EQ(venue.error().message,
            venue_dir.string() + ": no AP of AP_idx_V.csv was ranged in any walk");
}

TEST_F(RttWalksImportTest, RejectsTwoWalksThatWouldShareAReplayName) {
  Write("V/AP_idx_V.csv", ",x,y\nAP1,0,0\n");
  const std::string walk = WalkHeader({1}, "M1 Ground Truth") + "\n0,1,1.2,0.1,-50,0,\"[0, 1]\"\n";
  Write("V/a/113.csv", walk);
  Write("V/b/113.csv", walk);
  auto venue = ImportRttWalksVenue(root_ / "V");
  ASSERT_FALSE(venue);
  EXPECT_EQ(
      venue.error().message,
      (root_ / "V").string() + ": a/113.csv and b/113.csv would both become V-113.replay.jsonl");
}

// The real Laboratory venue of data/rtt-walks (SOURCE.md gives the counts).
TEST(RttWalksLaboratoryTest, ImportsTheRealVenueAndItsReplaysParseBack) {
  const fs::path venue_dir = fs::path(RTTLOC_DATA_DIR) / "rtt-walks" / "Laboratory";
  auto venue = ImportRttWalksVenue(venue_dir);
  ASSERT_TRUE(venue) << venue.error().message;
  EXPECT_EQ(venue->name, "Laboratory");
  EXPECT_EQ(venue->walks.size(), 10u);
  EXPECT_EQ(venue->epochs, 10380u);
  EXPECT_EQ(venue->ranges, 58313u);
  std::vector<std::string> ids;
  for (const SiteAp& ap : venue->site.aps) ids.push_back(ap.id);
  EXPECT_THAT(ids, ElementsAre("AP1", "AP2", "AP5", "AP6", "AP7", "AP8"));
  EXPECT_THAT(venue->dropped_aps, ElementsAre("AP3", "AP4"));
  // Only the two placeholder warnings: the AP table agrees with the True Distance column.
  EXPECT_EQ(venue->warnings.size(), 2u);
  EXPECT_EQ(venue->site.aps[2].position, Eigen::Vector3d(18.135, 20.607, 1.2));

  // Laboratory/3/324.csv, line 2: AP1/3/4 all zero; AP2 23.70172671, 0.15, -57; truth
  // (22.161, 20.159).
  const RttWalk* walk = nullptr;
  for (const RttWalk& w : venue->walks) {
    if (w.relative == "3/324.csv") walk = &w;
  }
  ASSERT_NE(walk, nullptr);
  const RangeEvent& first = walk->replay.ranges.front();
  EXPECT_EQ(first.t_s, 0.0);
  ASSERT_EQ(first.results.size(), 5u);
  EXPECT_EQ(first.results[0].bssid, RttWalksBssid(2));
  EXPECT_DOUBLE_EQ(first.results[0].dist_m, 23.70172671);
  EXPECT_DOUBLE_EQ(*first.results[0].dist_sd_m, 0.15);
  EXPECT_DOUBLE_EQ(*first.results[0].rssi_dbm, -57.0);
  EXPECT_EQ(first.results[4].bssid, RttWalksBssid(8));
  EXPECT_DOUBLE_EQ(first.results[4].dist_m, 18.69631539);
  EXPECT_EQ(walk->replay.truth.front().position, Eigen::Vector3d(22.161, 20.159, 1.2));
  EXPECT_DOUBLE_EQ(walk->replay.ranges[1].t_s, 0.555849651);

  // The site and every replay parse back (WrittenFilesLoadBackUnchanged covers the files).
  auto site = ParseSite(SiteToJson(venue->site), "Laboratory.site.json");
  ASSERT_TRUE(site) << site.error().message;
  EXPECT_EQ(site->aps.size(), 6u);
  size_t epochs = 0, ranges = 0;
  for (const RttWalk& w : venue->walks) {
    auto replay = ParseReplay(ReplayToText(w.replay), w.replay_file);
    ASSERT_TRUE(replay) << replay.error().message;
    EXPECT_EQ(replay->header.site, "Laboratory.site.json");
    EXPECT_EQ(replay->ranges.size(), w.epochs);
    EXPECT_EQ(replay->truth.size(), w.epochs);
    EXPECT_GE(replay->scans.size(), 1u);
    epochs += replay->ranges.size();
    for (const RangeEvent& event : replay->ranges) ranges += event.results.size();
  }
  EXPECT_EQ(epochs, 10380u);
  EXPECT_EQ(ranges, 58313u);
}

}  // namespace
}  // namespace rttloc::core
