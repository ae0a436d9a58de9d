// The coordinator over TLS (CoordinatorOptions::tls_cert_file, the client's
// MakeChannel with a CA file): a real server on 127.0.0.1 port 0 with a
// self-signed certificate made at test time by the `openssl` CLI (installed by
// scripts/deps.sh through scripts/test.sh). A client that trusts the
// certificate gets through; a plaintext client and one that trusts another
// certificate do not, and write nothing.
#include <grpcpp/grpcpp.h>
#include <sqlite3.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "gtest/gtest.h"
#include "mmrl/v1/farm.grpc.pb.h"
#include "server/farm/auth.h"
#include "server/farm/channel.h"
#include "server/farm/clock.h"
#include "server/farm/coordinator.h"

namespace mmrl::farm {
namespace {

constexpr char kToken[] = "tls-test-token";
constexpr char kSweep[] = R"({"name":"tls","studies":[{"experiment":"hunting",
  "agents":[{"agent":"flat-q"}],"seeds":2,"trials":5}]})";

int64_t CountSweeps(const std::string& path) {
  sqlite3* db = nullptr;
  EXPECT_EQ(sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
  sqlite3_stmt* stmt = nullptr;
  EXPECT_EQ(sqlite3_prepare_v2(db, "SELECT count(*) FROM sweeps", -1, &stmt, nullptr), SQLITE_OK);
  int64_t n = -1;
  if (sqlite3_step(stmt) == SQLITE_ROW) n = sqlite3_column_int64(stmt, 0);
  sqlite3_finalize(stmt);
  sqlite3_close(db);
  return n;
}

class TlsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const ::testing::TestInfo* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = std::filesystem::path(::testing::TempDir()) /
           ("mmrl_tls_" + std::string(info->name()) + "_" + std::to_string(getpid()));
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    ASSERT_EQ(std::system("openssl version >/dev/null 2>&1"), 0)
        << "the openssl CLI is needed to make test certificates (scripts/deps.sh openssl)";
    MakeCertificate("server");
    MakeCertificate("other");
  }
  void TearDown() override {
    coordinator_.reset();
    std::filesystem::remove_all(dir_);
  }

  std::string File(const std::string& name) const { return (dir_ / name).string(); }

  // NAME.key and NAME.crt: a self-signed P-256 certificate for 127.0.0.1.
  void MakeCertificate(const std::string& name) {
    const std::string command =
        "openssl req -x509 -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes -days 2 "
        "-subj /CN=localhost -addext subjectAltName=IP:127.0.0.1,DNS:localhost -keyout " +
        File(name + ".key") + " -out " + File(name + ".crt") + " >/dev/null 2>&1";
    ASSERT_EQ(std::system(command.c_str()), 0) << command;
  }

  int StartCoordinator() {
    CoordinatorOptions o;
    o.db_path = File("farm.db");
    o.token = kToken;
    o.tls_cert_file = File("server.crt");
    o.tls_key_file = File("server.key");
    absl::StatusOr<std::unique_ptr<Coordinator>> c = Coordinator::Open(o, &clock_);
    EXPECT_TRUE(c.ok()) << c.status();
    if (!c.ok()) return 0;
    coordinator_ = std::move(*c);
    absl::StatusOr<int> port = coordinator_->Start();
    EXPECT_TRUE(port.ok()) << port.status();
    return port.ok() ? *port : 0;
  }

  // SubmitSweep through a channel made by MakeChannel(.., ca_file).
  grpc::Status Submit(int port, const std::string& ca_file) {
    absl::StatusOr<std::shared_ptr<grpc::Channel>> channel =
        MakeChannel("127.0.0.1:" + std::to_string(port), ca_file);
    EXPECT_TRUE(channel.ok()) << channel.status();
    if (!channel.ok()) return grpc::Status(grpc::StatusCode::INTERNAL, "no channel");
    auto stub = v1::FarmClient::NewStub(*channel);
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
    AttachToken(&ctx, kToken);
    v1::SubmitSweepRequest req;
    req.set_sweep_json(kSweep);
    v1::SubmitSweepResponse resp;
    return stub->SubmitSweep(&ctx, req, &resp);
  }

  SteadyClock clock_;
  std::filesystem::path dir_;
  std::unique_ptr<Coordinator> coordinator_;
};

TEST_F(TlsTest, OnlyAClientTrustingTheCertificateGetsThrough) {
  const int port = StartCoordinator();
  ASSERT_GT(port, 0);
  // The handshake fails (UNAVAILABLE) before any call reaches a handler.
  const grpc::Status plaintext = Submit(port, "");
  EXPECT_EQ(plaintext.error_code(), grpc::StatusCode::UNAVAILABLE) << plaintext.error_message();
  const grpc::Status untrusted = Submit(port, File("other.crt"));
  EXPECT_EQ(untrusted.error_code(), grpc::StatusCode::UNAVAILABLE) << untrusted.error_message();
  EXPECT_EQ(CountSweeps(File("farm.db")), 0);

  const grpc::Status trusted = Submit(port, File("server.crt"));
  EXPECT_TRUE(trusted.ok()) << trusted.error_message();
  EXPECT_EQ(CountSweeps(File("farm.db")), 1);
}

TEST_F(TlsTest, MissingCertificateFileIsRefusedAtStart) {
  CoordinatorOptions o;
  o.db_path = File("farm.db");
  o.tls_cert_file = File("absent.crt");
  o.tls_key_file = File("server.key");
  absl::StatusOr<std::unique_ptr<Coordinator>> c = Coordinator::Open(o, &clock_);
  ASSERT_TRUE(c.ok()) << c.status();
  const absl::StatusOr<int> port = (*c)->Start();
  EXPECT_FALSE(port.ok());
  EXPECT_NE(port.status().message().find("absent.crt"), std::string::npos) << port.status();
}

}  // namespace
}  // namespace mmrl::farm
