// runner/sweep_growth.h: which resubmissions extend a stored sweep.
#include "runner/sweep_growth.h"

#include <string>

#include <gtest/gtest.h>

#include "runner/sweep.h"

namespace mmrl::runner {
namespace {

constexpr char kBase[] = R"({"name": "g", "description": "d", "studies": [{
  "experiment": "hunting", "set": {"eta": 0.1},
  "agents": [{"agent": "mmrl", "grid": [{"key": "sigma", "values": [1, 2]}]}],
  "grid": [{"key": "gamma", "values": [0.9]}], "seeds": 3, "trials": 10}]})";

v1::Sweep Parse(const std::string& json) {
  absl::StatusOr<v1::Sweep> s = ParseSweepJson(json);
  EXPECT_TRUE(s.ok()) << s.status();
  return s.ok() ? *s : v1::Sweep();
}

std::string Replaced(std::string s, const std::string& from, const std::string& to) {
  const size_t at = s.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  return s.replace(at, from.size(), to);
}

std::string Error(const std::string& now) { return SweepGrowthError(Parse(kBase), Parse(now)); }

TEST(SweepGrowthTest, MoreSeedsValuesAgentsOrStudiesExtendASweep) {
  EXPECT_EQ(Error(kBase), "");
  EXPECT_EQ(Error(Replaced(kBase, "\"seeds\": 3", "\"seeds\": 5")), "");
  EXPECT_EQ(Error(Replaced(kBase, "[1, 2]", "[1, 2, 4]")), "");
  EXPECT_EQ(Error(Replaced(kBase, "[0.9]", "[0.9, 0.99]")), "");
  EXPECT_EQ(Error(Replaced(kBase, "\"values\": [1, 2]}]}]",
                           "\"values\": [1, 2]}]}, "
                           "{\"agent\": \"flat-q\"}]")),
            "");
  EXPECT_EQ(Error(Replaced(kBase, "\"trials\": 10}]",
                           "\"trials\": 10}, {\"experiment\": "
                           "\"hunting\", \"agents\": [{\"agent\": "
                           "\"cql\"}], \"seeds\": 2, \"trials\": 5}]")),
            "");
}

TEST(SweepGrowthTest, AnyOtherChangeIsNamedByItsField) {
  EXPECT_EQ(Error(Replaced(kBase, "\"seeds\": 3", "\"seeds\": 2")),
            "studies[0].seeds: 3 -> 2 (seeds can only be added)");
  EXPECT_EQ(Error(Replaced(kBase, "\"trials\": 10", "\"trials\": 20")),
            "studies[0].trials: 10 -> 20");
  const std::string first_seed =
      Error(Replaced(kBase, "\"seeds\": 3", "\"seeds\": 3, \"first_seed\": 11"));
  EXPECT_EQ(first_seed, "studies[0].first_seed: 11 (added)");
  EXPECT_NE(Error(Replaced(kBase, "\"d\"", "\"e\"")).find("description"), std::string::npos);
  EXPECT_NE(Error(Replaced(kBase, "{\"eta\": 0.1}", "{\"eta\": 0.2}")).find("studies[0].set"),
            std::string::npos);
  EXPECT_EQ(Error(Replaced(kBase, "[1, 2]", "[1, 3]")),
            "studies[0].agents[0].grid[0].values[1] changed (values can only be appended)");
  EXPECT_EQ(Error(Replaced(kBase, "[1, 2]", "[1]")),
            "studies[0].agents[0].grid[0].values: a value was removed");
  EXPECT_NE(Error(Replaced(kBase, "\"values\": [0.9]}]",
                           "\"values\": [0.9]}, {\"key\": \"beta\", \"values\": [1]}]"))
                .find("studies[0].grid: 1 axes -> 2"),
            std::string::npos);
  EXPECT_NE(Error(Replaced(kBase, "\"agent\": \"mmrl\"", "\"agent\": \"cql\""))
                .find("studies[0].agents[0].agent"),
            std::string::npos);
  v1::Sweep two = Parse(kBase);
  *two.add_studies() = two.studies(0);
  EXPECT_EQ(SweepGrowthError(two, Parse(kBase)), "studies: a study was removed");
}

}  // namespace
}  // namespace mmrl::runner
