// Experiment tests: the paper's discrete claims (Section 4, Figures 2 and 3)
// checked against SPEC section 8's bands on the shipped sweep files. These run
// whole sweeps (about a second in Release), so they carry the label
// "experiment" and are kept out of the sanitizer run.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <map>
#include <numeric>

#include <gtest/gtest.h>

#include "checks/spec8.h"
#include "core/hunting/hunting_env.h"
#include "core/hunting/optimum.h"
#include "core/hunting/specialisation.h"
#include "tests/experiments/sweep_runs.h"

namespace mmrl {
namespace {

using hunting::kNumPreyKinds;

using exptest::RunSweepFile;
using exptest::SweepRuns;

// The mean steps over trials first..last: from the trials, or from the
// epochs of a run recorded as epochs (sweeps/figure2.json: 200-trial epochs,
// exact over whole ones).
double MeanSteps(const RunResult& run, int first, int last) {
  double sum = 0;
  if (!run.epochs.empty()) {
    for (const TrialEpoch& e : run.epochs) {
      if (e.first_trial >= first && e.last_trial <= last) sum += static_cast<double>(e.steps);
    }
  } else {
    for (int t = first; t <= last; ++t) sum += run.trials[t - 1].steps;
  }
  return sum / (last - first + 1);
}

// The specialisation over a run's final fifth, from the reduction its last
// trial carries (runner/recording.h: the paper's hunting sweeps keep few or no
// module rows, and every figure reads this reduction; it is MeasureSpecialisation's
// matrix, bit for bit).
hunting::Specialisation FinalWindowSpecialisation(const std::vector<TrialMetrics>& trials) {
  const TrialMetrics& last = trials.back();
  const int T = last.trial;
  EXPECT_EQ(last.window_first, T - std::max(1, T / 5) + 1);
  const size_t C = last.window_trials.size();
  EXPECT_EQ(C, static_cast<size_t>(kNumPreyKinds));
  std::vector<std::array<double, kNumPreyKinds>> likelihood;
  if (C != static_cast<size_t>(kNumPreyKinds)) return hunting::SpecialisationOf(likelihood);
  likelihood.resize(last.window_likelihood.size() / C);
  for (size_t i = 0; i < likelihood.size(); ++i) {
    for (size_t c = 0; c < C; ++c) {
      likelihood[i][c] = last.window_trials[c] > 0 ? last.window_likelihood[i * C + c] : 0.0;
    }
  }
  return hunting::SpecialisationOf(std::move(likelihood));
}

TEST(HuntingFiguresTest, Figure2BandsAndSpecialisation) {
  const SweepRuns sweep = RunSweepFile("figure2.json");
  std::map<std::string, std::vector<double>> final_steps;  // F_k: trials 4001-5000
  std::vector<double> mmrl_epoch2;
  int specialised = 0, specialised_at_09 = 0, mmrl_runs = 0;
  double min_own_fit = 1;
  for (size_t i = 0; i < sweep.runs.size(); ++i) {
    const std::string& agent = sweep.runs[i].spec.agent();
    const RunResult& run = sweep.results[i];
    const auto& trials = run.trials;
    ASSERT_EQ(trials.back().trial, 5000);
    final_steps[agent].push_back(MeanSteps(run, 4001, 5000));
    if (agent == "mmrl") {
      ++mmrl_runs;
      mmrl_epoch2.push_back(MeanSteps(run, 201, 400));
      const hunting::Specialisation s = FinalWindowSpecialisation(trials);
      std::printf("mmrl seed %llu: one-to-one %s, own-kind likelihood min %.3f\n",
                  static_cast<unsigned long long>(sweep.runs[i].spec.seed()),
                  s.one_to_one ? "yes" : "no", s.min_own_likelihood);
      if (s.one_to_one) {
        ++specialised;
        specialised_at_09 += s.min_own_likelihood >= 0.9;
        min_own_fit = std::min(min_own_fit, s.min_own_likelihood);
      }
    }
  }
  auto mean = [](const std::vector<double>& v) {
    return std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size());
  };
  const double f_flat = mean(final_steps["flat-q"]);
  const double f_cql = mean(final_steps["cql"]);
  const double f_mmrl = mean(final_steps["mmrl"]);
  const double optimum = hunting::ComputeOptimum(hunting::HuntingOptions{}).expected_steps;
  std::printf(
      "Figure 2 (trials 4001-5000, mean over %zu seeds): flat-q %.3f, cql %.3f, mmrl %.3f, "
      "optimum %.4f; mmrl epoch 2 %.3f; one-to-one specialisation %d/%d (lowest own-kind "
      "likelihood among them %.3f; %d with every module >= 0.9)\n",
      final_steps["mmrl"].size(), f_flat, f_cql, f_mmrl, optimum, mean(mmrl_epoch2), specialised,
      mmrl_runs, min_own_fit, specialised_at_09);

