// Pins the stored form of every run configuration: runner::ToJson of the
// resolved RunSpec (the runs.config column) must stay byte-identical for every
// registered (experiment, agent), for the mlqc presets, for enum and
// cross-field overrides, and for every run of every sweep file in sweeps/. A
// change here means that stored runs would no longer be re-created exactly.
//
// The golden file is tests/runner/testdata/resolved_configs.golden. After an
// intended change of a default, regenerate it with
//   MMRL_UPDATE_GOLDEN=1 build/bin/farm_tests --gtest_filter='ResolvedConfigGolden*'
// and review the diff.
#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "google/protobuf/util/message_differencer.h"
#include "runner/config.h"
#include "runner/sweep.h"

namespace mmrl::runner {
namespace {

const std::string kGoldenPath =
    std::string(MMRL_SOURCE_DIR) + "/tests/runner/testdata/resolved_configs.golden";

struct Case {
  std::string experiment, agent;
  std::vector<std::pair<std::string, std::string>> overrides;
};

// Beyond each pair's defaults: the presets (which also pick the env's control
// cost), enum-valued fields, and a user value that beats a preset.
const Case kExtraCases[] = {
    {"hunting", "mmrl", {{"catch_rule", "hunter_first"}, {"start_rule", "any_cell"}}},
    {"hunting", "cql", {{"sigma", "0.3"}, {"modules", "6"}, {"max_steps", "50"}}},
    {"pendulum", "mlqc", {{"preset", "b0"}}},
    {"pendulum", "mlqc", {{"preset", "b2"}}},
    {"pendulum", "mlqc", {{"preset", "paper"}}},
    {"pendulum", "mlqc", {{"preset", "paper"}, {"control_cost", "0.2"}, {"modules", "4"}}},
    {"pendulum", "mlqc", {{"dyn_rule", "rls_forget"}, {"error_filter", "literal"}}},
    {"pendulum",
     "actor-critic",
     {{"start_rule", "fixed"}, {"observed_derivative", "finite_difference"}}},
};

std::string CaseName(const Case& c) {
  std::string name = c.experiment + "/" + c.agent;
  if (c.overrides.empty()) return name + " default";
  for (size_t i = 0; i < c.overrides.size(); ++i) {
    name += (i == 0 ? " " : ",") + c.overrides[i].first + "=" + c.overrides[i].second;
  }
  return name;
}

std::string ResolvedJson(const Case& c) {
  absl::StatusOr<v1::RunSpec> spec = NewRunSpec(c.experiment, c.agent);
  EXPECT_TRUE(spec.ok()) << spec.status();
  if (!spec.ok()) return "";
  spec->set_seed(3);
  spec->set_trials(10);
  for (const auto& [key, value] : c.overrides) {
    const absl::Status s = ApplyOverride(&*spec, key, value);
    EXPECT_TRUE(s.ok()) << CaseName(c) << ": " << s;
  }
  const absl::Status s = Resolve(&*spec);
  EXPECT_TRUE(s.ok()) << CaseName(c) << ": " << s;
  return ToJson(*spec);
}

// FNV-1a, 64 bits: a stable digest of a sweep's concatenated configs.
uint64_t Fnv1a(const std::string& s, uint64_t h = 0xcbf29ce484222325ULL) {
  for (unsigned char c : s) {
    h ^= c;
    h *= 0x100000001b3ULL;
  }
  return h;
}

// sweeps/*.json and sweeps/search/*.json, sorted.
std::vector<std::filesystem::path> ShippedSweepFiles() {
  std::vector<std::filesystem::path> files;
  for (const char* dir : {"/sweeps", "/sweeps/search"}) {
    for (const auto& entry :
         std::filesystem::directory_iterator(std::string(MMRL_SOURCE_DIR) + dir)) {
      if (entry.path().extension() == ".json") files.push_back(entry.path());
    }
  }
  std::sort(files.begin(), files.end());
  return files;
}

// name -> value, in a stable order.
std::map<std::string, std::string> Current() {
  std::map<std::string, std::string> out;
  for (const std::string& experiment : KnownExperiments()) {
    for (const std::string& agent : KnownAgents(experiment)) {
      const Case c{experiment, agent, {}};
      out[CaseName(c)] = ResolvedJson(c);
    }
  }
  for (const Case& c : kExtraCases) out[CaseName(c)] = ResolvedJson(c);
  for (const std::filesystem::path& file : ShippedSweepFiles()) {
    absl::StatusOr<v1::Sweep> sweep = ReadSweepFile(file.string());
    EXPECT_TRUE(sweep.ok()) << sweep.status();
    if (!sweep.ok()) continue;
    absl::StatusOr<std::vector<ExpandedRun>> runs = ExpandSweep(*sweep);
    EXPECT_TRUE(runs.ok()) << runs.status();
    if (!runs.ok()) continue;
    uint64_t h = Fnv1a("");
    for (const ExpandedRun& r : *runs) h = Fnv1a(r.run_key + "\n" + ToJson(r.spec) + "\n", h);
    char digest[64];
    std::snprintf(digest, sizeof digest, "%zu runs, fnv1a %016llx", runs->size(),
                  static_cast<unsigned long long>(h));
    out["sweep " + file.parent_path().filename().string() + "/" + file.filename().string()] =
        digest;
  }
  return out;
}

std::map<std::string, std::string> ReadGolden() {
  std::map<std::string, std::string> out;
  std::ifstream in(kGoldenPath);
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    const size_t tab = line.find('\t');
    if (tab == std::string::npos) continue;
    out[line.substr(0, tab)] = line.substr(tab + 1);
  }
  return out;
}

// A run's stored configuration parses back to the specification it was
// printed from, for every run of every shipped sweep: what lets run-sweep's
// claims decisions take a planned run's spec for its stored JSON without
// parsing it (claims::DecisionCache::Prime).
TEST(ResolvedConfigGoldenTest, EveryShippedRunsConfigParsesBackToItsSpec) {
  size_t checked = 0;
  for (const std::filesystem::path& file : ShippedSweepFiles()) {
    absl::StatusOr<v1::Sweep> sweep = ReadSweepFile(file.string());
    ASSERT_TRUE(sweep.ok()) << sweep.status();
    absl::StatusOr<std::vector<ExpandedRun>> runs = ExpandSweep(*sweep);
    ASSERT_TRUE(runs.ok()) << runs.status();
    for (const ExpandedRun& r : *runs) {
      absl::StatusOr<v1::RunSpec> back = FromJson(ToJson(r.spec));
      ASSERT_TRUE(back.ok()) << back.status();
      EXPECT_TRUE(google::protobuf::util::MessageDifferencer::Equals(*back, r.spec))
          << file << ": " << r.run_key;
      ++checked;
    }
  }
  EXPECT_GT(checked, 1000u);
}

TEST(ResolvedConfigGoldenTest, StoredConfigsAreByteIdentical) {
  const std::map<std::string, std::string> now = Current();
  if (const char* update = std::getenv("MMRL_UPDATE_GOLDEN"); update && *update == '1') {
    std::ofstream out(kGoldenPath);
    out << "# runner::ToJson of resolved RunSpecs and digests of every sweep's resolved runs;\n"
           "# generated by tests/runner/resolved_config_golden_test.cc (see there).\n";
    for (const auto& [name, value] : now) out << name << '\t' << value << '\n';
    GTEST_SKIP() << "wrote " << kGoldenPath;
  }
  const std::map<std::string, std::string> golden = ReadGolden();
  ASSERT_FALSE(golden.empty()) << "no golden file at " << kGoldenPath;
  for (const auto& [name, value] : golden) {
    auto it = now.find(name);
    if (it == now.end()) {
      ADD_FAILURE() << "golden case '" << name << "' is no longer produced";
      continue;
    }
    EXPECT_EQ(it->second, value) << name;
  }
  for (const auto& [name, value] : now) {
    EXPECT_TRUE(golden.count(name))
        << "no golden for '" << name << "': regenerate (see the test's header) and review";
  }
}

}  // namespace
}  // namespace mmrl::runner
