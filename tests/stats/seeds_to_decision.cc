// Seeds to decision: how many seeds a claim needs before its anytime-valid
// verdict is reached, for typical cases of this project (issue 12). Not a
// test (no assertion): an example that prints a table, for the report and
// for choosing a study's {min, max} seeds.
//
//   build/bin/stats_seeds_to_decision [--streams N] [--max-seeds N]
//
// Each case simulates N independent sweeps (fixed seeds: core/util/rng.h)
// and adds one seed at a time, up to --max-seeds, evaluating the claim after
// every seed; it prints the median and 90th percentile of the seeds at which
// the verdict was reached, the share decided by 10, 30 and max seeds, and
// the share of each verdict.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <string>
#include <vector>

#include "stats/bernoulli_cs.h"
#include "stats/decisions.h"
#include "tests/stats/sim.h"

namespace mmrl::stats {
namespace {

struct Row {
  std::string name;
  std::vector<int> seeds;  // per sweep: seeds at decision (max + 1 if undecided)
  int held = 0, not_held = 0, undecided = 0;
};

// draw(rng, a, b): one seed's value(s); b unused for one-arm claims.
using Draw = std::function<void(Rng&, double*, double*)>;

Row Simulate(const std::string& name, const Claim& claim, const Draw& draw, int streams,
             int max_seeds, uint64_t case_seed) {
  Row row{name, {}};
  const bool two_arm = claim.method == Method::kSign || claim.method == Method::kMeanDifference;
  for (int s = 0; s < streams; ++s) {
    Rng rng = testing::StreamRng(100, case_seed, s);
    ClaimTracker tracker = *ClaimTracker::Create(claim);
    Verdict v = Verdict::kUndecided;
    int n = 0;
    while (n < max_seeds && v == Verdict::kUndecided) {
      double a = 0, b = 0;
      draw(rng, &a, &b);
      const absl::Status st = two_arm ? tracker.AddPair(a, b) : tracker.Add(a);
      if (!st.ok()) {
        std::fprintf(stderr, "%s\n", std::string(st.message()).c_str());
        std::exit(1);
      }
      ++n;
      v = tracker.Evaluate().verdict;
    }
    row.seeds.push_back(v == Verdict::kUndecided ? max_seeds + 1 : n);
    (v == Verdict::kHeld ? row.held : v == Verdict::kDidNotHold ? row.not_held : row.undecided)++;
  }
  return row;
}

// The same for a bare Bernoulli CS with a chosen prior (claim rate >= p0).
Row SimulatePrior(const std::string& name, double p, double p0, BetaPrior prior, int streams,
                  int max_seeds, uint64_t case_seed) {
  Row row{name, {}};
  for (int s = 0; s < streams; ++s) {
    Rng rng = testing::StreamRng(100, case_seed, s);
    BernoulliCs cs(testing::kAlpha, {p0}, prior);
    int n = 0;
    Verdict v = Verdict::kUndecided;
    while (n < max_seeds && v == Verdict::kUndecided) {
      cs.Add(testing::Bernoulli(rng, p));
      ++n;
      if (cs.PValueBelow(p0) <= testing::kAlpha) v = Verdict::kHeld;
      if (cs.PValueAbove(p0) <= testing::kAlpha) v = Verdict::kDidNotHold;
    }
    row.seeds.push_back(v == Verdict::kUndecided ? max_seeds + 1 : n);
    (v == Verdict::kHeld ? row.held : v == Verdict::kDidNotHold ? row.not_held : row.undecided)++;
  }
  return row;
}

void Print(const Row& r, int max_seeds) {
  std::vector<int> s = r.seeds;
  std::sort(s.begin(), s.end());
  const auto q = [&](double f) { return s[static_cast<size_t>(f * (s.size() - 1))]; };
  const auto share = [&](int k) {
    return 100.0 *
           static_cast<double>(std::count_if(s.begin(), s.end(), [&](int x) { return x <= k; })) /
           static_cast<double>(s.size());
  };
  const auto fmt = [&](int x) { return x > max_seeds ? std::string(">max") : std::to_string(x); };
  const double n = static_cast<double>(s.size());
  std::printf("| %-52s | %6s | %6s | %5.1f%% | %5.1f%% | %5.1f%% | %5.1f%% | %5.1f%% | %5.1f%% |\n",
              r.name.c_str(), fmt(q(0.5)).c_str(), fmt(q(0.9)).c_str(), share(10), share(30),
              share(max_seeds), 100 * r.held / n, 100 * r.not_held / n, 100 * r.undecided / n);
}

// What a report or a scheduler pays per claim: one batch evaluation of 200
// seeds (EvaluateClaim, in seed order), against the plain sample mean of the
// same values as the baseline. Medians of 51 repetitions.
void PrintCosts() {
  constexpr int kSeeds = 200, kRepeats = 51;
  Rng rng(7);
  std::vector<double> rate, bounded, a, b;
  for (int i = 0; i < kSeeds; ++i) {
    rate.push_back(testing::Bernoulli(rng, 0.8));
    bounded.push_back(testing::Beta(rng, 6, 2));
    a.push_back(testing::Beta(rng, 3, 2));
    b.push_back(testing::Beta(rng, 2, 3));
  }
  const auto time = [&](const std::function<double()>& f) {
    std::vector<double> us;
    double sink = 0;
    for (int r = 0; r < kRepeats; ++r) {
      const auto t0 = std::chrono::steady_clock::now();
      sink += f();
      us.push_back(
          std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count());
    }
    std::sort(us.begin(), us.end());
    if (sink == 12345.678) std::printf(" ");  // keep f's result alive
    return us[us.size() / 2];
  };
  const auto evaluate = [](const Claim& c, const std::vector<double>& x,
                           const std::vector<double>& y) {
    return [c, &x, &y] { return EvaluateClaim(c, x, y)->interval.lo; };
  };
  const double baseline = time([&] {
    double sum = 0;
    for (double x : bounded) sum += x;
    return sum / kSeeds;
  });
  std::printf(
      "\nCost of one claim over %d seeds (median of %d; baseline: the sample mean, %.2f us):"
      "\n\n",
      kSeeds, kRepeats, baseline);
  const std::vector<double> none;
  const std::pair<const char*, std::function<double()>> rows[] = {
      {"rate >= 0.7 (beta-binomial mixture)",
       evaluate({.relation = Relation::kAtLeast, .method = Method::kRate, .threshold = 0.7}, rate,
                none)},
      {"mean >= 0.6 (betting, grid 1000)",
       evaluate({.relation = Relation::kAtLeast, .method = Method::kBettingMean, .threshold = 0.6},
                bounded, none)},
      {"mean >= 0.6 (empirical Bernstein)", evaluate({.relation = Relation::kAtLeast,
                                                      .method = Method::kEmpiricalBernsteinMean,
                                                      .threshold = 0.6},
                                                     bounded, none)},
      {"A better than B (sign)",
       evaluate({.relation = Relation::kBetter, .method = Method::kSign}, a, b)},
      {"A not worse by 0.05 (mean difference, grid 1000)",
       evaluate(
           {.relation = Relation::kNotWorse, .method = Method::kMeanDifference, .margin = 0.05}, a,
           b)},
  };
  for (const auto& [name, f] : rows) {
    const double us = time(f);
    std::printf("  %-50s %9.1f us  (%.0fx the baseline)\n", name, us, us / baseline);
  }
}

int Main(int argc, char** argv) {
  int streams = 1000, max_seeds = 300;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (std::strcmp(argv[i], "--streams") == 0) streams = std::atoi(argv[i + 1]);
    if (std::strcmp(argv[i], "--max-seeds") == 0) max_seeds = std::atoi(argv[i + 1]);
  }
  if (streams < 1 || max_seeds < 1) {
    std::fprintf(stderr, "usage: stats_seeds_to_decision [--streams N>=1] [--max-seeds N>=1]\n");
    return 2;
  }
  std::printf("alpha = 0.05 per claim; %d simulated sweeps per case, at most %d seeds\n\n", streams,
              max_seeds);
  std::printf("| %-52s | %6s | %6s | %6s | %6s | %6s | %6s | %6s | %6s |\n", "case (truth; claim)",
              "median", "p90", "<=10", "<=30", "<=max", "held", "not", "undec");
  std::printf("|%s|--------|--------|--------|--------|--------|--------|--------|--------|\n",
              std::string(54, '-').c_str());
  const auto rate = [](double p) {
    return Draw([p](Rng& rng, double* a, double*) { *a = testing::Bernoulli(rng, p); });
  };
  const auto rates = [](double pa, double pb) {
    return Draw([pa, pb](Rng& rng, double* a, double* b) {
      *a = testing::Bernoulli(rng, pa);
      *b = testing::Bernoulli(rng, pb);
    });
  };
  const auto at_least = [](double p0) {
    return Claim{.relation = Relation::kAtLeast, .method = Method::kRate, .threshold = p0};
  };
  uint64_t k = 0;
  const int m = max_seeds;
  Print(Simulate("rate 0.95; rate >= 0.7", at_least(0.7), rate(0.95), streams, m, ++k), m);
  Print(Simulate("rate 0.7; rate >= 0.95", at_least(0.95), rate(0.7), streams, m, ++k), m);
  Print(Simulate("rate 0.9; rate >= 0.7", at_least(0.7), rate(0.9), streams, m, ++k), m);
  Print(Simulate("rate 0.6; rate >= 0.8 (6/10 vs 8/10)", at_least(0.8), rate(0.6), streams, m, ++k),
        m);
  Print(Simulate("rate 0.7; rate >= 0.7 (on the boundary)", at_least(0.7), rate(0.7), streams, m,
                 ++k),
        m);
  Print(Simulate("A 0.95, B 0.7 (successes); A better (sign)",
                 {.relation = Relation::kBetter, .method = Method::kSign}, rates(0.95, 0.7),
                 streams, m, ++k),
        m);
  Print(Simulate("A 0.95, B 0.7 (successes); A better (mean diff.)",
                 {.relation = Relation::kBetter, .method = Method::kMeanDifference},
                 rates(0.95, 0.7), streams, m, ++k),
        m);
  Print(Simulate("A = B 0.8 (successes); A better (sign)",
                 {.relation = Relation::kBetter, .method = Method::kSign}, rates(0.8, 0.8), streams,
                 m, ++k),
        m);
  Print(Simulate("Beta(6,2) (mean 0.75); mean >= 0.6 (betting)",
                 {.relation = Relation::kAtLeast, .method = Method::kBettingMean, .threshold = 0.6},
                 Draw([](Rng& rng, double* a, double*) { *a = testing::Beta(rng, 6, 2); }), streams,
                 m, ++k),
        m);
  Print(Simulate("Beta(6,2) (mean 0.75); mean >= 0.6 (emp. Bernstein)",
                 {.relation = Relation::kAtLeast,
                  .method = Method::kEmpiricalBernsteinMean,
                  .threshold = 0.6},
                 Draw([](Rng& rng, double* a, double*) { *a = testing::Beta(rng, 6, 2); }), streams,
                 m, ++k),
        m);
  Print(
      Simulate("A-B 0.1, paired; A not worse by 0.05 (mean diff.)",
               {.relation = Relation::kNotWorse, .method = Method::kMeanDifference, .margin = 0.05},
               Draw([](Rng& rng, double* a, double* b) {
                 const double seed = testing::Beta(rng, 2, 2);
                 *a = 0.5 * seed + 0.5 * testing::Beta(rng, 3, 2);
                 *b = 0.5 * seed + 0.5 * testing::Beta(rng, 2, 3);
               }),
               streams, m, ++k),
      m);
  std::printf("\nThe Bernoulli mixture's prior (claim rate >= p0, same streams per pair):\n\n");
  for (auto [p, p0] : {std::pair{0.95, 0.7}, {0.7, 0.95}, {0.5, 0.3}}) {
    ++k;
    for (auto [label, prior] : {std::pair{"Jeffreys Beta(1/2,1/2)", BetaPrior{0.5, 0.5}},
                                {"uniform Beta(1,1)", BetaPrior{1, 1}}}) {
      char name[80];
      std::snprintf(name, sizeof name, "rate %.2f; rate >= %.2f; %s", p, p0, label);
      Print(SimulatePrior(name, p, p0, prior, streams, m, k), m);
    }
  }
  PrintCosts();
  return 0;
}

}  // namespace
}  // namespace mmrl::stats

int main(int argc, char** argv) { return mmrl::stats::Main(argc, argv); }
