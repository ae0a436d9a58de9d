// mmrl-coordinator's flags (server/farm/coordinator_main.cc), run as a
// process: bad usage exits 2 before anything starts, and creates no database.
#include <sys/stat.h>
#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "base/exit_codes.h"

namespace mmrl::farm {
namespace {

namespace fs = std::filesystem;

class CoordinatorMainTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::path(::testing::TempDir()) /
           ("coordinator_main_" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string Path(const std::string& name) const { return (dir_ / name).string(); }

  // Runs mmrl-coordinator with `flags` (shell words) and --db never.db; its
  // exit code; stderr into err.txt. A command that would serve is killed
  // after 5 s by timeout(1) (exit 124).
  int Run(const std::string& flags) const {
    const std::string cmd = "timeout 5 " MMRL_BIN_DIR "/mmrl-coordinator --db " + Path("never.db") +
                            " " + flags + " >/dev/null 2>" + Path("err.txt");
    const int status = std::system(cmd.c_str());
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }
  std::string Err() const {
    std::ostringstream text;
    text << std::ifstream(Path("err.txt")).rdbuf();
    return text.str();
  }

  fs::path dir_;
};

TEST_F(CoordinatorMainTest, RefusesPortsOutOfRangeAndMalformedAddresses) {
  for (const std::string listen : {"127.0.0.1:70000", "127.0.0.1:65536", "127.0.0.1:", "127.0.0.1",
                                   "127.0.0.1:abc", ":7070"}) {
    EXPECT_EQ(Run("--listen " + listen), kExitUsage) << listen << ": " << Err();
    EXPECT_NE(Err().find("--listen"), std::string::npos) << Err();
    EXPECT_FALSE(fs::exists(Path("never.db"))) << listen;
  }
}

TEST_F(CoordinatorMainTest, BufferBudgetsOutOfRangeAreBadUsageBeforeTheDatabase) {
  for (const std::string flags :
       {"--max-run-bytes 1048575", "--max-run-bytes 17179869185", "--max-worker-bytes 0",
        "--max-worker-bytes 68719476737", "--max-worker-bytes 1e9"}) {
    EXPECT_EQ(Run(flags), kExitUsage) << flags << ": " << Err();
    EXPECT_NE(Err().find(flags.substr(2, flags.find(' ') - 2)), std::string::npos) << Err();
    EXPECT_FALSE(fs::exists(Path("never.db"))) << flags;
  }
}

TEST_F(CoordinatorMainTest, MissingTlsFilesAreBadUsageBeforeTheDatabase) {
  std::ofstream(Path("cert.pem")) << "not checked here";
  for (const std::string& tls :
       {"--tls-cert " + Path("absent.crt") + " --tls-key " + Path("absent.key"),
        "--tls-cert " + Path("cert.pem") + " --tls-key " + Path("absent.key")}) {
    EXPECT_EQ(Run(tls), kExitUsage) << tls << ": " << Err();
    EXPECT_NE(Err().find("absent"), std::string::npos) << Err();
    EXPECT_FALSE(fs::exists(Path("never.db"))) << tls;
  }
}

TEST_F(CoordinatorMainTest, RefusesAWorldWritableOrShortTokenFile) {
  const std::string token = Path("token");
  std::ofstream(token) << "0123456789abcdef-long-enough\n";
  ASSERT_EQ(chmod(token.c_str(), 0666), 0);
  EXPECT_EQ(Run("--token-file " + token), kExitUsage) << Err();
  EXPECT_NE(Err().find("world-writable"), std::string::npos) << Err();
  std::ofstream(token) << "short\n";
  ASSERT_EQ(chmod(token.c_str(), 0600), 0);
  EXPECT_EQ(Run("--token-file " + token), kExitUsage) << Err();
  EXPECT_NE(Err().find("16"), std::string::npos) << Err();
  EXPECT_FALSE(fs::exists(Path("never.db")));
}

TEST_F(CoordinatorMainTest, SubmissionLimitsOutOfRangeAreBadUsage) {
  for (const std::string flags :
       {"--max-runs-per-sweep 0", "--max-runs-per-sweep 1000001", "--max-queued-runs 0",
        "--max-queued-runs 10000001", "--max-concurrent-submits 0", "--max-concurrent-submits 65",
        "--max-concurrent-submits two"}) {
    EXPECT_EQ(Run(flags), kExitUsage) << flags << ": " << Err();
    EXPECT_NE(Err().find(flags.substr(2, flags.find(' ') - 2)), std::string::npos) << Err();
    EXPECT_FALSE(fs::exists(Path("never.db"))) << flags;
  }
}

}  // namespace
}  // namespace mmrl::farm
