#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <string>

#include "core/file_io.h"
#include "core/import/csv.h"
#include "core/import/uji_rtt_eval.h"
#include "tests/core/temp_dir.h"

namespace rttloc::core {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

const fs::path kData = fs::path(RTTLOC_DATA_DIR) / "uji-rtt-eval";

const SiteAp& ApById(const Site& site, const std::string& id) {
  for (const SiteAp& ap : site.aps) {
    if (ap.id == id) return ap;
  }
  ADD_FAILURE() << "no AP " << id;
  return site.aps.front();
}

TEST(UjiImportTest, TheLabLayoutReproducesTheTwelveTrueDistances) {
  auto data = ImportUjiRttEval(kData);
  ASSERT_TRUE(data) << data.error().ToString();
  EXPECT_LT(data->lab_layout_rms_m, 1e-6);
  const Site& lab = data->lab.site;
  ASSERT_EQ(lab.aps.size(), 4u);
  ASSERT_EQ(lab.known_points.size(), 3u);
  // The gauge: AP1 at the origin, AP2 on +x, P1 above the x axis.
  EXPECT_EQ(ApById(lab, "AP1").position.head<2>(), Eigen::Vector2d::Zero());
  EXPECT_GT(ApById(lab, "AP2").position.x(), 0.0);
  EXPECT_EQ(ApById(lab, "AP2").position.y(), 0.0);
  EXPECT_GT(lab.known_points[0].position.y(), 0.0);

  // Every distance of the table, read here on its own, between the site's point and AP.
  auto text = ReadFileText(kData / "04_rtt-multiple-emitters.csv");
  ASSERT_TRUE(text);
  auto table = ParseCsv(*text, "table");
  ASSERT_TRUE(table) << table.error().ToString();
  ASSERT_EQ(table->rows.size(), 12u);
  for (const CsvRow& row : table->rows) {
    const std::string& point_id = row.fields[0];
    const KnownPoint* point = nullptr;
    for (const KnownPoint& p : lab.known_points) {
      if (p.id == point_id) point = &p;
    }
    ASSERT_NE(point, nullptr) << point_id;
    const double true_m = *ParseCsvNumber(row.fields[3]) / 1000.0;
    const double layout_m =
        (point->position - ApById(lab, row.fields[1]).position.head<2>()).norm();
    EXPECT_NEAR(layout_m, true_m, 1e-6) << point_id << " " << row.fields[1];
  }
}

// Layouts drawn at random come back from their 12 distances alone, whole and in the gauge.
TEST(UjiImportTest, SolvesAnyLayoutUpToTheGauge) {
  uint64_t state = 12345;
  auto uniform = [&state] {
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    return static_cast<double>(state >> 11) / 9007199254740992.0;
  };
  for (int trial = 0; trial < 20; ++trial) {
    std::array<Eigen::Vector2d, 7> xy;  // AP1..AP4, P1..P3
    for (auto& p : xy) p = Eigen::Vector2d(uniform() * 20.0, uniform() * 15.0);
    // What the solver should return: the same figure with AP1 at the origin, AP2 on +x, P1 up.
    std::array<Eigen::Vector2d, 7> want;
    const Eigen::Vector2d axis = (xy[1] - xy[0]).normalized();
    for (size_t i = 0; i < 7; ++i) {
      const Eigen::Vector2d d = xy[i] - xy[0];
      want[i] = Eigen::Vector2d(d.dot(axis), axis.x() * d.y() - axis.y() * d.x());
    }
    if (want[4].y() < 0) {
      for (auto& p : want) p.y() = -p.y();
    }
    UjiLabDistances true_m;  // all the solver sees: no turn, mirror or shift of xy changes it
    for (int p = 0; p < 3; ++p) {
      for (int a = 0; a < 4; ++a) true_m[p][a] = (xy[4 + p] - xy[a]).norm();
    }
    const UjiLabLayout layout = SolveUjiLabLayout(true_m);
    ASSERT_LT(layout.rms_m, 1e-6) << "trial " << trial;
    for (int a = 0; a < 4; ++a) {
      EXPECT_LT((layout.aps[a] - want[a]).norm(), 1e-4) << "trial " << trial << " AP" << a + 1;
    }
    for (int p = 0; p < 3; ++p) {
      EXPECT_LT((layout.points[p] - want[4 + p]).norm(), 1e-4)
          << "trial " << trial << " P" << p + 1;
    }
  }
}

TEST(UjiImportTest, TellsWhichMacIsWhichApFromTheMeanRanges) {
  auto data = ImportUjiRttEval(kData);
  ASSERT_TRUE(data) << data.error().ToString();
  // The mapping that ../shared/data/uji-rtt-eval/SOURCE.md inferred by hand.
  const std::map<std::string, std::string> expected = {{"AP1", "90:ca:fa:8b:13:b4"},
                                                       {"AP2", "90:ca:fa:8b:26:29"},
                                                       {"AP3", "24:e5:0f:2c:ff:15"},
                                                       {"AP4", "24:e5:0f:2d:13:79"}};
  for (const auto& [id, mac] : expected) {
    const SiteAp& ap = ApById(data->lab.site, id);
    ASSERT_EQ(ap.bssids.size(), 1u);
    EXPECT_EQ(ap.bssids[0].ToString(), mac) << id;
  }
}

TEST(UjiImportTest, GroupsTheLabRowsIntoRequestsOfOneRowPerAp) {
  auto data = ImportUjiRttEval(kData);
  ASSERT_TRUE(data) << data.error().ToString();
  ASSERT_EQ(data->lab.recordings.size(), 3u);
  const UjiRecording& p1 = data->lab.recordings[0];
  EXPECT_EQ(p1.source, "04_P1-rtt.csv");
  EXPECT_EQ(p1.replay_file, "uji-lab-P1.replay.jsonl");
  EXPECT_EQ(p1.ranges, 817u);  // 820 rows, 3 of them failed
  EXPECT_EQ(p1.failures, 3u);
  EXPECT_EQ(p1.points, 1u);
  size_t results = 0;
  double last_t_s = -1.0;
  for (const RangeEvent& event : p1.replay.ranges) {
    std::set<MacAddress> macs;
    for (const RangeResult& result : event.results) {
      EXPECT_TRUE(macs.insert(result.bssid).second)
          << "an AP twice in one request at " << event.t_s;
      EXPECT_EQ(result.freq_mhz, 5180);
      EXPECT_EQ(result.mode, RangingMode::kTwoSided);
    }
    EXPECT_LE(event.results.size(), 4u);
    EXPECT_GE(event.t_s, last_t_s);
    last_t_s = event.t_s;
    results += event.results.size();
  }
  EXPECT_EQ(results, 820u);
  EXPECT_EQ(p1.replay.truth.size(), p1.replay.ranges.size());
  EXPECT_EQ(p1.replay.truth.front().position.head<2>(), data->lab.site.known_points[0].position);
  // The first request of the file: four rows at 665331946-7 ms, the first of them 8767 mm.
  ASSERT_EQ(p1.replay.ranges.front().results.size(), 4u);
  EXPECT_DOUBLE_EQ(p1.replay.ranges.front().results[0].dist_m, 8.767);
  EXPECT_EQ(p1.replay.ranges.front().t_s, 0.0);
  EXPECT_NEAR(p1.replay.ranges[1].t_s, 0.233, 1e-9);  // the next request, at 665332179-80 ms
  EXPECT_FALSE(p1.replay.scans.empty());
}

TEST(UjiImportTest, PutsThePhoneAtEachRealDistanceFromItsAp) {
  auto data = ImportUjiRttEval(kData);
  ASSERT_TRUE(data) << data.error().ToString();
  ASSERT_EQ(data->ranging.recordings.size(), 3u);
  const UjiRecording& poco = data->ranging.recordings[0];
  EXPECT_EQ(poco.replay_file, "uji-poco.replay.jsonl");
  EXPECT_EQ(poco.points, 8u);
  EXPECT_EQ(poco.ranges, 1370u);
  const Site& site = data->ranging.site;
  ASSERT_EQ(site.aps.size(), 2u);
  std::map<MacAddress, Eigen::Vector3d> ap_at;
  for (const SiteAp& ap : site.aps) ap_at[ap.bssids[0]] = ap.position;
  std::set<long> distances_mm;
  double last_t_s = -1.0;
  for (size_t i = 0; i < poco.replay.ranges.size(); ++i) {
    const RangeEvent& event = poco.replay.ranges[i];
    ASSERT_EQ(event.results.size(), 1u);
    ASSERT_EQ(poco.replay.truth[i].t_s, event.t_s);
    EXPECT_GE(event.t_s, last_t_s);
    last_t_s = event.t_s;
    distances_mm.insert(std::lround(
        (poco.replay.truth[i].position - ap_at.at(event.results[0].bssid)).norm() * 1000.0));
  }
  EXPECT_EQ(distances_mm, (std::set<long>{500, 1000, 1500, 2000, 2500, 3000, 4000, 5000}));
  // The orientations file ranges the POCO's AP too: the same AP, at the same 0.5 m point.
  const UjiRecording& orientations = data->ranging.recordings[2];
  EXPECT_EQ(orientations.points, 1u);
  EXPECT_EQ(orientations.replay.ranges.front().results[0].bssid,
            poco.replay.ranges.front().results[0].bssid);
}

TEST(UjiImportTest, WritesReplaysAndSitesThatParse) {
  auto data = ImportUjiRttEval(kData);
  ASSERT_TRUE(data) << data.error().ToString();
  const test::TempDir out("rttloc_uji_");
  auto written = WriteUjiRttEval(*data, out.path());
  ASSERT_TRUE(written) << written.error().ToString();
  EXPECT_EQ(written->size(), 8u);  // 2 sites, 3 + 3 replays
  for (const fs::path& path : *written) {
    if (path.string().ends_with(".site.json")) {
      auto site = LoadSite(path);
      EXPECT_TRUE(site) << site.error().ToString();
    } else {
      auto replay = LoadReplay(path);
      EXPECT_TRUE(replay) << replay.error().ToString();
    }
  }
}

// A copy of the data set in a temporary folder, one file of which a test spoils.
class UjiBadInputTest : public ::testing::Test {
 protected:
  void SetUp() override {
    fs::copy(kData, root_);
    for (const auto& entry : fs::directory_iterator(root_)) {
      fs::permissions(entry.path(), fs::perms::owner_write, fs::perm_options::add);
    }
  }

