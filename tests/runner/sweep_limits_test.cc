// What a sweep (or any JSON the runner parses) may make us compute before it
// is refused: nesting depth (runner/json_depth.h, checked before protobuf
// parses) and runs per sweep (counted from the axis sizes before any run is
// built). And that the paper's own sweeps pass both.
#include <filesystem>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"

#include "runner/config.h"
#include "runner/json_depth.h"
#include "runner/sweep.h"

namespace mmrl::runner {
namespace {

std::string Nested(int depth, char open = '[', char close = ']') {
  return absl::StrCat(std::string(depth, open), std::string(depth, close));
}

TEST(JsonDepthTest, RefusesNestingPastTheLimitNamingDepthAndOffset) {
  EXPECT_TRUE(CheckJsonDepth(Nested(kMaxJsonDepth)).ok());
  const absl::Status s = CheckJsonDepth(Nested(kMaxJsonDepth + 1));
  EXPECT_TRUE(absl::IsInvalidArgument(s)) << s;
  // The first bracket past the limit is byte kMaxJsonDepth (0-based).
  EXPECT_NE(s.message().find("nested deeper than 32 at byte offset 32"), std::string::npos) << s;
  // Objects count as arrays do, and mixed; the offset is the bracket's.
  const std::string mixed = R"({"a": [{"b": [[)";
  const absl::Status m = CheckJsonDepth(mixed, 4);
  EXPECT_TRUE(absl::IsInvalidArgument(m));
  EXPECT_NE(m.message().find("at byte offset 14"), std::string::npos) << m;
  EXPECT_TRUE(CheckJsonDepth(mixed, 5).ok());
  // Depth, not count: many shallow brackets side by side are fine.
  std::string wide = "[";
  for (int i = 0; i < 10000; ++i) wide += "[[]],";
  wide += "[]]";
  EXPECT_TRUE(CheckJsonDepth(wide, 3).ok());
}

TEST(JsonDepthTest, BracketsInsideStringsAreNotCounted) {
  const std::string deep(1000, '[');
  EXPECT_TRUE(CheckJsonDepth(R"({"name": ")" + deep + R"("})", 2).ok());
  // An escaped quote does not end the string; an escaped backslash does not
  // escape the closing quote.
  EXPECT_TRUE(CheckJsonDepth(R"({"a": "x\")" + deep + R"("})", 2).ok());
  const absl::Status s = CheckJsonDepth(R"({"a": "x\\", "b": [[[]]]})", 2);
  EXPECT_TRUE(absl::IsInvalidArgument(s)) << "the string ended at x\\\\\"";
  // Brackets after a string count again.
  EXPECT_FALSE(CheckJsonDepth(R"(["]", [[]]])", 2).ok());
}

TEST(JsonDepthTest, DeepSweepAndRunConfigurationAreRefusedBeforeParsing) {
  // Arrays nested 20 000 deep in a grid's values (google.protobuf.Value, which
  // protobuf parses recursively) took it 13-32 s to refuse; now one linear scan.
  const std::string in_values = absl::StrCat(
      R"({"name": "d", "studies": [{"experiment": "hunting", "agents": [{"agent": "flat-q"}],)",
      R"( "seeds": 1, "trials": 5, "grid": [{"key": "gamma", "values": )", Nested(20000), "}]}]}");
  for (const std::string& json :
       {in_values, absl::StrCat(R"({"name": "d", "studies": )", Nested(20000), "}"),
        Nested(30000, '{', '}')}) {
    absl::StatusOr<v1::Sweep> sweep = ParseSweepJson(json);
    ASSERT_FALSE(sweep.ok());
    EXPECT_TRUE(absl::IsInvalidArgument(sweep.status()));
    EXPECT_NE(sweep.status().message().find("nested deeper than 32"), std::string::npos)
        << sweep.status();
  }
  absl::StatusOr<v1::RunSpec> spec =
      FromJson(R"({"experiment": "hunting", "hunting": )" + Nested(20000, '{', '}') + "}");
  ASSERT_FALSE(spec.ok());
  EXPECT_NE(spec.status().message().find("nested deeper than 32"), std::string::npos)
      << spec.status();
}

// `axes` axes of `values` values each (the keys are not looked at before the
// count refuses the sweep).
std::string Grid(int axes, int values) {
  std::vector<std::string> grid;
  for (int a = 0; a < axes; ++a) {
    std::vector<int> v;
    for (int i = 0; i < values; ++i) v.push_back(i);
    grid.push_back(
        absl::StrCat(R"({"key": "k)", a, R"(", "values": [)", absl::StrJoin(v, ","), "]}"));
  }
  return absl::StrJoin(grid, ",");
}

TEST(SweepLimitsTest, RunsAreCountedFromAxisSizesAndRefusedPastTheLimit) {
  // 10^9 runs: nine axes of ten values.
  absl::StatusOr<v1::Sweep> huge = ParseSweepJson(
      R"({"name": "huge", "studies": [{"experiment": "hunting", "agents": [{"agent": "flat-q"}],
          "seeds": 1, "trials": 5, "grid": [)" +
      Grid(9, 10) + "]}]}");
  ASSERT_TRUE(huge.ok()) << huge.status();
  EXPECT_EQ(CountSweepRuns(*huge), 1000000000u);
  absl::StatusOr<std::vector<ExpandedRun>> runs = ExpandSweep(*huge);
  ASSERT_FALSE(runs.ok());
  EXPECT_TRUE(absl::IsInvalidArgument(runs.status()));
  EXPECT_NE(runs.status().message().find("expands to 1000000000 runs; the limit is 10000"),
            std::string::npos)
      << runs.status();
  EXPECT_NE(runs.status().message().find("--max-runs-per-sweep"), std::string::npos);

  // Two studies, three arms, grids on study and arm, seeds: the count is the
  // expansion's size, and exactly the limit is accepted.
  absl::StatusOr<v1::Sweep> sweep = ParseSweepJson(R"({"name": "n", "studies": [
      {"experiment": "hunting", "seeds": 3, "trials": 5,
       "grid": [{"key": "gamma", "values": [0.8, 0.9]}],
       "agents": [{"agent": "flat-q"},
                  {"agent": "mmrl", "grid": [{"key": "eta_f", "values": [0.1, 0.2, 0.3]}]}]},
      {"experiment": "hunting", "seeds": 2, "trials": 5, "agents": [{"agent": "cql"}]}]})");
  ASSERT_TRUE(sweep.ok()) << sweep.status();
  const uint64_t n = 3 * 2 * (1 + 3) + 2;
  EXPECT_EQ(CountSweepRuns(*sweep), n);
  runs = ExpandSweep(*sweep, n);
  ASSERT_TRUE(runs.ok()) << runs.status();
  EXPECT_EQ(runs->size(), n);
  runs = ExpandSweep(*sweep, n - 1);
  ASSERT_FALSE(runs.ok());
  EXPECT_NE(runs.status().message().find("expands to 26 runs; the limit is 25"), std::string::npos)
      << runs.status();
}

