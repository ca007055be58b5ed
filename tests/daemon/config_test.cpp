#include "daemon/config.h"

#include <gtest/gtest.h>

#include <regex>
#include <sstream>

#include "core/file_io.h"
#include "tests/core/temp_dir.h"

namespace rttloc::daemon {
namespace {

const std::string kShipped = std::string(RTTLOC_SOURCE_DIR) + "/etc/rttlocd.conf";

TEST(ConfigTest, ShippedFileParsesToTheBuiltInDefaults) {
  auto config = LoadConfig(kShipped);
  ASSERT_TRUE(config.has_value()) << config.error().ToString();
  EXPECT_EQ(FormatConfig(*config), FormatConfig(Config{}));
}

TEST(ConfigTest, EveryKeyIsDocumentedWithItsTrueDefault) {
  auto text = core::ReadFileText(kShipped);
  ASSERT_TRUE(text.has_value());
  // Uncomment every "#Key=value" line: the documented values must be the defaults.
  const std::string uncommented =
      std::regex_replace(*text, std::regex("^#([A-Za-z0-9]+=)", std::regex::multiline), "$1");
  auto config = ParseConfig(uncommented, "uncommented");
  ASSERT_TRUE(config.has_value()) << config.error().ToString();
  EXPECT_EQ(FormatConfig(*config), FormatConfig(Config{}));
  // ... and every key the daemon knows is in the file.
  std::istringstream keys(FormatConfig(Config{}));
  for (std::string line; std::getline(keys, line);) {
    const std::string key = line.substr(line.find(' ') + 1, line.find('=') - line.find(' ') - 1);
    EXPECT_NE(uncommented.find("\n" + key + "="), std::string::npos) << key << " is undocumented";
  }
}

TEST(ConfigTest, ValuesAreApplied) {
  auto config = ParseConfig(
      "[Grid]\nCellMeters=0.25\n[Selection]\nStrategy=rssi\n[Ranging]\nRateHz=2\n"
      "[Model]\nOneSidedOutlierWeight=0.05\nOutlierSpanMeters=300\n"
      "TwoSidedStillEvidenceExponent=0.01\n[Estimate]\nPoint=mode\n",
      "x.conf");
  ASSERT_TRUE(config.has_value()) << config.error().ToString();
  EXPECT_DOUBLE_EQ(config->pipeline.grid.cell_m, 0.25);
  EXPECT_EQ(config->pipeline.selection.strategy, core::SelectionStrategy::kRssi);
  EXPECT_DOUBLE_EQ(config->locator.rate_hz, 2.0);
  EXPECT_DOUBLE_EQ(config->pipeline.one_sided.outliers.weight, 0.05);
  EXPECT_DOUBLE_EQ(config->pipeline.two_sided.outliers.span_m, 300.0);  // one span for both
  EXPECT_EQ(config->pipeline.point, core::EstimatePoint::kMode);
  EXPECT_DOUBLE_EQ(config->pipeline.two_sided_still_evidence_exponent, 0.01);
}

void ExpectRejected(const std::string& text, std::initializer_list<const char*> want) {
  auto config = ParseConfig(text, "bad.conf");
  ASSERT_FALSE(config.has_value()) << text;
  const std::string message = config.error().ToString();
  for (const char* fragment : want) {
    EXPECT_NE(message.find(fragment), std::string::npos) << message << " lacks " << fragment;
  }
}

TEST(ConfigTest, RejectsBadInputNamingFileLineAndKey) {
  ExpectRejected("[Grid]\nCellMeter=0.5\n", {"bad.conf:2", "[Grid] CellMeter", "unknown key"});
  ExpectRejected("[Gird]\nCellMeters=0.5\n", {"bad.conf:2", "unknown section"});
  ExpectRejected("# top\n[Grid]\nCellMeters=abc\n", {"bad.conf:3", "CellMeters", "not a number"});
  ExpectRejected("[Grid]\nCellMeters=0.5m\n", {"bad.conf:2", "not a number"});
  ExpectRejected("[Grid]\nCellMeters=-1\n", {"bad.conf:2", "outside"});
  ExpectRejected("[Ranging]\nMaxTargets=2.5\n", {"bad.conf:2", "MaxTargets", "integer"});
  ExpectRejected("[Ranging]\nMaxTargets=0\n", {"bad.conf:2", "outside"});
  ExpectRejected("[Ranging]\nRateHz=4\nRateHz=5\n", {"bad.conf:3", "set twice"});
  ExpectRejected("[Selection]\nStrategy=random\n", {"bad.conf:2", "Strategy", "random"});
  ExpectRejected("[Estimate]\nPoint=median\n", {"bad.conf:2", "Point"});
  ExpectRejected("[Grid]\nthis is not a key value line\n", {"bad.conf:2", "malformed"});
  ExpectRejected("[Grid\nCellMeters=0.5\n", {"bad.conf:1"});
  ExpectRejected("CellMeters=0.5\n", {"bad.conf:1", "unknown section"});
  ExpectRejected("[Model]\nTwoSidedRatioLeft=2\nTwoSidedRatioRight=1.5\n", {"bad.conf", "ratio"});
}

TEST(ConfigTest, DaemonKeysAreAppliedAndChecked) {
  auto config = ParseConfig(
      "[Daemon]\nBackend=replay\nReplay=walk.replay.jsonl\nReplayLoop=no\nSpeed=4\n"
      "SimScenario=hotel\nSimSeed=7\nBus=unix:path=/tmp/b\nFixTimeoutSec=3\n"
      "MaxPosteriorCells=100\n",
      "d.conf");
  ASSERT_TRUE(config.has_value()) << config.error().ToString();
  EXPECT_EQ(config->daemon.backend, "replay");
  EXPECT_EQ(config->daemon.replay, "walk.replay.jsonl");
  EXPECT_FALSE(config->daemon.replay_loop);
  EXPECT_DOUBLE_EQ(config->daemon.speed, 4.0);
  EXPECT_EQ(config->daemon.sim_scenario, "hotel");
  EXPECT_EQ(config->daemon.sim_seed, 7);
  EXPECT_EQ(config->daemon.bus, "unix:path=/tmp/b");
  EXPECT_DOUBLE_EQ(config->daemon.fix_timeout_s, 3.0);
  EXPECT_EQ(config->daemon.max_posterior_cells, 100u);
  EXPECT_EQ(Config{}.daemon.backend, "nl80211");

  ExpectRejected("[Daemon]\nBackend=wifi\n", {"bad.conf:2", "[Daemon] Backend", "wifi"});
  ExpectRejected("[Daemon]\nReplayLoop=true\n", {"bad.conf:2", "ReplayLoop", "yes or no"});
  ExpectRejected("[Daemon]\nBus=sesion\n", {"bad.conf:2", "Bus", "D-Bus address"});
  ExpectRejected("[Daemon]\nSimScenario=mall\n", {"bad.conf:2", "SimScenario", "boxstore"});
  ExpectRejected("[Daemon]\nSpeed=0\n", {"bad.conf:2", "Speed", "outside"});
}

TEST(ConfigTest, CalibrationKeysAreAppliedAndChecked) {
  auto config = ParseConfig(
      "[Calibration]\nSelfCalibration=no\nOneSidedPriorMeters=2500\nInitSamples=30\n"
      "MismatchMeters=200\nMaxFixAccuracyMeters=3\nMaxStepMeters=2\nRefitEverySamples=10\n"
      "WindowSamples=500\nRefineSiteOffsets=yes\nStateFile=/srv/rttloc/offsets.json\n"
      "SaveIntervalSec=5\n",
      "c.conf");
  ASSERT_TRUE(config.has_value()) << config.error().ToString();
  const core::SelfCalibrationOptions& s = config->pipeline.self_calibration;
  EXPECT_FALSE(s.enabled);
  EXPECT_DOUBLE_EQ(s.one_sided_prior_m, 2500.0);
  EXPECT_EQ(s.init_samples, 30u);
  EXPECT_DOUBLE_EQ(s.mismatch_m, 200.0);
  EXPECT_DOUBLE_EQ(s.max_fix_accuracy_m, 3.0);
  EXPECT_DOUBLE_EQ(s.max_step_m, 2.0);
  EXPECT_EQ(s.refit_every, 10u);
  EXPECT_EQ(s.window, 500u);
  EXPECT_TRUE(s.refine_site_offsets);
  EXPECT_EQ(config->daemon.state_file, "/srv/rttloc/offsets.json");
  EXPECT_DOUBLE_EQ(config->daemon.save_interval_s, 5.0);
  EXPECT_TRUE(Config{}.pipeline.self_calibration.enabled);
  EXPECT_TRUE(Config{}.daemon.state_file.empty());

  ExpectRejected("[Calibration]\nSelfCalibration=on\n",
                 {"bad.conf:2", "[Calibration] SelfCalibration", "yes or no"});
  ExpectRejected("[Calibration]\nInitSamples=2\n", {"bad.conf:2", "InitSamples", "outside"});
  ExpectRejected("[Calibration]\nOneSidedPriorMeters=4000\n", {"bad.conf:2", "outside"});
  ExpectRejected("[Calibration]\nSaveIntervalSec=0\n", {"bad.conf:2", "SaveIntervalSec"});
  ExpectRejected("[Calibration]\nMaxStepMeters=x\n", {"bad.conf:2", "not a number"});
  ExpectRejected("[Calibration]\nStateDir=/x\n", {"bad.conf:2", "unknown key"});
  ExpectRejected("[Calibration]\nRefitEverySamples=50\nWindowSamples=20\n", {"bad.conf", "window"});
}

TEST(ConfigTest, RssiCrossingLossesAreAppliedAndChecked) {
  auto config = ParseConfig(
      "[Rssi]\nWallLossDb=5\nObstacleLossDb=shelf:0.6,building:8\nMaxCrossingLossDb=15\n",
      "r.conf");
  ASSERT_TRUE(config.has_value()) << config.error().ToString();
  const core::CrossingLossParams& crossing = config->pipeline.rssi.crossing;
  EXPECT_DOUBLE_EQ(crossing.wall_db, 5.0);
  EXPECT_DOUBLE_EQ(crossing.max_db, 15.0);
  ASSERT_EQ(crossing.obstacle_edge_db.size(), 2u);
  EXPECT_DOUBLE_EQ(crossing.obstacle_edge_db.at("shelf"), 0.6);
  EXPECT_DOUBLE_EQ(crossing.obstacle_edge_db.at("building"), 8.0);
  EXPECT_NE(FormatConfig(*config).find("ObstacleLossDb=building:8,shelf:0.6"), std::string::npos)
      << FormatConfig(*config);
  EXPECT_FALSE(Config{}.pipeline.rssi.crossing.Any());  // none by default

  ExpectRejected("[Rssi]\nObstacleLossDb=shelf\n", {"bad.conf:2", "ObstacleLossDb", "KIND:DB"});
  ExpectRejected("[Rssi]\nObstacleLossDb=shelf:x\n", {"bad.conf:2", "not a number"});
  ExpectRejected("[Rssi]\nObstacleLossDb=shelf:70\n", {"bad.conf:2", "outside 0..60"});
  ExpectRejected("[Rssi]\nObstacleLossDb=:3\n", {"bad.conf:2", "KIND:DB"});
  ExpectRejected("[Rssi]\nObstacleLossDb=shelf:1,shelf:2\n",
                 {"bad.conf:2", "'shelf' is given twice"});
  ExpectRejected("[Rssi]\nWallLossDb=-1\n", {"bad.conf:2", "WallLossDb", "outside"});
  ExpectRejected("[Rssi]\nMaxCrossingLossDb=61\n", {"bad.conf:2", "outside"});
}

TEST(ConfigTest, MissingFileIsNamed) {
  auto config = LoadConfig("/nonexistent/rttlocd.conf");
  ASSERT_FALSE(config.has_value());
  EXPECT_NE(config.error().ToString().find("/nonexistent/rttlocd.conf"), std::string::npos);
}

// rttlocd.conf.d/*.conf, as systemd's drop-ins: `rttloc calibrate --rssi`'s lines can go in a file
// of their own instead of into the shipped one.
TEST(ConfigTest, DropInsOverrideTheFileInNameOrder) {
  const test::TempDir dir("rttloc-config-");
  const std::filesystem::path main = dir.path() / "rttlocd.conf";
  const std::filesystem::path drop_ins = dir.path() / "rttlocd.conf.d";
  std::filesystem::create_directory(drop_ins);
  ASSERT_TRUE(core::WriteFileText(main, "[Grid]\nCellMeters=0.25\n[Ranging]\nRateHz=2\n"));
  ASSERT_TRUE(core::WriteFileText(drop_ins / "20-later.conf", "[Grid]\nCellMeters=0.5\n"));
  ASSERT_TRUE(core::WriteFileText(drop_ins / "10-walls.conf",
                                  "[Grid]\nCellMeters=0.75\n[Rssi]\nWallLossDb=4.5\n"));
  ASSERT_TRUE(core::WriteFileText(drop_ins / "notes.txt", "not a configuration"));
  std::filesystem::create_directory(drop_ins / "30-folder.conf");

  EXPECT_EQ(ConfigDropIns(main), (std::vector<std::filesystem::path>{drop_ins / "10-walls.conf",
                                                                     drop_ins / "20-later.conf"}));
  auto config = LoadConfig(main);
  ASSERT_TRUE(config.has_value()) << config.error().ToString();
  EXPECT_DOUBLE_EQ(config->pipeline.grid.cell_m, 0.5);  // the last drop-in's
  EXPECT_DOUBLE_EQ(config->locator.rate_hz, 2.0);       // the file's, untouched
  EXPECT_DOUBLE_EQ(config->pipeline.rssi.crossing.wall_db, 4.5);

  // A bad drop-in is named with its line; a key twice in one drop-in is still an error.
  ASSERT_TRUE(core::WriteFileText(drop_ins / "40-bad.conf", "[Rssi]\n\nWallLossDb=-3\n"));
  auto bad = LoadConfig(main);
  ASSERT_FALSE(bad.has_value());
  EXPECT_NE(bad.error().ToString().find("40-bad.conf:3: [Rssi] WallLossDb"), std::string::npos)
      << bad.error().ToString();
  ASSERT_TRUE(
      core::WriteFileText(drop_ins / "40-bad.conf", "[Grid]\nCellMeters=1\nCellMeters=1\n"));
  bad = LoadConfig(main);
  ASSERT_FALSE(bad.has_value());
  EXPECT_NE(bad.error().ToString().find("40-bad.conf:3: [Grid] CellMeters: set twice"),
            std::string::npos)
      << bad.error().ToString();
  // Keys that only fail together are named with every file read.
  ASSERT_TRUE(core::WriteFileText(drop_ins / "40-bad.conf", "[Ranging]\nFtm=no\n"));
  ASSERT_TRUE(core::WriteFileText(drop_ins / "50-off.conf", "[Rssi]\nUse=off\n"));
  bad = LoadConfig(main);
  ASSERT_FALSE(bad.has_value());
  EXPECT_NE(bad.error().ToString().find("rttlocd.conf, " + (drop_ins / "10-walls.conf").string()),
            std::string::npos)
      << bad.error().ToString();
  EXPECT_NE(bad.error().ToString().find("50-off.conf: "), std::string::npos)
      << bad.error().ToString();
}

}  // namespace
}  // namespace rttloc::daemon
