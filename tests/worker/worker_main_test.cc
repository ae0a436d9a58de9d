// mmrl-worker's token handling (worker/worker_main.cc), run as a process: the
// same rules as mmrl-coordinator and mmrl (server/farm/auth.h): a
// world-writable token file is refused, a group-readable one warned about,
// and a token sent without TLS to a non-loopback coordinator warned about.
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "base/exit_codes.h"

namespace mmrl::worker {
namespace {

namespace fs = std::filesystem;

constexpr char kPlaintextWarning[] = "mmrl-worker: warning: the token travels in plaintext";

class WorkerMainTest : public ::testing::Test {
 protected:
  void SetUp() override {
    // Per process too: two test runs on one machine must not share it.
    dir_ = fs::path(::testing::TempDir()) /
           ("worker_main_" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) + "_" +
            std::to_string(getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    token_ = (dir_ / "token").string();
    std::ofstream(token_) << "0123456789abcdef-long-enough\n";
    chmod(token_.c_str(), 0600);
  }
  void TearDown() override { fs::remove_all(dir_); }

  // Runs mmrl-worker against `coordinator` with the token file; SIGTERM after
  // 1 s (it stops in any state, coordinator unreachable included). Its exit
  // code; stderr into err.txt.
  int Run(const std::string& coordinator) const {
    const std::string cmd = "timeout -s TERM 1 " MMRL_BIN_DIR "/mmrl-worker --coordinator " +
                            coordinator + " --threads 1 --token-file " + token_ + " >/dev/null 2>" +
                            (dir_ / "err.txt").string();
    const int status = std::system(cmd.c_str());
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }
  std::string Err() const {
    std::ostringstream text;
    text << std::ifstream(dir_ / "err.txt").rdbuf();
    return text.str();
  }

  fs::path dir_;
  std::string token_;
};

TEST_F(WorkerMainTest, WarnsWhenTheTokenTravelsWithoutTlsOffLoopback) {
  Run("192.0.2.1:7070");  // TEST-NET-1: never answers
  EXPECT_NE(Err().find(kPlaintextWarning), std::string::npos) << Err();
  EXPECT_NE(Err().find("192.0.2.1:7070"), std::string::npos) << Err();
  EXPECT_EQ(Err().find("0123456789abcdef"), std::string::npos) << "the token was printed";
  Run("127.0.0.1:1");
  EXPECT_EQ(Err().find(kPlaintextWarning), std::string::npos) << Err();
}

TEST_F(WorkerMainTest, RefusesAWorldWritableTokenFileAndWarnsOnAGroupReadableOne) {
  ASSERT_EQ(chmod(token_.c_str(), 0666), 0);
  EXPECT_EQ(Run("127.0.0.1:1"), kExitUsage) << Err();
  EXPECT_NE(Err().find("world-writable"), std::string::npos) << Err();
  ASSERT_EQ(chmod(token_.c_str(), 0640), 0);
  Run("127.0.0.1:1");
  EXPECT_NE(Err().find("readable by its group or by others"), std::string::npos) << Err();
  ASSERT_EQ(chmod(token_.c_str(), 0600), 0);
  Run("127.0.0.1:1");
  EXPECT_EQ(Err().find("warning"), std::string::npos) << Err();
}

}  // namespace
}  // namespace mmrl::worker