TEST(SweepLimitsTest, CountSaturatesInsteadOfOverflowing) {
  // 2^64 would wrap to a small number: 16 axes of 16 values, times seeds.
  v1::Sweep sweep;
  sweep.set_name("wrap");
  v1::Study* study = sweep.add_studies();
  study->set_experiment("hunting");
  study->mutable_seeds()->set_number_value(100000);
  study->add_agents()->set_agent("flat-q");
  for (int a = 0; a < 16; ++a) {
    v1::Axis* axis = study->add_grid();
    axis->set_key(absl::StrCat("k", a));
    for (int i = 0; i < 16; ++i) axis->add_values()->set_number_value(i);
  }
  EXPECT_EQ(CountSweepRuns(sweep), UINT64_MAX);
  study->set_trials(5);
  absl::StatusOr<std::vector<ExpandedRun>> runs = ExpandSweep(sweep, kMaxRunsPerSweep);
  ASSERT_FALSE(runs.ok());
  EXPECT_NE(runs.status().message().find("more than 2^64"), std::string::npos) << runs.status();
}

TEST(SweepLimitsTest, ThePapersSweepsPassBothLimitsAtTheirDefaults) {
  size_t files = 0, largest = 0;
  for (const std::string dir : {"/sweeps", "/sweeps/search"}) {
    for (const auto& entry :
         std::filesystem::directory_iterator(std::string(MMRL_SOURCE_DIR) + dir)) {
      if (entry.path().extension() != ".json") continue;
      ++files;
      absl::StatusOr<v1::Sweep> sweep = ReadSweepFile(entry.path().string());
      ASSERT_TRUE(sweep.ok()) << sweep.status();
      absl::StatusOr<std::vector<ExpandedRun>> runs = ExpandSweep(*sweep);
      ASSERT_TRUE(runs.ok()) << entry.path() << ": " << runs.status();
      EXPECT_EQ(CountSweepRuns(*sweep), runs->size()) << entry.path();
      largest = std::max(largest, runs->size());
    }
  }
  EXPECT_GE(files, 16u);
  // The default is about ten times the largest (sweeps/search/mlqc2.json).
  EXPECT_LE(largest * 10, kDefaultMaxRunsPerSweep);
}

}  // namespace
}  // namespace mmrl::runner
