// The metrics codec (server/farm/codec.h) and the token helpers (auth.h).
#include "server/farm/codec.h"

#include <grpcpp/grpcpp.h>
#include <sys/stat.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

#include "gtest/gtest.h"
#include "server/farm/auth.h"

namespace mmrl::farm {
namespace {

std::vector<TrialMetrics> SomeTrials() {
  std::vector<TrialMetrics> trials;
  for (int t = 1; t <= 5; ++t) {
    TrialMetrics m;
    m.trial = t;
    m.steps = 100 - t;
    m.reward = 0.1 * t - 1e-17;
    m.terminated = t % 2 == 1;
    m.condition = t % 4;
    for (int i = 0; i < t % 3; ++i) m.responsibility.push_back(1.0 / (i + 7));
    if (t == 2) m.likelihood = {std::numeric_limits<double>::quiet_NaN()};
    trials.push_back(m);
  }
  trials[3].reward = -std::numeric_limits<double>::infinity();
  return trials;
}

// Each corruption of `good` is INVALID_ARGUMENT and leaves the output as it was.
void ExpectEveryCorruptionRejected(
    const v1::RunMetrics& good,
    const std::vector<std::function<void(v1::RunMetrics*)>>& corruptions) {
  for (size_t i = 0; i < corruptions.size(); ++i) {
    v1::RunMetrics bad = good;
    corruptions[i](&bad);
    std::vector<TrialMetrics> out(1);
    NameTable names;
    EXPECT_TRUE(absl::IsInvalidArgument(DecodeTrials(bad, &names, &out))) << "corruption " << i;
    EXPECT_EQ(out.size(), 1u) << "corruption " << i;
  }
}

TEST(FarmCodecTest, TrialsRoundTripBitExactly) {
  const std::vector<TrialMetrics> in = SomeTrials();
  v1::RunMetrics msg;
  EncodeTrials(in, &msg);
  EXPECT_EQ(msg.scalars_size(), static_cast<int>(TrialScalarFields().size()));
  std::vector<TrialMetrics> out;
  NameTable names;
  ASSERT_TRUE(DecodeTrials(msg, &names, &out).ok());
  EXPECT_EQ(names.size(), 0u);
  ASSERT_EQ(out.size(), in.size());
  for (size_t i = 0; i < in.size(); ++i) {
    EXPECT_EQ(out[i].trial, in[i].trial);
    EXPECT_EQ(out[i].steps, in[i].steps);
    EXPECT_EQ(std::bit_cast<uint64_t>(out[i].reward), std::bit_cast<uint64_t>(in[i].reward));
    EXPECT_EQ(out[i].terminated, in[i].terminated);
    EXPECT_EQ(out[i].condition, in[i].condition);
    ASSERT_EQ(out[i].responsibility.size(), in[i].responsibility.size());
    for (size_t k = 0; k < in[i].responsibility.size(); ++k) {
      EXPECT_EQ(std::bit_cast<uint64_t>(out[i].responsibility[k]),
                std::bit_cast<uint64_t>(in[i].responsibility[k]));
    }
    ASSERT_EQ(out[i].likelihood.size(), in[i].likelihood.size());
  }
  EXPECT_TRUE(std::isnan(out[1].likelihood[0]));
}

TEST(FarmCodecTest, AFinalWindowReductionAndTrialsWithoutModuleRowsRoundTrip) {
  // A run recorded with module_trials NONE (runner/recording.h): no module
  // rows, the final window's reduction on its last trial.
  std::vector<TrialMetrics> in(5);
  for (int t = 1; t <= 5; ++t) {
    in[t - 1].trial = t;
    in[t - 1].steps = 3 * t;
    in[t - 1].condition = t % 4;
  }
  TrialMetrics& last = in.back();
  last.window_first = 5;
  last.window_trials = {0, 1};
  last.window_responsibility = {0.0, 0.1 + 0.2, 0.0, 1.0 / 3.0};
  last.window_likelihood = {0.0, 0.7, 0.0, 2.0 / 3.0};
  v1::RunMetrics msg;
  EncodeTrials(in, &msg);
  std::vector<TrialMetrics> out;
  NameTable names;
  ASSERT_TRUE(DecodeTrials(msg, &names, &out).ok());
  ASSERT_EQ(out.size(), in.size());
  for (size_t i = 0; i < in.size(); ++i) {
    EXPECT_TRUE(out[i].responsibility.empty());
    EXPECT_TRUE(out[i].likelihood.empty());
    EXPECT_EQ(out[i].window_first, in[i].window_first);
    EXPECT_EQ(out[i].window_trials, in[i].window_trials);
    EXPECT_EQ(out[i].window_responsibility, in[i].window_responsibility);  // bit for bit
    EXPECT_EQ(out[i].window_likelihood, in[i].window_likelihood);
  }
  EXPECT_EQ(BufferedBytes(msg), BufferedBytes(out, {}));
  // A window_first that is not an integer does not fit its field.
  v1::RunMetrics bad = msg;
  const int column = static_cast<int>(
      std::find(TrialScalarFields().begin(), TrialScalarFields().end(), "window_first") -
      TrialScalarFields().begin());
  ASSERT_LT(column, bad.scalars_size());
  bad.mutable_scalars(column)->set_values(4, 4.5);
  std::vector<TrialMetrics> refused(1);
  EXPECT_TRUE(absl::IsInvalidArgument(DecodeTrials(bad, &names, &refused)));
  EXPECT_EQ(refused.size(), 1u);
}

std::vector<TrialMetrics> PendulumTrials() {
  std::vector<TrialMetrics> trials;
  for (int t = 1; t <= 3; ++t) {
    TrialMetrics m;
    m.trial = t;
    m.steps = 2000;
    m.reward = -1.5 * t;
    m.responsibility = {0.25, 0.75};
    m.scalars = {{"upright_time", 0.01 * t}, {"sigma", 1.0 / t}};
    m.module_scalars = {{{"a21", -9.8 + t}, {"b", 1.0}}, {{"a21", 9.8 - t}, {"b", 0.5}}};
    if (t == 2) {
      m.trace_columns = {"t", "theta", "torque"};
      m.trace = {0.0, 0.1, -5.0, 0.01, 0.11, 5.0};
    }
    trials.push_back(m);
  }
  return trials;
}

TEST(FarmCodecTest, NamedScalarsAndTracesRoundTrip) {
  const std::vector<TrialMetrics> in = PendulumTrials();
  v1::RunMetrics msg;
  EncodeTrials(in, &msg);
  EXPECT_EQ(msg.named_scalars_size(), 2);
  EXPECT_EQ(msg.named_module_scalars_size(), 2);
  EXPECT_EQ(msg.traces_size(), 1);
  std::vector<TrialMetrics> out;
  NameTable names;
  ASSERT_TRUE(DecodeTrials(msg, &names, &out).ok());
  ASSERT_EQ(out.size(), in.size());
  for (size_t i = 0; i < in.size(); ++i) {
    ASSERT_EQ(out[i].scalars.size(), 2u);
    for (size_t j = 0; j < 2; ++j) {
      EXPECT_STREQ(out[i].scalars[j].name, in[i].scalars[j].name);
      EXPECT_EQ(out[i].scalars[j].value, in[i].scalars[j].value);
    }
    ASSERT_EQ(out[i].module_scalars.size(), 2u);
    for (size_t m = 0; m < 2; ++m) {
      ASSERT_EQ(out[i].module_scalars[m].size(), 2u);
      for (size_t j = 0; j < 2; ++j) {
        EXPECT_STREQ(out[i].module_scalars[m][j].name, in[i].module_scalars[m][j].name);
        EXPECT_EQ(out[i].module_scalars[m][j].value, in[i].module_scalars[m][j].value);
      }
    }
    ASSERT_EQ(out[i].trace_columns.size(), in[i].trace_columns.size());
    for (size_t c = 0; c < in[i].trace_columns.size(); ++c) {
      EXPECT_STREQ(out[i].trace_columns[c], in[i].trace_columns[c]);
    }
    EXPECT_EQ(out[i].trace, in[i].trace);
  }
  // Interned names are stable: the same pointer for the same name.
  EXPECT_EQ(*names.Intern("upright_time"), out[0].scalars[0].name);
  const size_t distinct = names.size();
  ASSERT_TRUE(DecodeTrials(msg, &names, &out).ok());
  EXPECT_EQ(names.size(), distinct);
  EXPECT_EQ(out[in.size()].scalars[0].name, out[0].scalars[0].name);
}

TEST(FarmCodecTest, NameTableRefusesNamesPastItsCapacityAndKeepsItsOwn) {
  NameTable names(3);
  ASSERT_TRUE(names.Intern("a").ok());
  ASSERT_TRUE(names.Intern("b").ok());
  const char* c = *names.Intern("c");
  EXPECT_TRUE(absl::IsResourceExhausted(names.Intern("d").status()));
  EXPECT_EQ(*names.Intern("c"), c);  // known names still resolve
  EXPECT_TRUE(absl::IsInvalidArgument(names.Intern("bad name").status()));
  EXPECT_EQ(names.size(), 3u);
  // Tables are independent: another one is empty.
  NameTable other(3);
  EXPECT_NE(*other.Intern("c"), c);
}

TEST(FarmCodecTest, MessageOverTheNameCapIsResourceExhaustedAndLeavesOutputUnchanged) {
  v1::RunMetrics msg;
  EncodeTrials(PendulumTrials(), &msg);
  NameTable names(static_cast<size_t>(msg.named_scalars_size()));  // no room for module names
  std::vector<TrialMetrics> out(1);
  EXPECT_TRUE(absl::IsResourceExhausted(DecodeTrials(msg, &names, &out)));
  EXPECT_EQ(out.size(), 1u);
}

TEST(FarmCodecTest, RejectsMalformedNamedColumnsAndTraces) {
  v1::RunMetrics good;
  EncodeTrials(PendulumTrials(), &good);
  std::vector<std::function<void(v1::RunMetrics*)>> corruptions = {
      [](v1::RunMetrics* m) { m->mutable_named_scalars(0)->add_values(1); },
      [](v1::RunMetrics* m) { m->mutable_named_scalars(0)->set_name(""); },
      [](v1::RunMetrics* m) { m->mutable_named_scalars(0)->set_name("bad name\n"); },
      [](v1::RunMetrics* m) { m->mutable_named_scalars(0)->set_name(std::string(65, 'x')); },
      [](v1::RunMetrics* m) { m->mutable_named_module_scalars(0)->set_counts(0, 3); },
      [](v1::RunMetrics* m) { m->mutable_named_module_scalars(1)->set_counts(0, 1); },
      [](v1::RunMetrics* m) { m->mutable_traces(0)->set_trial(9); },
      [](v1::RunMetrics* m) { m->mutable_traces(0)->add_values(1); },
      [](v1::RunMetrics* m) { m->mutable_traces(0)->clear_columns(); },
      [](v1::RunMetrics* m) { *m->add_traces() = m->traces(0); },
  };
  ExpectEveryCorruptionRejected(good, corruptions);
}

TEST(FarmCodecTest, SnapshotRoundTrips) {
  const ModuleSnapshot in{10, 2, "value", {1.0 / 3, -0.0, 5e300}};
  v1::Snapshot msg;
  EncodeSnapshot(in, &msg);
  ModuleSnapshot out;
  ASSERT_TRUE(DecodeSnapshot(msg, &out).ok());
  EXPECT_EQ(out.trial, 10);
  EXPECT_EQ(out.module, 2);
  EXPECT_EQ(out.kind, "value");
  EXPECT_EQ(out.values, in.values);
  msg.set_kind("");
  EXPECT_TRUE(absl::IsInvalidArgument(DecodeSnapshot(msg, &out)));
}

TEST(FarmCodecTest, RejectsMalformedColumnsAndLeavesOutputUnchanged) {
  v1::RunMetrics good;
  EncodeTrials(SomeTrials(), &good);
  std::vector<std::function<void(v1::RunMetrics*)>> corruptions = {
      [](v1::RunMetrics* m) { m->set_num_trials(6); },
      [](v1::RunMetrics* m) { m->set_num_trials(-1); },
      [](v1::RunMetrics* m) { m->set_first_trial(0); },
      [](v1::RunMetrics* m) { m->mutable_scalars()->RemoveLast(); },
      [](v1::RunMetrics* m) { m->mutable_scalars(0)->add_values(1); },
      [](v1::RunMetrics* m) { m->mutable_scalars(0)->set_values(0, 1.5); },    // steps not integral
      [](v1::RunMetrics* m) { m->mutable_scalars(2)->set_values(0, 2); },      // terminated not 0/1
      [](v1::RunMetrics* m) { m->mutable_scalars(3)->set_values(0, 1e300); },  // int overflow
      [](v1::RunMetrics* m) { m->mutable_modules(0)->set_counts(0, 7); },
      [](v1::RunMetrics* m) { m->mutable_modules(0)->set_counts(0, 100000); },
      [](v1::RunMetrics* m) { m->mutable_modules()->RemoveLast(); },
  };
  ExpectEveryCorruptionRejected(good, corruptions);
}

TEST(FarmAuthTest, LoopbackAddresses) {
  EXPECT_TRUE(IsLoopbackAddress("127.0.0.1:0"));
  EXPECT_TRUE(IsLoopbackAddress("127.1.2.3:80"));
  EXPECT_TRUE(IsLoopbackAddress("localhost:5"));
  EXPECT_TRUE(IsLoopbackAddress("[::1]:5"));
  EXPECT_FALSE(IsLoopbackAddress("0.0.0.0:5"));
  EXPECT_FALSE(IsLoopbackAddress("[::]:5"));
  EXPECT_FALSE(IsLoopbackAddress("10.0.0.1:5"));
  EXPECT_FALSE(IsLoopbackAddress("127.evil.com:5"));
  EXPECT_FALSE(IsLoopbackAddress(""));
}

TEST(FarmAuthTest, TokenFileIsTrimmedAndValidated) {
  const std::filesystem::path dir = std::filesystem::path(::testing::TempDir()) / "mmrl_auth_test";
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "token").string();
  std::ofstream(path) << "s3cret-token-0123456789\n";
  ASSERT_EQ(chmod(path.c_str(), 0600), 0);
  absl::StatusOr<std::string> token = ReadTokenFile(path);
  ASSERT_TRUE(token.ok()) << token.status();
  EXPECT_EQ(*token, "s3cret-token-0123456789");
  std::ofstream(path) << "two words\n";
  token = ReadTokenFile(path);
  EXPECT_FALSE(token.ok());
  EXPECT_EQ(std::string(token.status().message()).find("two"), std::string::npos);  // not echoed
  std::ofstream(path) << "\n";
  EXPECT_FALSE(ReadTokenFile(path).ok());
  EXPECT_FALSE(ReadTokenFile((dir / "missing").string()).ok());
  std::filesystem::remove_all(dir);
}

TEST(FarmAuthTest, TokenFileNeedsSixteenBytesAndSafePermissions) {
  const std::filesystem::path dir =
      std::filesystem::path(::testing::TempDir()) / "mmrl_auth_perm_test";
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "token").string();
  std::ofstream(path) << "0123456789abcde\n";  // 15 bytes
  ASSERT_EQ(chmod(path.c_str(), 0600), 0);
  absl::StatusOr<std::string> token = ReadTokenFile(path);
  EXPECT_TRUE(absl::IsInvalidArgument(token.status())) << token.status();
  std::ofstream(path) << "0123456789abcdef\n";  // 16 bytes
  std::ostringstream warnings;
  token = ReadTokenFile(path, &warnings);
  ASSERT_TRUE(token.ok()) << token.status();
  EXPECT_EQ(warnings.str(), "");
  // Readable by others: accepted, with a warning that names the file.
  ASSERT_EQ(chmod(path.c_str(), 0644), 0);
  EXPECT_TRUE(ReadTokenFile(path, &warnings).ok());
  EXPECT_NE(warnings.str().find(path), std::string::npos) << warnings.str();
  EXPECT_EQ(warnings.str().find("0123456789abcdef"), std::string::npos);  // not echoed
  // Writable by anyone: refused, saying why.
  ASSERT_EQ(chmod(path.c_str(), 0602), 0);
  token = ReadTokenFile(path);
  EXPECT_TRUE(absl::IsInvalidArgument(token.status())) << token.status();
  EXPECT_NE(std::string(token.status().message()).find("world-writable"), std::string::npos);
  std::filesystem::remove_all(dir);
}

TEST(FarmAuthTest, WarnsWhenATokenTravelsInPlaintextOffLoopback) {
  std::ostringstream w;
  WarnIfPlaintextToken("", /*tls=*/false, "10.0.0.1:7070", "mmrl", w);
  WarnIfPlaintextToken("s3cret-0123456789", /*tls=*/true, "10.0.0.1:7070", "mmrl", w);
  WarnIfPlaintextToken("s3cret-0123456789", /*tls=*/false, "127.0.0.1:7070", "mmrl", w);
  EXPECT_EQ(w.str(), "");
  WarnIfPlaintextToken("s3cret-0123456789", /*tls=*/false, "10.0.0.1:7070", "mmrl", w);
  EXPECT_NE(w.str().find("10.0.0.1:7070"), std::string::npos) << w.str();
  EXPECT_EQ(w.str().find("s3cret"), std::string::npos);  // the token itself is not printed
}

}  // namespace
}  // namespace mmrl::farm
