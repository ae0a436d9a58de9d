// Figures 5 and 6: from the 'model' snapshots, the prediction models
// a21 wrap(theta - theta_c) + k and the reward models w0 + w_t t + w_tt t^2
// (eq 40) in the section omega = 0, T = 0 at each snapshot trial of the lowest
// seed, and every seed at its latest snapshot coloured by the role SPEC 8's
// Fig. 5 band gives each module; the scorecard rows of that band (n = 2, the
// same band for n = 8, and from exact initial models plus learning).
#include "dashboard/sections/fig5_6.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <optional>
#include <string>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "checks/mlqc_model.h"
#include "core/pendulum/pendulum_env.h"
#include "dashboard/html.h"
#include "dashboard/section.h"
#include "dashboard/sections/pendulum.h"

namespace mmrl::dashboard {

Figure56Groups PickFigure56Groups(const ReportData& data) {
  std::map<int, int> snapshot_trials;  // group -> snapshot trials of its first run
  for (const ReportData::GroupSnapshots& gs : data.other_snapshots) {
    for (const SnapshotArray& a : gs.arrays) {
      if (a.kind == "model") {
        ++snapshot_trials[gs.group];
        break;
      }
    }
  }
  Figure56Groups f;
  auto better = [&](int a, int b, const char* sweep = "figure4-6") {
    if (b < 0) return true;
    const Group &ga = data.groups[a], &gb = data.groups[b];
    if ((ga.sweep == sweep) != (gb.sweep == sweep)) return ga.sweep == sweep;
    if (snapshot_trials[a] != snapshot_trials[b]) return snapshot_trials[a] > snapshot_trials[b];
    return ga.runs.size() > gb.runs.size();
  };
  for (const auto& [g, n] : snapshot_trials) {
    const Group& group = data.groups[g];
    if (group.experiment != "pendulum" || group.agent != "mlqc" || group.runs.empty() ||
        !Stationary(data, group) || n == 0)
      continue;
    const RunInfo& run = data.runs[group.runs.front()];
    if (run.exact_init) {
      if (run.modules == 2 && better(g, f.exact, "figure5-exact")) f.exact = g;
      continue;
    }
    int* slot = run.modules == 2 ? &f.fig5 : run.modules == 8 ? &f.fig6 : nullptr;
    if (slot != nullptr && better(g, *slot)) *slot = g;
  }
  return f;
}

namespace {

std::string Fmt(double v, int digits = 3) { return FormatValue(v, digits); }

// What fails in a seed where the band does not hold: the module closest to
// each missing role (lowest / highest a21).
std::string WhyNot(const Figure56Seed& s, const ModuleModel& lo, const ModuleModel& hi,
                   double tau) {
  std::string why;
  if (s.bottom == 0) {
    absl::StrAppend(&why, absl::StrFormat("no bottom (lowest a21 %+.2f, Q_tt %+.2f, max Re "
                                          "%s)",
                                          lo.a21, lo.q_tt, Fmt(lo.cl_max_re, 2)));
  }
  if (s.top == 0) {
    absl::StrAppend(
        &why, why.empty() ? "" : "; ",
        absl::StrFormat("no top (highest a21 %+.2f, Q_tt %+.2f, peak %s, max Re "
                        "%s vs 1/(2 tau) %.2f)",
                        hi.a21, hi.q_tt, Fmt(hi.peak, 2), Fmt(hi.cl_max_re, 2), 1 / (2 * tau)));
  }
  return why;
}

// The bottom and top modules' ranges over the learned seeds that hold.
void AddRanges(const std::vector<ModuleModel>& models, double tau, Figure56Check* c) {
  for (const ModuleModel& m : models) {
    if (IsBottomModule(m)) {
      c->bottom_a21.Add(m.a21);
      c->bottom_cl.Add(m.cl_max_re);
    } else if (IsTopModule(m, tau)) {
      c->top_a21.Add(m.a21);
      c->top_cl.Add(m.cl_max_re);
      c->top_peak_off.Add(checks::PeakOffPi(m));
    }
  }
}

}  // namespace

Figure56Check CheckFigure56(const ReportData& data, int group) {
  Figure56Check c;
  c.group = group;
  for (int r : data.groups[group].runs) {
    const ReportData::RunSnapshots* latest = nullptr;
    for (const ReportData::RunSnapshots& rs : data.latest_models) {
      if (rs.run == r) latest = &rs;
    }
    if (latest == nullptr) continue;
    const RunInfo& run = data.runs[r];
    Figure56Seed s;
    s.run = r;
    s.seed = run.seed;
    s.L = data.aggregates[r].trials_to_criterion;
    s.learned = s.L <= kLearnedWithinTrials;
    s.snapshot_trial = latest->trial;
    std::vector<ModuleModel> models;
    for (const SnapshotArray& a : latest->arrays) {
      if (std::optional<ModuleModel> m = ParseModuleModel(a, run)) models.push_back(*m);
    }
    const checks::Figure5Seed band = checks::CheckFigure5(models, run.tau);
    s.modules = band.modules;
    s.bottom = band.bottom;
    s.top = band.top;
    s.ok = band.ok;
    if (s.ok && s.learned) AddRanges(models, run.tau, &c);
    if (!s.ok && !models.empty()) {
      s.why = WhyNot(s, models[band.lowest], models[band.highest], run.tau);
    }
    c.learned += s.learned ? 1 : 0;
    c.learned_ok += (s.learned && s.ok) ? 1 : 0;
    c.all_ok += s.ok ? 1 : 0;
    c.seeds.push_back(std::move(s));
  }
  return c;
}

namespace {

std::string RangeText(const Figure56Check::Range& x) {
  return absl::StrFormat("[%+.2f, %+.2f]", x.lo, x.hi);
}

// SPEC 8, Fig. 5: "with exact initial models plus learning, this holds in
// >= 6/10 seeds": the same check on every seed (learned or not) of the
// MLQC(2) group with exact_init, at its latest snapshot.
ClaimResult ExactClaim(const ReportData& data, int group) {
  ClaimResult exact{"Fig. 5",
                    "From exact initial models plus learning, the Fig. 5 decomposition holds.",
                    "the Fig. 5 check (as above) in >= 6/10 seeds, every seed counted, of MLQC(2) "
                    "started from SPEC 5.7's exact local models (exact_init) (SPEC 8)",
                    "", Verdict::kNotRun};
  exact.keys = {"figure5-exact/fig5-exact-band"};
  if (group < 0) return exact;
  const Figure56Check check = CheckFigure56(data, group);
  const int n = static_cast<int>(check.seeds.size());
  std::string failures;
  for (const Figure56Seed& s : check.seeds) {
    if (!s.ok) absl::StrAppend(&failures, "; seed ", s.seed, ": ", s.why);
  }
  const Interval ci = WilsonInterval(check.all_ok, n);
  std::string ranges;
  if (check.learned_ok > 0) {
    ranges = absl::StrFormat("; over the learned seeds that hold, bottom a21 %s, top a21 %s",
                             RangeText(check.bottom_a21), RangeText(check.top_a21));
  }
  exact.measured = absl::StrFormat(
      "%d/%d seeds hold (Wilson 95%% [%s, %s]); %d/%d learned (L <= 100)%s; snapshot after "
      "trial %d%s [%s]",
      check.all_ok, n, Fmt(ci.lo, 2), Fmt(ci.hi, 2), check.learned, n, ranges,
      n > 0 ? check.seeds.front().snapshot_trial : 0, failures, GroupLabel(data, group));
  exact.verdict = n == 0                    ? Verdict::kNotMeasurable
                  : check.all_ok >= 0.6 * n ? Verdict::kHeld
                                            : Verdict::kNotHeld;
  return exact;
}

// "k/n learned seeds hold ..." of a group with learned seeds.
std::string LearnedSeedsText(const ReportData& data, int g, const Figure56Check& check) {
  std::string failures;
  for (const Figure56Seed& s : check.seeds) {
    if (s.learned && !s.ok) absl::StrAppend(&failures, "; seed ", s.seed, ": ", s.why);
  }
  const int snap = check.seeds.empty() ? 0 : check.seeds.front().snapshot_trial;
  const Interval ci = WilsonInterval(check.learned_ok, check.learned);
  std::string ranges;
  if (check.learned_ok > 0) {
    ranges = absl::StrFormat(
        "; over them, bottom a21 %s, max Re %s; top a21 %s, max Re %s, peak off pi by "
        "%s rad",
        RangeText(check.bottom_a21), RangeText(check.bottom_cl), RangeText(check.top_a21),
        RangeText(check.top_cl),
        absl::StrFormat("[%.2f, %.2f]", check.top_peak_off.lo, check.top_peak_off.hi));
  }
  return absl::StrFormat(
      "%d/%d learned seeds hold (Wilson 95%% [%s, %s])%s; all seeds %d/%d; snapshot after "
      "trial %d%s [%s]",
      check.learned_ok, check.learned, Fmt(ci.lo, 2), Fmt(ci.hi, 2), ranges, check.all_ok,
      check.seeds.size(), snap, failures, GroupLabel(data, g));
}

// Figures 5 (n = 2) and 6 (n = 8): the band in every seed that learned.
ClaimResult ModelsClaim(const ReportData& data, int n, int g) {
  ClaimResult c{
      n == 2 ? "Fig. 5" : "Fig. 6",
      n == 2 ? "With 2 modules, one learns the bottom (negative-feedback model, reward minimum, "
               "destabilising controller) and the other the top (positive-feedback model, "
               "reward peak near pi, stabilising LQR)."
             : "With 8 modules, modules still specialise in the bottom and the top (redundant "
               "modules do not prevent the decomposition).",
      absl::StrCat(
          n == 2 ? "" : "SPEC 8's Fig. 5 band applied to n = 8 (SPEC 8 sets none for Fig. 6): ",
          "in every seed that learned (L <= 100), at its last snapshot, a bottom module (a21 in "
          "[-12, -4], Q_tt < 0, max Re eig(A - BK) > 0) and a top module (a21 in [4, 12], "
          "Q_tt > 0, reward peak within 0.5 rad of pi, max Re eig(A - BK) < 1/(2 tau))"),
      "", Verdict::kNotRun};
  c.keys = {n == 2 ? "figure4-6/fig5-band-learned-seeds" : "figure4-6/fig6-band-learned-seeds"};
  if (g < 0) return c;
  const Figure56Check check = CheckFigure56(data, g);
  if (!data.has_t_up) {
    c.measured = kNoUprightText;
    c.verdict = Verdict::kNotMeasurable;
  } else if (check.learned == 0) {
    c.measured = absl::StrFormat("no seed learned (%d seeds with a snapshot) [%s]",
                                 check.seeds.size(), GroupLabel(data, g));
    c.verdict = Verdict::kNotMeasurable;
  } else {
    c.measured = LearnedSeedsText(data, g, check);
    c.verdict = HeldIf(check.learned_ok == check.learned);
  }
  return c;
}

void AppendClaims(const ReportData& data, const std::vector<GroupStats>& /*stats*/,
                  std::vector<ClaimResult>* out) {
  const Figure56Groups f56 = PickFigure56Groups(data);
  out->push_back(ModelsClaim(data, 2, f56.fig5));
  out->push_back(ExactClaim(data, f56.exact));
  out->push_back(ModelsClaim(data, 8, f56.fig6));
}

// Figures 5 and 6 over all seeds: each module's (theta_c, a21) at the latest
// snapshot, coloured by its role under SPEC 8's Fig. 5 band.
constexpr char kModelsSpec[] = R"vl("width":420,"height":240,"title":@TITLE@,
"layer":[
 {"data":{"values":[{"lo":4,"hi":12},{"lo":-12,"hi":-4}]},"mark":{"type":"rect","color":"#eee"},
  "encoding":{"y":{"field":"lo","type":"quantitative"},"y2":{"field":"hi"}}},
 {"data":{"values":@DATA@},"mark":{"type":"point","filled":true,"size":46,"opacity":0.85},
  "encoding":{"x":{"field":"theta","type":"quantitative","title":"module centre theta_c (rad)","scale":{"domain":[-3.1416,3.1416]}},
   "y":{"field":"a21","type":"quantitative","title":"learned a21 (1/s^2)"},
   "color":{"field":"role","type":"nominal","title":"role (SPEC 8 band)","scale":{"domain":["bottom","top","neither"],"range":["#2b83ba","#d7191c","#999999"]}},
   "shape":{"field":"learned","type":"nominal","title":"seed","scale":{"domain":["learned","not learned"],"range":["circle","cross"]}},
   "tooltip":[{"field":"seed","type":"quantitative"},{"field":"module","type":"nominal"},
    {"field":"a21","type":"quantitative","format":".2f"},{"field":"q_tt","type":"quantitative","format":".2f","title":"Q_tt"},
    {"field":"peak","type":"quantitative","format":".2f","title":"reward peak"},
    {"field":"cl","type":"quantitative","format":".2f","title":"max Re eig(A-BK)"},{"field":"role","type":"nominal"}]}}
])vl";

// Every seed of a Figure 5/6 group at its latest snapshot: (theta_c, a21) of
// each module, coloured by role. Returns the number of modules drawn.
int RenderAllSeeds(const ReportData& data, int g, Page* page) {
  const Figure56Check check = CheckFigure56(data, g);
  JsonWriter rows;
  rows.BeginArray();
  int points = 0, snapshot = 0;
  for (const Figure56Seed& s : check.seeds) {
    snapshot = s.snapshot_trial;
    const double tau = data.runs[s.run].tau;
    for (const ReportData::RunSnapshots& rs : data.latest_models) {
      if (rs.run != s.run) continue;
      for (const SnapshotArray& a : rs.arrays) {
        const std::optional<ModuleModel> m = ParseModuleModel(a, data.runs[s.run]);
        if (!m) continue;
        ++points;
        rows.BeginObject().Key("seed").Int(s.seed).Key("module").String(ModuleName(m->module));
        rows.Key("theta").Number(pendulum::WrapAngle(m->theta_c), 4).Key("a21").Number(m->a21, 4);
        rows.Key("q_tt").Number(m->q_tt, 4).Key("peak").Number(m->peak, 4);
        rows.Key("cl").Number(m->cl_max_re, 4);
        rows.Key("role").String(IsBottomModule(*m)     ? "bottom"
                                : IsTopModule(*m, tau) ? "top"
                                                       : "neither");
        rows.Key("learned").String(s.learned ? "learned" : "not learned").EndObject();
      }
    }
  }
  rows.EndArray();
  if (points == 0) return 0;
  page->Chart(
      Fill(kModelsSpec,
           {{"TITLE", JsonString(absl::StrCat(ShortGroupName(data, g), ": every seed after trial ",
                                              snapshot, " (grey bands: |a21| in [4, 12])"))},
            {"DATA", rows.Take()}}));
  return points;
}

// The note beside a figure's charts.
std::string Note(const ReportData& data, int n, int g) {
  if (!HasPendulum(data)) return kNoPendulumText;
  if (g < 0) {
    return absl::StrFormat(
        "<b>not run</b>: no stationary MLQC group with %d modules stored 'model' snapshots "
        "(sweeps/figure4-6.json).",
        n);
  }
  const Group& group = data.groups[g];
  const RunInfo& first = data.runs[group.runs.front()];
  const double L = data.aggregates[group.runs.front()].trials_to_criterion;
  std::string note = absl::StrCat(
      "Group ", H(GroupName(data, g)), ". The line charts show one run, the lowest seed (seed ",
      first.seed, ", learning trial L = ", Num(L, 0),
      "), at each of its snapshot trials (the earliest stands for &ldquo;before "
      "learning&rdquo;), from the 'model' snapshots (layout: core/pendulum/mlqc_snapshot.h), in "
      "the section omega = 0, T = 0: a21 wrap(theta &minus; theta_c) + k and w0 + w_t t + "
      "w_tt t^2 (t = wrap(theta &minus; theta_c)), drawn over |t| &le; pi/2 (the models are "
      "local); dots: each model at its "
      "centre theta_c. The scatter shows every seed at its latest snapshot: each module's "
      "(theta_c, a21), coloured by the role SPEC 8's Fig. 5 band gives it (bottom: a21 in "
      "[&minus;12, &minus;4], Q_tt &lt; 0, max Re eig(A &minus; BK) &gt; 0; top: a21 in [4, "
      "12], Q_tt &gt; 0, reward peak within 0.5 rad of pi, max Re eig(A &minus; BK) &lt; "
      "1/(2 tau)); the controller is the stored P with K = (b / R_i)(P01, P11).");
  if (n == 8) {
    absl::StrAppend(&note, " Other stationary MLQC groups are summarised under Robustness.");
  }
  return note;
}

void Render(const ReportData& data, const std::vector<GroupStats>& /*stats*/, Page* page) {
  page->Add(
      "<section id=\"fig5\"><h2>Figures 5 and 6: learned prediction and reward "
      "models</h2>\n");
  const Figure56Groups f56 = PickFigure56Groups(data);
  for (const int n : {2, 8}) {
    const int g = n == 2 ? f56.fig5 : f56.fig6;
    const std::string claim =
        n == 2 ? "Fig. 5, 2 modules, before and after learning: the two linear prediction models "
                 "approximate the gravity term, one the negative feedback around the bottom and "
                 "one the positive feedback around the top; the two quadratic reward models "
                 "approximate the cosine reward with parabolas."
               : "Fig. 6, 8 modules: two modules specialise at the bottom, three near the top and "
                 "two in between; modularisation works with redundant modules.";
    page->FigureStart(claim, Note(data, n, g));
    if (g >= 0) {
      RenderSections(data, {g}, /*reward=*/true, page);
      RenderAllSeeds(data, g, page);
    }
    page->FigureEnd();
  }
  page->Add("</section>\n");
}

}  // namespace

const Section kFigure56Section = {"fig5_6", AppendClaims, Render};

}  // namespace mmrl::dashboard