  std::string Read(const std::string& name) { return *ReadFileText(root_ / name); }
  void Write(const std::string& name, const std::string& text) {
    std::ofstream(root_ / name, std::ios::binary) << text;
  }
  void Replace(const std::string& name, const std::string& from, const std::string& to) {
    std::string text = Read(name);
    const size_t at = text.find(from);
    ASSERT_NE(at, std::string::npos) << from;
    text.replace(at, from.size(), to);
    Write(name, text);
  }
  std::string ImportError() {
    auto data = ImportUjiRttEval(root_);
    if (data) return "imported";
    return data.error().ToString();
  }

  test::TempDir temp_{"rttloc_uji_bad_"};
  const fs::path root_ = temp_.path();
};

TEST_F(UjiBadInputTest, AMissingFileIsNamed) {
  fs::remove(root_ / "01_rtt-xiaomi-m2007.csv");
  EXPECT_THAT(ImportError(), HasSubstr("01_rtt-xiaomi-m2007.csv"));
}

TEST_F(UjiBadInputTest, AMissingColumnIsNamed) {
  Replace("01_rtt-poco.csv", "Real Distance (mm)", "Distance (cm)");
  EXPECT_THAT(ImportError(), HasSubstr("01_rtt-poco.csv:1: no column 'Real Distance (mm)'"));
}

TEST_F(UjiBadInputTest, ABadNumberNamesItsLineAndColumn) {
  Replace("01_rtt-poco.csv", "0,XiaomiPOCO F2 Pro,12,90:ca:fa:8b:13:b4,0,2692,",
          "0,XiaomiPOCO F2 Pro,12,90:ca:fa:8b:13:b4,0,26x2,");
  EXPECT_THAT(ImportError(),
              HasSubstr("01_rtt-poco.csv:2: column 6 ('Distance (mm)'): '26x2' is not a number"));
}

TEST_F(UjiBadInputTest, ASecondApInARangingFileIsRefused) {
  Replace("01_rtt-poco.csv", "59,XiaomiPOCO F2 Pro,12,90:ca:fa:8b:13:b4,",
          "59,XiaomiPOCO F2 Pro,12,90:ca:fa:8b:13:b5,");
  EXPECT_THAT(ImportError(), HasSubstr("01_rtt-poco.csv:3: column 4 ('AP MAC Address'): a second "
                                       "AP (90:ca:fa:8b:13:b5 after 90:ca:fa:8b:13:b4)"));
}

TEST_F(UjiBadInputTest, TimeGoingBackWithinADistanceIsRefused) {
  Replace("01_rtt-poco.csv", "\n59,XiaomiPOCO", "\n-59,XiaomiPOCO");
  EXPECT_THAT(ImportError(),
              HasSubstr("01_rtt-poco.csv:3: column 1 ('Time (ms)'): time goes back"));
}

TEST_F(UjiBadInputTest, DistancesThatFitNoPlaneLayoutAreRefused) {
  Replace("04_rtt-multiple-emitters.csv", "6660.60808034822", "9660.60808034822");
  EXPECT_THAT(ImportError(), HasSubstr("the 12 true distances fit no plane layout"));
}

TEST_F(UjiBadInputTest, ARangeFileThatMatchesNoApOfTheTableIsRefused) {
  Replace("04_P2-rtt.csv", ",90:ca:fa:8b:13:b4,0,", ",90:ca:fa:8b:13:b4,0,9");
  EXPECT_THAT(ImportError(), HasSubstr("04_P2-rtt.csv: the mean range to 90:ca:fa:8b:13:b4"));
}

TEST_F(UjiBadInputTest, TwoMacsThatLookLikeOneApAreRefused) {
  // P2's mean ranges to AP1 and AP2 swapped: at P2 the first MAC now looks like AP2.
  Replace("04_rtt-multiple-emitters.csv", "P2,AP1,2545.4202898550725", "P2,AP1,6219.666666666667");
  Replace("04_rtt-multiple-emitters.csv", "P2,AP2,6219.666666666667", "P2,AP2,2545.4202898550725");
  EXPECT_THAT(ImportError(), HasSubstr("04_P2-rtt.csv: 90:ca:fa:8b:13:b4 and 90:ca:fa:8b:26:29 "
                                       "both look like AP2"));
}

TEST_F(UjiBadInputTest, AnIncompleteDistanceTableIsRefused) {
  std::string text = Read("04_rtt-multiple-emitters.csv");
  text = text.substr(0, text.rfind("P3,AP4"));
  Write("04_rtt-multiple-emitters.csv", text);
  EXPECT_THAT(ImportError(), HasSubstr("want the 12 distances P1..P3 x AP1..AP4, got 11"));
}

}  // namespace
}  // namespace rttloc::core
