// The assumption search: the paper's pendulum claims that its configuration
// does not make hold (Figure 7's and Figure 8's goal tiers), pursued over
// every configuration the store holds: every group of runs that differ only by
// their seed is an arm (the main job's sweeps, sweeps/search/*.json, a user's
// own). Per open claim: the arms tried, how many make it hold, the best each
// reached (the arms sorted by the claim's own measure), and the task's limit
// for the best arm's environment (dashboard/pendulum_optimum.h), so that "no
// reading makes it hold" stands beside what the task allows. No scorecard rows:
// the scorecard scores the paper's configuration; this is the evidence around
// it.
#include <algorithm>
#include <cmath>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "dashboard/html.h"
#include "dashboard/pendulum_optimum.h"
#include "dashboard/section.h"
#include "dashboard/sections/fig7.h"
#include "dashboard/sections/fig8.h"
#include "dashboard/sections/pendulum.h"

namespace mmrl::dashboard {
namespace {

// Arms shown per claim, best first (the summary counts all of them).
constexpr size_t kMaxArmsShown = 10;

struct Arm {
  int group = -1;
  double score = 0;  // the claim's measure: larger is closer to holding
  std::string measured;
  bool holds = false;
  // A holding arm's replications: the same configuration on other seeds
  // (another sweep's group, seeds disjoint from the arm's), measured alike.
  std::vector<Arm> held_out;
};

struct OpenClaim {
  std::string claim;      // the paper's words
  std::string criterion;  // SPEC 8's goal tier, as the scorecard applies it
  std::vector<Arm> arms;
  int condition = 0;  // the pendulum whose optimum is the limit
  // Measures one group as an arm of this claim (nullopt: not one); claims
  // whose arms are single groups have one, and get held-out replications.
  std::optional<Arm> (*measure)(const ReportData&, int group) = nullptr;
};

bool RandomInitMlqc(const ReportData& data, const Group& g) {
  return g.experiment == "pendulum" && g.agent == "mlqc" && !g.runs.empty() &&
         !data.runs[g.runs.front()].exact_init && g.trials >= kLearnedWithinTrials;
}

std::string LearningText(const LearningSummary& ls) {
  return absl::StrFormat("%d/%d learned; median L of learned %s; retention %s", ls.learned, ls.n,
                         FormatValue(ls.median_learned, 1), FormatValue(ls.retention.mean, 2));
}

// Figure 7's goal for MLQC(2): a stationary MLQC(2) group from random models.
std::optional<Arm> MeasureReliable(const ReportData& data, int g) {
  const Group& group = data.groups[g];
  if (!RandomInitMlqc(data, group) || !Stationary(data, group) ||
      data.runs[group.runs.front()].modules != 2)
    return std::nullopt;
  const LearningSummary ls = SummariseLearning(data, g, kLearnedWithinTrials);
  if (ls.n == 0) return std::nullopt;
  const double retention = ls.retention.n > 0 ? ls.retention.mean : 0;
  return Arm{g,
             static_cast<double>(ls.learned) / ls.n + 1e-3 * retention,
             LearningText(ls),
             Mlqc2GoalHolds(ls),
             {}};
}

OpenClaim ReliableClaim(const ReportData& data) {
  OpenClaim c{"MLQC(2) learns reliably and keeps the swing-up (Fig. 7).",
              ">= 8/10 seeds with L <= 100, median L of learned seeds <= 40, retention >= 0.8",
              {},
              0,
              &MeasureReliable};
  for (size_t g = 0; g < data.groups.size(); ++g) {
    if (std::optional<Arm> a = MeasureReliable(data, static_cast<int>(g))) c.arms.push_back(*a);
  }
  return c;
}

// "seeds 1001-1040" (or a list when they do not run consecutively).
std::string SeedsText(const ReportData& data, const Group& g) {
  std::vector<int64_t> seeds;
  for (int r : g.runs) seeds.push_back(data.runs[r].seed);
  std::sort(seeds.begin(), seeds.end());
  if (seeds.empty()) return "no seeds";
  if (seeds.back() - seeds.front() + 1 == static_cast<int64_t>(seeds.size())) {
    return absl::StrCat("seeds ", seeds.front(), "-", seeds.back());
  }
  return absl::StrCat(seeds.size(), " seeds from ", seeds.front());
}

// The held-out replications of every holding arm: groups of another sweep
// with the same agent, configuration and trials, on seeds none of the arm's.
void FindHeldOut(const ReportData& data, OpenClaim* c) {
  if (c->measure == nullptr) return;
  for (Arm& arm : c->arms) {
    if (!arm.holds) continue;
    const Group& a = data.groups[arm.group];
    std::vector<int64_t> seeds;
    for (int r : a.runs) seeds.push_back(data.runs[r].seed);
    for (size_t g = 0; g < data.groups.size(); ++g) {
      const Group& b = data.groups[g];
      if (static_cast<int>(g) == arm.group || b.sweep == a.sweep || b.agent != a.agent ||
          b.experiment != a.experiment || b.trials != a.trials || b.env_key != a.env_key ||
          b.config_diff != a.config_diff || b.env_key.empty()) {
        continue;
      }
      const bool disjoint = std::none_of(b.runs.begin(), b.runs.end(), [&](int r) {
        return std::find(seeds.begin(), seeds.end(), data.runs[r].seed) != seeds.end();
      });
      if (!disjoint) continue;
      if (std::optional<Arm> h = c->measure(data, static_cast<int>(g))) arm.held_out.push_back(*h);
    }
  }
}

// "held-out: sweep S, seeds a-b: measured (holds|does not hold)" per replication.
std::string HeldOutText(const ReportData& data, const Arm& a) {
  if (!a.holds) return "";
  if (a.held_out.empty()) return "no held-out seeds in the store";
  std::string out;
  for (const Arm& h : a.held_out) {
    const Group& g = data.groups[h.group];
    absl::StrAppend(&out, out.empty() ? "" : "; ", g.sweep, ", ", SeedsText(data, g), ": ",
                    h.measured, h.holds ? " (holds)" : " (does not hold)");
  }
  return out;
}

// "Learning was fastest with two modules": arms are families of stationary
// MLQC groups that differ only by their module count (same environment, same
// other settings) and have n = 2, 4 and 8.
OpenClaim FastestClaim(const ReportData& data) {
  OpenClaim c{"MLQC(2) learns fastest of n = 2, 4, 8 (Fig. 7).",
              "median L (all seeds, never = inf) of n = 2 below those of n = 4 and n = 8 at "
              "otherwise equal settings",
              {},
              0,
              nullptr};
  std::map<std::string, std::map<int, int>> families;  // settings but modules -> n -> group
  for (size_t g = 0; g < data.groups.size(); ++g) {
    const Group& group = data.groups[g];
    if (!RandomInitMlqc(data, group) || !Stationary(data, group)) continue;
    std::string key = absl::StrCat(group.env_key, "|", group.trials);
    for (const auto& [k, v] : group.config_diff) {
      if (k != "modules") absl::StrAppend(&key, "|", k, "=", v);
    }
    families[key].emplace(data.runs[group.runs.front()].modules, static_cast<int>(g));
  }
  for (const auto& [key, by_n] : families) {
    if (!by_n.count(2) || !by_n.count(4) || !by_n.count(8)) continue;
    double med[3];
    for (int k = 0; k < 3; ++k) {
      med[k] =
          SummariseLearning(data, by_n.at(kFigure7Modules[k]), kLearnedWithinTrials).median_all;
    }
    const double others = std::min(med[1], med[2]);
    // The margin by which n = 2 is fastest (inf - inf counts as a tie).
    const double margin = std::isinf(others) && std::isinf(med[0]) ? 0 : others - med[0];
    c.arms.push_back({by_n.at(2),
                      std::isnan(margin) ? -1e9 : std::max(-1e9, std::min(1e9, margin)),
                      absl::StrFormat("median L: n=2 %s, n=4 %s, n=8 %s", FormatValue(med[0], 1),
                                      FormatValue(med[1], 1), FormatValue(med[2], 1)),
                      med[0] < med[1] && med[0] < med[2],
                      {}});
  }
  return c;
}

// Figure 8's goals on every non-stationary MLQC arm with trials after its switch.
void Figure8Claims(const ReportData& data, OpenClaim* up, OpenClaim* cover) {
  *up = {"The long pendulum {0.2,10} is swung up after learning (Fig. 8).",
         "fraction of long trials in the last 20 with upright_time >= 10 s, mean over runs >= 0.5",
         {},
         1,
         nullptr};
  *cover = {"At the last trial the 4 modules cover the 4 regimes (Fig. 8).",
            ">= 8/10 runs with a module in each of short |a21| in [4, 14] and long |a21| in "
            "[0.3, 2.5], both signs",
            {},
            1,
            nullptr};
  for (size_t g = 0; g < data.groups.size(); ++g) {
    const Group& group = data.groups[g];
    if (group.experiment != "pendulum" || group.agent.rfind("mlqc", 0) != 0 || group.runs.empty() ||
        Stationary(data, group))
      continue;
    const Figure8Split s = MeasureFigure8(data, static_cast<int>(g));
    if (s.last_trial <= s.switch_trial) continue;
    // The oracles are arms of the swing-up only: told the condition or given
    // exact models, they show whether inferring or learning is what fails.
    // Their regime coverage is given, not learned.
    const bool oracle = group.agent != "mlqc";
    if (oracle && s.long_success_late.n > 0) {
      up->arms.push_back({static_cast<int>(g),
                          s.long_success_late.mean,
                          absl::StrFormat("%s: long trials swung up %s; average reward %s",
                                          AgentTitleOf(data, static_cast<int>(g)),
                                          FormatMeanInterval(s.long_success_late, 2),
                                          FormatValue(s.long_reward_late.mean, 3)),
                          s.long_success_late.mean >= 0.5,
                          {}});
      continue;
    }
    if (s.long_success_late.n > 0) {
      up->arms.push_back({static_cast<int>(g),
                          s.long_success_late.mean,
                          absl::StrFormat("long trials swung up %s; average reward %s",
                                          FormatMeanInterval(s.long_success_late, 2),
                                          FormatValue(s.long_reward_late.mean, 3)),
                          s.long_success_late.mean >= 0.5,
                          {}});
    }
    if (s.cover_n > 0) {
      cover->arms.push_back(
          {static_cast<int>(g),
           static_cast<double>(s.covered) / s.cover_n,
           absl::StrFormat("%d/%d runs cover the 4 regimes", s.covered, s.cover_n),
           s.covered >= 0.8 * s.cover_n,
           {}});
    }
  }
}

// The limit of the best arm's task: what the optimum reaches on the claim's pendulum.
std::string LimitText(const ReportData& data, const OpenClaim& c) {
  if (c.arms.empty() || data.optimum_nodes <= 0) return "";
  const int run = data.groups[c.arms.front().group].runs.front();
  const std::optional<TaskOptimum> o = PendulumOptimumOf(data, run, c.condition);
  if (!o) return "";
  const pendulum::OptimumResult& r = o->result;
  return absl::StrFormat(
      "The task's limit ({%g, %g}, %g-s trials, the best arm's environment): the optimum is "
      "upright after %.1f s and up %.1f s of the trial (J %.2f) from every start%s.",
      o->m, o->l, o->trial_time, r.time_to_upright, r.upright_time, r.j,
      r.never_upright > 0 ? absl::StrFormat(" but %d", r.never_upright) : "");
}

// Best first; ties keep the groups' order.
void SortArms(OpenClaim* c) {
  std::stable_sort(c->arms.begin(), c->arms.end(),
                   [](const Arm& a, const Arm& b) { return a.score > b.score; });
}

void RenderClaim(const ReportData& data, const OpenClaim& c, Page* page) {
  int holds = 0;
  size_t runs = 0;
  for (const Arm& a : c.arms) {
    holds += a.holds ? 1 : 0;
    runs += data.groups[a.group].runs.size();
  }
  page->Add(absl::StrCat("<h3>", H(c.claim), "</h3>\n<p>Criterion: ", H(c.criterion), ". "));
  if (c.arms.empty()) {
    page->Add("No arm of this store can test it.</p>\n");
    return;
  }
  page->Add(absl::StrCat("<b>", c.arms.size(), " arm(s), ", runs, " runs tried; ",
                         holds == 0
                             ? std::string("no arm makes it hold")
                             : absl::StrCat(holds, holds == 1 ? " makes" : " make", " it hold"),
                         "</b>. Best: ", H(GroupName(data, c.arms.front().group)), ": ",
                         H(c.arms.front().measured), ". ", H(LimitText(data, c)), "</p>\n"));
  // The proposal: the best holding arm that also holds on every held-out
  // replication, as a named preset of its settings.
  for (const Arm& a : c.arms) {
    if (!a.holds || a.held_out.empty() ||
        !std::all_of(a.held_out.begin(), a.held_out.end(), [](const Arm& h) { return h.holds; })) {
      continue;
    }
    page->Add(absl::StrCat("<p><b>Proposed preset</b>: ", H(GroupName(data, a.group)), " (",
                           H(SeedsText(data, data.groups[a.group])),
                           "); it holds again on held-out seeds: ", H(HeldOutText(data, a)),
                           ".</p>\n"));
    break;
  }
  const bool with_held_out = c.measure != nullptr;
  std::string table = absl::StrCat(
      "<div class=\"scroll\"><table><tr><th>arm</th><th>runs</th><th>measured</th><th>holds"
      "</th>",
      with_held_out ? "<th>held-out seeds</th>" : "", "</tr>\n");
  for (size_t i = 0; i < c.arms.size() && i < kMaxArmsShown; ++i) {
    const Arm& a = c.arms[i];
    absl::StrAppend(&table, "<tr><td>", H(GroupName(data, a.group)), "</td><td>",
                    data.groups[a.group].runs.size(), "</td><td>", H(a.measured), "</td><td>",
                    a.holds ? "yes" : "no", "</td>");
    if (with_held_out) absl::StrAppend(&table, "<td>", H(HeldOutText(data, a)), "</td>");
    table += "</tr>\n";
  }
  if (c.arms.size() > kMaxArmsShown) {
    absl::StrAppend(&table, "<tr><td colspan=\"", with_held_out ? 5 : 4, "\">... ",
                    c.arms.size() - kMaxArmsShown, " more arm(s)</td></tr>\n");
  }
  page->Add(table + "</table></div>\n");
}

void Render(const ReportData& data, const std::vector<GroupStats>& /*stats*/, Page* page) {
  page->Add(
      "<section id=\"search\"><h2>Assumption search: the open claims across every "
      "configuration tried</h2>\n");
  if (!HasPendulum(data)) {
    page->Add(absl::StrCat("<p>", kNoPendulumText, "</p></section>\n"));
    return;
  }
  page->Add(
      "<p>Where the paper is silent, the farm tries readings (sweeps/search/*.json, or a "
      "user's sweeps). Each arm is a group of runs that differ only by their seed; a claim's "
      "arms are sorted by its own measure, best first. The paper's configuration is scored in "
      "the scorecard; this is what every other configuration in the store reached.</p>\n");
  OpenClaim up, cover;
  Figure8Claims(data, &up, &cover);
  std::vector<OpenClaim> claims = {ReliableClaim(data), FastestClaim(data), up, cover};
  // One optimum per claim (the best arm's task), solved in parallel.
  std::vector<std::pair<int, int>> limits;
  for (OpenClaim& c : claims) {
    SortArms(&c);
    FindHeldOut(data, &c);
    if (!c.arms.empty())
      limits.emplace_back(data.groups[c.arms.front().group].runs.front(), c.condition);
  }
  PrefetchPendulumOptima(data, limits);
  for (const OpenClaim& c : claims) RenderClaim(data, c, page);
  page->Add("</section>\n");
}

}  // namespace

const Section kSearchSection = {"search", nullptr, Render};

}  // namespace mmrl::dashboard