  ASSERT_EQ(mmrl_runs, 10);
  // SPEC 8, Figure 2 bands.
  EXPECT_GE(f_mmrl, optimum);
  EXPECT_LE(f_mmrl, 6.0);
  EXPECT_LE(mean(mmrl_epoch2), 10.0) << "MMRL learns fast: epoch 2 (trials 201-400)";
  EXPECT_GE(f_flat, 2 * f_mmrl) << "flat Q stays far from the optimum";
  EXPECT_GE(f_cql, 2 * f_mmrl) << "CQ-L stays far from the optimum";
  EXPECT_GE(f_cql / f_flat, 0.5) << "CQ-L is not significantly better than flat Q";
  EXPECT_LE(f_cql / f_flat, 1.5);
  // SPEC 8 specialisation: the modules map one-to-one onto the four prey kinds
  // in at least 8 of 10 runs. The likelihood threshold is reported, not
  // asserted (see core/hunting/specialisation.h).
  EXPECT_GE(specialised, 8);
}

// The paper's Figure 3 shows one run: seed 1 of the sweep's ten.
TEST(HuntingFiguresTest, Figure3ModulesMatchTheirPreyKind) {
  const SweepRuns sweep = RunSweepFile("figure3.json");
  ASSERT_EQ(sweep.runs.size(), 10u);
  size_t first = 0;
  while (first < sweep.runs.size() && sweep.runs[first].spec.seed() != 1) ++first;
  ASSERT_LT(first, sweep.runs.size());
  const RunResult& run = sweep.results[first];
  ASSERT_EQ(run.trials.size(), 10000u);
  // Over the final fifth (trials 8001-10000), as the report and the fig3 checks.
  const hunting::Specialisation s = FinalWindowSpecialisation(run.trials);
  ASSERT_TRUE(s.one_to_one) << "the 4 modules do not map one-to-one onto the prey kinds";
  int checked = 0;
  for (const ModuleSnapshot& snap : run.snapshots) {
    if (snap.trial != 10000) continue;
    const int kind = s.kind_of_module[snap.module];
    if (snap.kind == "prediction") {
      // Figure 3b: F_i(.| (2,1), stay) peaks at (2,1) + p_i (checks/spec8.h).
      const checks::PredictionPeak peak = checks::CheckPredictionMap(kind, snap.values);
      std::printf("module %d (%s): prediction peak %.3f at cell %d\n", snap.module,
                  hunting::kPreyNames[kind], peak.mass, peak.cell);
      EXPECT_TRUE(peak.at_expected) << "module " << snap.module << ": peak at cell " << peak.cell;
      ++checked;
    }
    if (snap.kind == "value") {
      // Figure 3a: V_i is highest where module i's prey is caught in one step,
      // the five cells -p_i + h.
      const checks::ValueTop5 top = checks::CheckValueMap(kind, snap.values);
      std::printf("module %d (%s): %d of its 5 highest-value cells are one-step catches\n",
                  snap.module, hunting::kPreyNames[kind], top.one_step);
      EXPECT_TRUE(top.top1_one_step)
          << "module " << snap.module << ": the highest value is not a one-step catch";
      EXPECT_GE(top.one_step, 4) << "module " << snap.module;
      ++checked;
    }
  }
  EXPECT_EQ(checked, 8);
  // Across the ten seeds (the report's "across the seeds" rows): the modules'
  // prediction maps peak at their own kind's cell in most modules (36 of 40
  // measured), though few with probability >= 0.9 (12 of 40).
  int modules = 0, at_expected = 0;
  for (const RunResult& r : sweep.results) {
    const hunting::Specialisation sp = FinalWindowSpecialisation(r.trials);
    ASSERT_EQ(sp.kind_of_module.size(), 4u);
    for (const ModuleSnapshot& snap : r.snapshots) {
      if (snap.trial != 10000 || snap.kind != "prediction") continue;
      ++modules;
      at_expected +=
          checks::CheckPredictionMap(sp.kind_of_module[snap.module], snap.values).at_expected;
    }
  }
  EXPECT_EQ(modules, 40);
  EXPECT_GE(at_expected, 32) << at_expected << " of " << modules;
}

}  // namespace
}  // namespace mmrl
