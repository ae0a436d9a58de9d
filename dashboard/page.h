// Building blocks of the report page, shared by the sections
// (dashboard/sections/*.cc, section.h) and the page assembly (report.cc).
// Internal to dashboard/: not part of its interface.
//
//   Page          the page body being built: HTML text and chart containers,
//                 each with its Vega-Lite spec in a JSON <script> element
//   Fill          @NAME@ placeholders of a constant spec template -> JSON values
//   H, Num, ...   escaped text and formatted numbers for the page's HTML
//   palette       one colour per agent in every chart (AgentKey, ColourScale),
//                 and one per module index (ModuleColourScale)
//
// Everything from the database reaches the page through H (HTML) or
// JsonString / JsonWriter (chart specs). Pure functions; Page is not
// thread-safe.
#pragma once

#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "dashboard/analysis.h"
#include "dashboard/report.h"
#include "dashboard/report_data.h"

namespace mmrl::dashboard {

// Most seeds drawn as thin lines per group in Figure 7; the mean uses all.
inline constexpr int kMaxSeedLines = 20;
// Most per-run points per group in the final-performance chart (the mean and
// its interval always use every run).
inline constexpr size_t kMaxRunPoints = 100;
// Longest snapshot array drawn (longer ones are strided).
inline constexpr size_t kMaxSnapshotPoints = 1000;

inline constexpr char kSchema[] =
    R"vl("$schema":"https://vega.github.io/schema/vega-lite/v6.json",)vl";

std::string H(std::string_view text);  // EscapeHtml
// A number for the page: "&ndash;" for NaN, "never" for +inf.
std::string Num(double v, int digits = 3);
std::string IntervalText(double lo, double hi, int digits = 2);

// "flat Q", "CQ-L", "MMRL"; other agents by their registry name.
std::string AgentName(const std::string& agent);
// "MMRL default trials=5000 [figure2]".
std::string GroupName(const ReportData& data, int g, bool with_sweep = true);
// "MLQC(2), 10 seeds x 100 trials [figure7]": a pendulum group in a legend.
std::string ShortGroupName(const ReportData& data, int g);
// The group's agent as a reader names it: "MLQC(4)", "MLQC(4) told the
// condition" (mlqc-oracle), "MLQC(2) with exact models" (mlqc-exact), "MMRL".
std::string AgentTitleOf(const ReportData& data, int g);

// The palette: the colour key of a group's agent ("flat Q", "CQ-L", "MMRL",
// "MLQC(2)", "MLQC(4)", "MLQC(8)", "MLQC", "actor-critic"); MLQC's module
// counts have distinct hues. `by_modules` false: "MLQC" whatever the count
// (a chart whose x axis is the module count).
std::string AgentKey(const ReportData& data, int g, bool by_modules = true);
// A Vega-Lite color scale {"domain": keys, "range": their colours} (JSON);
// keys not in the palette get grey.
std::string ColourScale(const std::vector<std::string>& keys);
// "module 1" .. "module n" in fixed colours (the same module index has the
// same colour in Figures 4, 5, 6 and 8).
std::string ModuleName(int module);  // 0-based -> "module 1"
// With a prefix the names are prefix + "module i"; `extra` (name, colour)
// entries come first (theta and the torque beside the responsibilities of
// Figure 4).
std::string ModuleColourScale(int modules, const std::string& prefix = "",
                              const std::vector<std::pair<std::string, std::string>>& extra = {});

// Replaces @NAME@ placeholders of a constant template with JSON values.
std::string Fill(std::string_view tmpl, const std::vector<std::pair<std::string, std::string>>& kv);

class Page {
 public:
  void Add(std::string_view html) { body_.append(html); }

  // A chart container and its Vega-Lite spec (JSON, all strings escaped).
  void Chart(const std::string& spec) {
    const int id = ++charts_;
    absl::StrAppend(&body_, "<div class=\"chart\" id=\"chart-", id, "\" data-spec=\"spec-", id,
                    "\"></div>\n<script type=\"application/json\" id=\"spec-", id, "\">{", kSchema,
                    spec, "}</script>\n");
  }

  // The paper's claim beside a chart (or a note when there is nothing to draw).
  void FigureStart(const std::string& claim, const std::string& note) {
    absl::StrAppend(&body_, "<div class=\"fig\"><div class=\"claim\"><b>Paper:</b> ", claim);
    if (!note.empty()) absl::StrAppend(&body_, "<p class=\"note\">", note, "</p>");
    body_ += "</div><div class=\"charts\">\n";
  }
  void FigureEnd() { body_ += "</div></div>\n"; }

  int charts() const { return charts_; }
  const std::string& body() const { return body_; }

 private:
  std::string body_;
  int charts_ = 0;
};

}  // namespace mmrl::dashboard
