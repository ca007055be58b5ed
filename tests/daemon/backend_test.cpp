#include "daemon/backend.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "core/file_io.h"
#include "tests/core/test_sites.h"

namespace rttloc::daemon {
namespace {

class BackendTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("rttloc-backend-test-" + std::to_string(getpid()));
    std::filesystem::create_directories(dir_);
    core::Site site = core::testing::OpenSite(10, 10);
    site.name = "tiny";
    site.aps = {core::testing::MakeAp("a", 1, 1, 2, {"aa:00:00:00:00:01"})};
    ASSERT_TRUE(core::SaveSite(site, dir_ / "tiny.site.json").has_value());
    WriteReplay("walk.replay.jsonl", "tiny.site.json");
    WriteReplay("nosite.replay.jsonl", "");
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  void WriteReplay(const std::string& name, const std::string& site) {
    std::ofstream out(dir_ / name);
    out << R"({"format": "rttloc-replay", "version": 1, "site": ")" << site
        << R"(", "source": "t"})"
        << "\n"
        << R"({"t": 100.0, "type": "scan", "bss": [{"bssid": "aa:00:00:00:00:01", "freq_mhz": 5180, "signal_dbm": -50.0}]})"
        << "\n"
        << R"({"t": 100.5, "type": "range", "results": [{"bssid": "aa:00:00:00:00:01", "status": "success", "mode": "two_sided", "freq_mhz": 5180, "dist_m": 3.0}]})"
        << "\n"
        << R"({"t": 102.0, "type": "truth", "position": [2.0, 2.0, 1.2], "level": 0})"
        << "\n";
  }

  DaemonOptions Replay(const std::string& name) {
    DaemonOptions options;
    options.backend = "replay";
    options.replay = (dir_ / name).string();
    return options;
  }

  std::filesystem::path dir_;
};

TEST_F(BackendTest, ReplaySiteComesFromTheHeaderUnlessGiven) {
  auto site = ResolveSite(Replay("walk.replay.jsonl"));
  ASSERT_TRUE(site.has_value()) << site.error().ToString();
  EXPECT_EQ(site->name, "tiny");
  auto none = ResolveSite(Replay("nosite.replay.jsonl"));
  ASSERT_FALSE(none.has_value());
  EXPECT_NE(none.error().message.find("names no site"), std::string::npos);
  DaemonOptions given = Replay("nosite.replay.jsonl");
  given.site = (dir_ / "tiny.site.json").string();
  EXPECT_TRUE(ResolveSite(given).has_value());
  DaemonOptions missing = Replay("walk.replay.jsonl");
  missing.site = (dir_ / "absent.site.json").string();
  auto absent = ResolveSite(missing);
  ASSERT_FALSE(absent.has_value());
  EXPECT_NE(absent.error().ToString().find("absent.site.json"), std::string::npos);
}

TEST_F(BackendTest, SimSiteIsTheScenarios) {
  DaemonOptions sim;
  sim.backend = "sim";
  auto site = ResolveSite(sim);
  ASSERT_TRUE(site.has_value());
  EXPECT_NE(site->name.find("Box store"), std::string::npos);
  EXPECT_EQ(site->aps.size(), 22u);
}

TEST_F(BackendTest, ReplayClockStartsAtTheFirstEventAndRunsAtItsSpeed) {
  DaemonOptions options = Replay("walk.replay.jsonl");
  options.speed = 4.0;
  auto backend = Backend::Open(options, 1000.0);
  ASSERT_TRUE(backend.has_value()) << backend.error().ToString();
  EXPECT_DOUBLE_EQ((*backend)->ToBackend(1000.0), 100.0);
  EXPECT_DOUBLE_EQ((*backend)->ToBackend(1001.0), 104.0);
  EXPECT_DOUBLE_EQ((*backend)->ToHost(102.0), 1000.5);
  ASSERT_NE((*backend)->truth(), nullptr);
  EXPECT_TRUE((*backend)->truth()->TruthAt(102.0).has_value());
  EXPECT_EQ((*backend)->radio().NextEventTime(), std::optional<double>(100.0));
}

TEST_F(BackendTest, EachLoopShiftsTheRecordingByItsSpanPlusASecond) {
  auto backend = Backend::Open(Replay("walk.replay.jsonl"), 0.0);
  ASSERT_TRUE(backend.has_value());
  EXPECT_TRUE((*backend)->loops());
  (*backend)->StartNextLoop();
  EXPECT_EQ((*backend)->loop_count(), 1);
  // span 100..102 s, plus 1 s: the second round starts at 103 s
  EXPECT_EQ((*backend)->radio().NextEventTime(), std::optional<double>(103.0));
  EXPECT_TRUE((*backend)->truth()->TruthAt(105.0).has_value());
  EXPECT_FALSE((*backend)->truth()->TruthAt(102.0 + 0.5).has_value());
}

TEST_F(BackendTest, Nl80211IsAHardwareRadioInRealTimeAndNeedsASite) {
  DaemonOptions options;
  options.backend = "nl80211";
  options.speed = 3.0;  // ignored: hardware keeps real time
  auto backend = Backend::Open(options, 50.0);
  ASSERT_TRUE(backend.has_value()) << backend.error().ToString();
  EXPECT_NE((*backend)->device(), nullptr);
  EXPECT_EQ((*backend)->truth(), nullptr);
  EXPECT_DOUBLE_EQ((*backend)->ToBackend(60.0), 60.0);
  auto site = ResolveSite(options);
  ASSERT_FALSE(site.has_value());
  EXPECT_NE(site.error().message.find("needs a site file"), std::string::npos);
}

TEST_F(BackendTest, BadRecordingsAreErrorsNamingTheFile) {
  auto missing = Backend::Open(Replay("absent.replay.jsonl"), 0.0);
  ASSERT_FALSE(missing.has_value());
  EXPECT_NE(missing.error().ToString().find("absent.replay.jsonl"), std::string::npos);
  DaemonOptions none;
  none.backend = "replay";
  auto no_file = Backend::Open(none, 0.0);
  ASSERT_FALSE(no_file.has_value());
  EXPECT_NE(no_file.error().message.find("--replay"), std::string::npos);
}

TEST(ExampleSiteTest, TheShippedBoxStoreIsTheSimulatorsSite) {
  // etc/sites/boxstore.site.json must stay what the sim backend runs on; if the scenario changes,
  // regenerate it: rttloc simulate --scenario boxstore --seconds 1 --out DIR, copy the site file.
  auto shipped = core::LoadSite(std::string(RTTLOC_SOURCE_DIR) + "/etc/sites/boxstore.site.json");
  ASSERT_TRUE(shipped.has_value()) << shipped.error().ToString();
  DaemonOptions sim;
  sim.backend = "sim";
  auto scenario = ResolveSite(sim);
  ASSERT_TRUE(scenario.has_value());
  EXPECT_EQ(core::SiteToJson(*shipped), core::SiteToJson(*scenario));
}

}  // namespace
}  // namespace rttloc::daemon
