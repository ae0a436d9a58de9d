// The store's views (tables.h ViewDef), documented in README.md "Views".
//
// run_config: one row per (run, configuration field) of the run's resolved
//   env and agent messages (runs.config), in the configuration's field order:
//   scope ('env' or 'agent'), key (the field name, as `--set` and sweep files
//   spell it) and value (numbers as numbers, booleans 0/1, enum values in the
//   lower case of the sweep files: every text value of an env or agent message
//   is an enum's name, since a parameter is a double, an int, a bool or an
//   enum, core/util/params.h).
// run_summary: one row per run with its flattened configuration (`config`, a
//   JSON object of the env and agent fields, enums in lower case; equal for
//   two runs exactly when their configurations are) and, for a done run, the
//   per-run statistics of the claims (claims/evaluate.h, tested equal there):
//     final                the mean over the last fifth of the trials (trials
//                          T - max(1, T / 5) + 1 .. T) of steps (hunting) or of
//                          the non-NULL rewards (pendulum): final_metric says which
//     trials_to_criterion  hunting: the last trial of the first full 200-trial
//                          epoch with mean steps <= 10 (SPEC 8); pendulum: SPEC 8's
//                          L, the first trial of 3 consecutive trials with
//                          upright_time >= 10 s (checks/spec8.h); NULL if never
//     success              hunting: final <= 6 steps; pendulum: L <= 100 (0/1)
//   NULL for a run that is not done.
// The constants are those of claims/evaluate.h and checks/spec8.h (kHuntingEpoch,
// kHuntingCriterionSteps, kSuccessSeconds, kSuccessStreak, runner's
// kDefaultSuccessSteps and kDefaultLearnedWithin), which this layer cannot
// include; tests/server/views_test.cc checks the view against claims::RunStatistic.
#include <string_view>

#include "core/util/check.h"
#include "server/store/tables.h"

namespace mmrl::store {
namespace {

constexpr std::string_view kRunConfigSelect =
    "SELECT r.run_id AS run_id,\n"
    "       CASE WHEN m.key = r.experiment THEN 'env' ELSE 'agent' END AS scope,\n"
    "       f.key AS key,\n"
    "       CASE f.type WHEN 'text' THEN lower(f.atom) ELSE f.atom END AS value\n"
    "  FROM runs r,\n"
    "       json_each(CASE WHEN json_valid(r.config) THEN r.config ELSE '{}' END) m,\n"
    "       json_each(CASE WHEN m.type = 'object' THEN m.value ELSE '{}' END) f";

constexpr std::string_view kRunSummarySelect =
    "SELECT *, CASE WHEN final IS NULL THEN NULL\n"
    "               WHEN experiment = 'hunting' THEN final <= 6\n"
    "               ELSE coalesce(trials_to_criterion <= 100, 0) END AS success\n"
    "  FROM (SELECT r.run_id AS run_id, s.name AS sweep, r.run_key AS run_key,\n"
    "               r.experiment AS experiment, r.agent AS agent, r.seed AS seed,\n"
    "               r.trials AS trials, r.status AS status,\n"
    "               CASE WHEN json_valid(r.config) THEN lower(json_patch(\n"
    "                   (SELECT m.value FROM json_each(r.config) m WHERE m.key = r.experiment),\n"
    "                   (SELECT m.value FROM json_each(r.config) m\n"
    "                     WHERE m.type = 'object' AND m.key <> r.experiment))) END AS config,\n"
    "               CASE r.experiment WHEN 'hunting' THEN 'steps' ELSE 'reward' END\n"
    "                 AS final_metric,\n"
    "               CASE WHEN r.status = 'done' THEN\n"
    "                 (SELECT avg(CASE WHEN r.experiment = 'hunting' THEN t.steps\n"
    "                                  ELSE t.reward END)\n"
    "                    FROM trials t WHERE t.run_id = r.run_id\n"
    "                     AND t.trial > r.trials - max(1, r.trials / 5)) END AS final,\n"
    "               CASE WHEN r.status <> 'done' THEN NULL\n"
    "                    WHEN r.experiment = 'hunting' THEN\n"
    "                 (SELECT ((t.trial - 1) / 200 + 1) * 200 FROM trials t\n"
    "                   WHERE t.run_id = r.run_id GROUP BY (t.trial - 1) / 200\n"
    "                  HAVING count(*) = 200 AND avg(t.steps) <= 10 ORDER BY 1 LIMIT 1)\n"
    "                    ELSE\n"
    "                 (SELECT min(a.trial) FROM trials a\n"
    "                    JOIN trials b ON b.run_id = a.run_id AND b.trial = a.trial + 1\n"
    "                    JOIN trials c ON c.run_id = a.run_id AND c.trial = a.trial + 2\n"
    "                   WHERE a.run_id = r.run_id AND a.upright_time >= 10\n"
    "                     AND b.upright_time >= 10 AND c.upright_time >= 10) END\n"
    "                 AS trials_to_criterion\n"
    "          FROM runs r LEFT JOIN sweeps s ON s.sweep_id = r.sweep_id)";

constexpr ViewDef kViews[] = {
    {"run_config", 6, kRunConfigSelect},
    {"run_summary", 6, kRunSummarySelect},
};

}  // namespace

std::span<const ViewDef> Views() { return kViews; }

const ViewDef& ViewNamed(std::string_view name) {
  for (const ViewDef& v : kViews) {
    if (v.name == name) return v;
  }
  MMRL_CHECK(false, "no view named " + std::string(name));
  return kViews[0];
}

}  // namespace mmrl::store
