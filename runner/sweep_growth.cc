#include "runner/sweep_growth.h"

#include <algorithm>

#include "absl/strings/str_cat.h"
#include "absl/strings/strip.h"
#include "google/protobuf/util/message_differencer.h"
#include "runner/sweep.h"

namespace mmrl::runner {
namespace {

using google::protobuf::Message;
using google::protobuf::util::MessageDifferencer;

// "" if a and b are equal, else the differencer's first line prefixed by path.
std::string Difference(const Message& a, const Message& b, const std::string& path) {
  std::string report;
  MessageDifferencer d;
  d.ReportDifferencesToString(&report);
  if (d.Compare(a, b)) return "";
  absl::string_view first(report);
  first = first.substr(0, first.find('\n'));
  // "modified: f: a -> b", "added: f: v", "deleted: f: v": the field first.
  std::string kind;
  for (const char* k : {"added", "deleted", "moved"}) {
    if (absl::ConsumePrefix(&first, absl::StrCat(k, ": "))) kind = absl::StrCat(" (", k, ")");
  }
  absl::ConsumePrefix(&first, "modified: ");
  return absl::StrCat(path, path.empty() ? "" : ".", first, kind);
}

std::string AxisError(const v1::Axis& stored, const v1::Axis& now, const std::string& path) {
  if (stored.key() != now.key()) {
    return absl::StrCat(path, ".key: \"", stored.key(), "\" -> \"", now.key(), "\"");
  }
  if (now.values_size() < stored.values_size()) {
    return absl::StrCat(path, ".values: a value was removed");
  }
  for (int k = 0; k < stored.values_size(); ++k) {
    if (!MessageDifferencer::Equals(stored.values(k), now.values(k))) {
      return absl::StrCat(path, ".values[", k, "] changed (values can only be appended)");
    }
  }
  return "";
}

std::string GridError(const google::protobuf::RepeatedPtrField<v1::Axis>& stored,
                      const google::protobuf::RepeatedPtrField<v1::Axis>& now,
                      const std::string& path) {
  if (stored.size() != now.size()) {
    return absl::StrCat(path, ": ", stored.size(), " axes -> ", now.size(),
                        " (an axis changes every run's key; add values to an axis instead)");
  }
  for (int i = 0; i < stored.size(); ++i) {
    if (std::string e = AxisError(stored[i], now[i], absl::StrCat(path, "[", i, "]")); !e.empty())
      return e;
  }
  return "";
}

std::string AgentError(const v1::AgentArm& stored, const v1::AgentArm& now,
                       const std::string& path) {
  v1::AgentArm a = stored, b = now;
  a.clear_grid();
  b.clear_grid();
  if (std::string e = Difference(a, b, path); !e.empty()) return e;
  return GridError(stored.grid(), now.grid(), path + ".grid");
}

std::string StudyError(const v1::Study& stored, const v1::Study& now, const std::string& path) {
  v1::Study a = stored, b = now;
  for (v1::Study* s : {&a, &b}) {
    s->clear_agents();
    s->clear_grid();
    s->clear_seeds();
    s->clear_planned_seeds();
  }
  if (std::string e = Difference(a, b, path); !e.empty()) return e;
  // Both were checked by ExpandSweep; a bad one counts as no seeds.
  const absl::StatusOr<StudySeeds> was = ReadStudySeeds(stored, path);
  const absl::StatusOr<StudySeeds> is = ReadStudySeeds(now, path);
  const int planned_was = was.ok() ? was->planned : 0, planned_is = is.ok() ? is->planned : 0;
  if (planned_is < planned_was) {
    return absl::StrCat(path, ".seeds: ", planned_was, " -> ", planned_is,
                        was.ok() && was->adaptive ? " planned" : "", " (seeds can only be added)");
  }
  if (std::string e = GridError(stored.grid(), now.grid(), path + ".grid"); !e.empty()) return e;
  if (now.agents_size() < stored.agents_size()) {
    return absl::StrCat(path, ".agents: an agent was removed");
  }
  for (int j = 0; j < stored.agents_size(); ++j) {
    if (std::string e =
            AgentError(stored.agents(j), now.agents(j), absl::StrCat(path, ".agents[", j, "]"));
        !e.empty())
      return e;
  }
  return "";
}

}  // namespace

v1::Sweep WithPlannedSeeds(const v1::Sweep& stored, v1::Sweep now) {
  for (int i = 0; i < std::min(stored.studies_size(), now.studies_size()); ++i) {
    v1::Study& study = *now.mutable_studies(i);
    const absl::StatusOr<StudySeeds> was = ReadStudySeeds(stored.studies(i), "");
    const absl::StatusOr<StudySeeds> is = ReadStudySeeds(study, "");
    if (!was.ok() || !is.ok() || !was->adaptive || !is->adaptive || study.planned_seeds() != 0) {
      continue;
    }
    study.set_planned_seeds(std::clamp(was->planned, is->min, is->max));
  }
  return now;
}

std::string SweepGrowthError(const v1::Sweep& stored, const v1::Sweep& now) {
  v1::Sweep a = stored, b = now;
  a.clear_studies();
  b.clear_studies();
  if (std::string e = Difference(a, b, ""); !e.empty()) return e;
  if (now.studies_size() < stored.studies_size()) return "studies: a study was removed";
  for (int i = 0; i < stored.studies_size(); ++i) {
    if (std::string e =
            StudyError(stored.studies(i), now.studies(i), absl::StrCat("studies[", i, "]"));
        !e.empty())
      return e;
  }
  return "";
}

}  // namespace mmrl::runner
