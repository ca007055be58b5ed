#include "daemon/state_store.h"

#include <gtest/gtest.h>
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <csignal>
#include <cstdlib>
#include <filesystem>

#include "core/file_io.h"
#include "core/offset_state.h"
#include "tests/core/temp_dir.h"

namespace rttloc::daemon {
namespace {

namespace fs = std::filesystem;

class StateStoreTest : public ::testing::Test {
 protected:
  std::vector<std::string> Names() const {
    std::vector<std::string> names;
    for (const auto& entry : fs::directory_iterator(dir_)) {
      names.push_back(entry.path().filename().string());
    }
    std::sort(names.begin(), names.end());
    return names;
  }
  static std::string Read(const fs::path& path) { return core::ReadFileText(path).value(); }

  test::TempDir temp_{"rttloc-state-"};
  const fs::path dir_ = temp_.path();
};

std::vector<core::LearnedOffset> Learned() {
  core::LearnedOffset a;
  a.key = {*core::ParseOui("a0:b1:c2"), core::SubBand::k5gLow, core::RangingMode::kOneSided};
  a.offset_m = 2611.75;
  a.n = 420;
  a.source = core::OffsetSource::kLearned;
  a.sd_m = 0.8;
  core::LearnedOffset site = a;
  site.key.band = core::SubBand::k2g4;
  site.source = core::OffsetSource::kSite;
  core::LearnedOffset b = a;
  b.key.band = core::SubBand::k5gHigh;
  b.offset_m = 455.0;
  b.mismatch = true;
  b.source = core::OffsetSource::kInitialised;
  return {a, site, b};
}

core::OffsetState State(const std::string& site, const std::string& device) {
  core::OffsetState state{site, 1'765'000'000'000'000, {}};
  core::PutDeviceOffsets(state, device, state.written_usec, Learned());
  return state;
}

TEST_F(StateStoreTest, WritesAndReplacesLeavingNoTemporaryFile) {
  const fs::path path = dir_ / "offsets.json";
  ASSERT_TRUE(WriteFileAtomically(path, "first\n").has_value());
  EXPECT_EQ(Read(path), "first\n");
  ASSERT_TRUE(WriteFileAtomically(path, "second\n").has_value());
  EXPECT_EQ(Read(path), "second\n");
  EXPECT_EQ(Names(), std::vector<std::string>{"offsets.json"});
}

TEST_F(StateStoreTest, AStaleTemporaryFileFromACrashIsReplaced) {
  const fs::path path = dir_ / "offsets.json";
  ASSERT_TRUE(core::WriteFileText(dir_ / "x", "x").has_value());
  fs::rename(dir_ / "x", dir_ / "offsets.json.tmp");
  ASSERT_TRUE(WriteFileAtomically(path, "new\n").has_value());
  EXPECT_EQ(Read(path), "new\n");
  EXPECT_EQ(Names(), std::vector<std::string>{"offsets.json"});
}

TEST_F(StateStoreTest, AWriteThatFailsMidwayKeepsTheOldFileAndRemovesTheTemporary) {
  const fs::path path = dir_ / "offsets.json";
  ASSERT_TRUE(WriteFileAtomically(path, "old contents\n").has_value());
  // The file size limit makes write() fail part of the way through (EFBIG), even for root.
  struct rlimit saved {};
  ASSERT_EQ(getrlimit(RLIMIT_FSIZE, &saved), 0);
  const auto old_handler = std::signal(SIGXFSZ, SIG_IGN);
  struct rlimit limited = saved;
  limited.rlim_cur = 100;
  ASSERT_EQ(setrlimit(RLIMIT_FSIZE, &limited), 0);
  const core::Result<void> written = WriteFileAtomically(path, std::string(4096, 'x'));
  setrlimit(RLIMIT_FSIZE, &saved);
  std::signal(SIGXFSZ, old_handler);
  ASSERT_FALSE(written.has_value());
  EXPECT_NE(written.error().ToString().find("offsets.json.tmp: write"), std::string::npos)
      << written.error().ToString();
  EXPECT_EQ(Read(path), "old contents\n");
  EXPECT_EQ(Names(), std::vector<std::string>{"offsets.json"});
}

TEST_F(StateStoreTest, AFailedRenameKeepsTheTargetAndRemovesTheTemporary) {
  const fs::path path = dir_ / "offsets.json";
  fs::create_directory(path);  // rename(2) cannot replace a directory with a file
  ASSERT_TRUE(core::WriteFileText(path / "inside", "keep").has_value());
  const core::Result<void> written = WriteFileAtomically(path, "text\n");
  ASSERT_FALSE(written.has_value());
  EXPECT_NE(written.error().ToString().find("cannot rename"), std::string::npos);
  EXPECT_EQ(Read(path / "inside"), "keep");
  EXPECT_EQ(Names(), std::vector<std::string>{"offsets.json"});
}

TEST_F(StateStoreTest, AMissingFolderIsAnErrorNamingIt) {
  const core::Result<void> written = WriteFileAtomically(dir_ / "nope" / "offsets.json", "x");
  ASSERT_FALSE(written.has_value());
  EXPECT_NE(written.error().ToString().find("nope/offsets.json.tmp"), std::string::npos);
}

TEST_F(StateStoreTest, AReadOnlyFolderIsAnError) {
  if (geteuid() == 0) GTEST_SKIP() << "root writes into read-only folders";
  fs::permissions(dir_, fs::perms::owner_read | fs::perms::owner_exec);
  const core::Result<void> written = WriteFileAtomically(dir_ / "offsets.json", "x");
  fs::permissions(dir_, fs::perms::owner_all);
  EXPECT_FALSE(written.has_value());
}

TEST_F(StateStoreTest, SavedOffsetsLoadBackForTheSameSite) {
  const fs::path path = dir_ / "offsets.json";
  core::OffsetState state = State("Box store", "iwlwifi 72.0");
  core::PutDeviceOffsets(state, "ath11k_pci 1.1", 5, {Learned()[0]});
  ASSERT_TRUE(SaveOffsetState(path, state).has_value());
  const LoadedOffsets loaded = LoadOffsetState(path, "Box store", 1'765'000'100);
  EXPECT_TRUE(loaded.warning.empty()) << loaded.warning;
  EXPECT_TRUE(loaded.note.empty()) << loaded.note;
  EXPECT_EQ(loaded.state.site_name, "Box store");
  ASSERT_EQ(loaded.state.devices.size(), 2u);
  EXPECT_EQ(loaded.state.devices[0].device, "iwlwifi 72.0");
  const std::vector<core::LearnedOffset>& offsets = loaded.state.devices[0].offsets;
  ASSERT_EQ(offsets.size(), 2u);  // not the site's own
  EXPECT_EQ(offsets[0].offset_m, 2611.75);
  EXPECT_EQ(offsets[0].n, 420u);
  EXPECT_EQ(offsets[1].offset_m, 455.0);
  EXPECT_TRUE(offsets[1].mismatch);
  EXPECT_EQ(loaded.state.devices[1].device, "ath11k_pci 1.1");
  EXPECT_EQ(loaded.state.devices[1].offsets.size(), 1u);
}

TEST_F(StateStoreTest, AMissingFileIsAFirstRunWithoutWarning) {
  const LoadedOffsets loaded = LoadOffsetState(dir_ / "offsets.json", "Box store", 1);
  EXPECT_TRUE(loaded.state.devices.empty());
  EXPECT_TRUE(loaded.warning.empty()) << loaded.warning;
  EXPECT_NE(loaded.note.find("does not exist"), std::string::npos) << loaded.note;
}

TEST_F(StateStoreTest, ATornFileIsSetAsideWithOneWarning) {
  const fs::path path = dir_ / "offsets.json";
  ASSERT_TRUE(SaveOffsetState(path, State("Box store", "")).has_value());
  const std::string good = Read(path);
  const std::string torn = good.substr(0, good.size() / 2);
  ASSERT_TRUE(core::WriteFileText(path, torn).has_value());
  const LoadedOffsets loaded = LoadOffsetState(path, "Box store", 1'765'000'123);
  EXPECT_TRUE(loaded.state.devices.empty());
  EXPECT_NE(loaded.warning.find("corrupt"), std::string::npos) << loaded.warning;
  EXPECT_NE(loaded.warning.find("truncated"), std::string::npos) << loaded.warning;
  EXPECT_NE(loaded.warning.find("offsets.json.corrupt-1765000123"), std::string::npos)
      << loaded.warning;
  EXPECT_EQ(loaded.set_aside, dir_ / "offsets.json.corrupt-1765000123");
  EXPECT_EQ(Names(), std::vector<std::string>{"offsets.json.corrupt-1765000123"});
  EXPECT_EQ(Read(loaded.set_aside), torn);  // kept as it was, for a post-mortem
}

TEST_F(StateStoreTest, AnotherSitesOffsetsAreIgnoredWithAWarning) {
  const fs::path path = dir_ / "offsets.json";
  ASSERT_TRUE(SaveOffsetState(path, State("Hotel", "")).has_value());
  const LoadedOffsets loaded = LoadOffsetState(path, "Box store", 2);
  EXPECT_TRUE(loaded.state.devices.empty());
  EXPECT_NE(loaded.warning.find("site 'Hotel'"), std::string::npos) << loaded.warning;
  EXPECT_EQ(Names(), std::vector<std::string>{"offsets.json"});  // not corrupt: left in place
}

TEST_F(StateStoreTest, AnUnreadableFileIsIgnoredWithAWarning) {
  const fs::path path = dir_ / "offsets.json";
  fs::create_directory(path);
  const LoadedOffsets loaded = LoadOffsetState(path, "Box store", 2);
  EXPECT_TRUE(loaded.state.devices.empty());
  EXPECT_NE(loaded.warning.find("cannot read"), std::string::npos) << loaded.warning;
}

TEST(OffsetStatePathTest, ConfigThenStateDirectoryThenNowhere) {
  DaemonOptions options;
  EXPECT_EQ(OffsetStatePath(options, nullptr), fs::path());
  EXPECT_EQ(OffsetStatePath(options, ""), fs::path());
  EXPECT_EQ(OffsetStatePath(options, "/var/lib/rttloc"), fs::path("/var/lib/rttloc/offsets.json"));
  EXPECT_EQ(OffsetStatePath(options, "/var/lib/rttloc:/var/lib/other"),
            fs::path("/var/lib/rttloc/offsets.json"));
  options.state_file = "/srv/offsets.json";
  EXPECT_EQ(OffsetStatePath(options, "/var/lib/rttloc"), fs::path("/srv/offsets.json"));
}

TEST(FirstDirectoryTest, TheFirstOfSystemdsColonSeparatedList) {
  EXPECT_EQ(FirstDirectory(nullptr), "");
  EXPECT_EQ(FirstDirectory(""), "");
  EXPECT_EQ(FirstDirectory("/etc/rttloc"), "/etc/rttloc");
  EXPECT_EQ(FirstDirectory("/etc/rttloc:/etc/other"), "/etc/rttloc");
  EXPECT_EQ(FirstDirectory(":/etc/other"), "");
}

}  // namespace
}  // namespace rttloc::daemon
