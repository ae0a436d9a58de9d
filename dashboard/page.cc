#include "dashboard/page.h"

#include <cmath>

#include "absl/strings/str_format.h"
#include "absl/strings/str_replace.h"
#include "dashboard/html.h"

namespace mmrl::dashboard {
namespace {

// The palette, one entry per agent key. MLQC's module counts have hues of
// their own (shades of one purple were hard to tell apart in Figure 7); the
// baselines keep the hues they have in every chart.
struct PaletteEntry {
  const char* key;
  const char* colour;
};
constexpr PaletteEntry kPalette[] = {
    {"flat Q", "#59a14f"},  {"CQ-L", "#f28e2b"},         {"MMRL", "#4e79a7"},
    {"MLQC(2)", "#6a3d9a"}, {"MLQC(4)", "#17becf"},      {"MLQC(8)", "#8c564b"},
    {"MLQC", "#6a3d9a"},    {"actor-critic", "#e15759"}, {"oracle-q", "#7f7f7f"},
};
constexpr char kOtherColour[] = "#8c8c8c";
// Module i (0-based) in every module-coloured chart.
constexpr const char* kModuleColours[] = {"#4e79a7", "#f28e2b", "#e15759", "#76b7b2", "#59a14f",
                                          "#edc948", "#b07aa1", "#ff9da7", "#9c755f", "#bab0ac"};

const char* AgentTitle(const std::string& agent) {
  if (agent == "flat-q") return "flat Q";
  if (agent == "cql") return "CQ-L";
  if (agent == "mmrl") return "MMRL";
  return nullptr;
}

std::string ScaleJson(const std::vector<std::string>& domain,
                      const std::vector<std::string>& range) {
  JsonWriter w;
  w.BeginObject().Key("domain").BeginArray();
  for (const std::string& d : domain) w.String(d);
  w.EndArray().Key("range").BeginArray();
  for (const std::string& r : range) w.String(r);
  w.EndArray().EndObject();
  return w.Take();
}

}  // namespace

std::string H(std::string_view text) { return EscapeHtml(text); }

std::string Num(double v, int digits) {
  if (std::isnan(v)) return "&ndash;";
  if (std::isinf(v)) return v > 0 ? "never" : "&minus;&infin;";
  return absl::StrFormat("%.*f", digits, v);
}

std::string IntervalText(double lo, double hi, int digits) {
  if (std::isnan(lo) || std::isnan(hi)) return "&ndash;";
  return absl::StrCat("[", Num(lo, digits), ", ", Num(hi, digits), "]");
}

std::string AgentName(const std::string& agent) {
  const char* t = AgentTitle(agent);
  return t != nullptr ? t : agent;
}

std::string GroupName(const ReportData& data, int g, bool with_sweep) {
  const Group& group = data.groups[g];
  std::string s = absl::StrCat(AgentName(group.agent), " ", group.label);
  if (with_sweep && !group.sweep.empty()) absl::StrAppend(&s, " [", group.sweep, "]");
  return s;
}

std::string AgentTitleOf(const ReportData& data, int g) {
  const Group& group = data.groups[g];
  const int modules = group.runs.empty() ? 0 : data.runs[group.runs.front()].modules;
  if (group.agent == "mlqc") return absl::StrCat("MLQC(", modules, ")");
  if (group.agent == "mlqc-oracle") return absl::StrCat("MLQC(", modules, ") told the condition");
  if (group.agent == "mlqc-exact") return absl::StrCat("MLQC(", modules, ") with exact models");
  if (group.agent == "oracle-q") return "Q-learning told the prey kind";
  return AgentName(group.agent);
}

std::string ShortGroupName(const ReportData& data, int g) {
  const Group& group = data.groups[g];
  return absl::StrCat(AgentTitleOf(data, g), ", ", group.runs.size(), " seeds x ", group.trials,
                      " trials", group.sweep.empty() ? "" : " [", group.sweep,
                      group.sweep.empty() ? "" : "]");
}

std::string AgentKey(const ReportData& data, int g, bool by_modules) {
  const Group& group = data.groups[g];
  if (group.agent == "mlqc") {
    if (!by_modules || group.runs.empty()) return "MLQC";
    return absl::StrCat("MLQC(", data.runs[group.runs.front()].modules, ")");
  }
  return AgentName(group.agent);
}

std::string ColourScale(const std::vector<std::string>& keys) {
  std::vector<std::string> range;
  for (const std::string& k : keys) {
    const char* colour = kOtherColour;
    for (const PaletteEntry& e : kPalette) {
      if (k == e.key) colour = e.colour;
    }
    range.push_back(colour);
  }
  return ScaleJson(keys, range);
}

std::string ModuleName(int module) { return absl::StrCat("module ", module + 1); }

std::string ModuleColourScale(int modules, const std::string& prefix,
                              const std::vector<std::pair<std::string, std::string>>& extra) {
  std::vector<std::string> domain, range;
  for (const auto& [name, colour] : extra) {
    domain.push_back(name);
    range.push_back(colour);
  }
  constexpr int kColours = sizeof(kModuleColours) / sizeof(kModuleColours[0]);
  for (int i = 0; i < modules; ++i) {
    domain.push_back(prefix + ModuleName(i));
    range.push_back(kModuleColours[i % kColours]);
  }
  return ScaleJson(domain, range);
}

std::string Fill(std::string_view tmpl,
                 const std::vector<std::pair<std::string, std::string>>& kv) {
  std::vector<std::pair<std::string, std::string>> subs;
  for (const auto& [k, v] : kv) subs.emplace_back("@" + k + "@", v);
  return absl::StrReplaceAll(absl::string_view(tmpl.data(), tmpl.size()), subs);
}

}  // namespace mmrl::dashboard
