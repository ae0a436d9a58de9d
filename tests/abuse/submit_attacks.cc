// The attacks on SubmitSweep (item 4): grid, million, nested,
// concurrent-submits. See attacks.h.
#include <algorithm>
#include <atomic>
#include <iostream>
#include <set>
#include <thread>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "tests/abuse/attacks.h"

namespace mmrl::abuse {
namespace {

struct Submitted {
  grpc::Status status;
  v1::SubmitSweepResponse response;
  int64_t ms = 0;
};

Submitted Submit(const Farm& farm, const std::string& json) {
  v1::SubmitSweepRequest req;
  req.set_sweep_json(json);
  Submitted out;
  grpc::ClientContext ctx;
  Prepare(farm, &ctx, kSubmitSeconds);
  const auto start = std::chrono::steady_clock::now();
  out.status = farm.client->SubmitSweep(&ctx, req, &out.response);
  out.ms = MsSince(start);
  return out;
}

// Submits every sweep of `jsons` at once, one thread each, released together.
std::vector<Submitted> SubmitAll(const Farm& farm, const std::vector<std::string>& jsons) {
  std::vector<Submitted> out(jsons.size());
  std::atomic<int> ready{0};
  std::vector<std::thread> threads;
  for (size_t i = 0; i < jsons.size(); ++i) {
    threads.emplace_back([&, i] {
      ready.fetch_add(1);
      while (ready.load() < static_cast<int>(jsons.size())) std::this_thread::yield();
      out[i] = Submit(farm, jsons[i]);
    });
  }
  for (std::thread& t : threads) t.join();
  return out;
}

// The names of every sweep the coordinator knows.
std::set<std::string> SweepNames(const Farm& farm) {
  v1::ListSweepsResponse resp;
  grpc::ClientContext ctx;
  Prepare(farm, &ctx);
  std::set<std::string> names;
  if (!farm.client->ListSweeps(&ctx, v1::ListSweepsRequest(), &resp).ok()) return {"?"};
  for (const v1::SweepStatus& s : resp.sweeps()) names.insert(s.name());
  return names;
}

// A hunting MMRL grid of nine axes of ten values each: 10^9 runs in ~1 KB.
std::string BillionGrid(const std::string& name) {
  const std::vector<std::pair<std::string, std::vector<double>>> axes = {
      {"gamma", {0.5, 0.55, 0.6, 0.65, 0.7, 0.75, 0.8, 0.85, 0.9, 0.95}},
      {"beta", {0.5, 1, 1.5, 2, 2.5, 3, 3.5, 4, 4.5, 5}},
      {"alpha", {0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 0.95}},
      {"eta_f", {0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.35, 0.4, 0.45, 0.5}},
      {"eta_r", {0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.35, 0.4, 0.45, 0.5}},
      {"eta_v", {0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.35, 0.4, 0.45, 0.5}},
      {"catch_reward", {1, 2, 3, 4, 5, 6, 7, 8, 9, 10}},
      {"step_reward", {-1, -0.9, -0.8, -0.7, -0.6, -0.5, -0.4, -0.3, -0.2, -0.1}},
      {"init_floor", {1e-4, 2e-4, 5e-4, 1e-3, 2e-3, 5e-3, 1e-2, 2e-2, 5e-2, 1e-1}},
  };
  std::vector<std::string> grid;
  for (const auto& [key, values] : axes) {
    grid.push_back(
        absl::StrCat("{\"key\": \"", key, "\", \"values\": [", absl::StrJoin(values, ", "), "]}"));
  }
  return absl::StrCat("{\"name\": \"", name,
                      "\", \"studies\": [{\"experiment\": \"hunting\", \"agents\": [{\"agent\": "
                      "\"mmrl\"}], \"grid\": [",
                      absl::StrJoin(grid, ", "), "], \"seeds\": 1, \"trials\": 5}]}");
}

}  // namespace

int Grid(const Farm& farm, const ParsedArgs& args) {
  Checker c("grid");
  const int concurrent = static_cast<int>(IntFlag(args, "concurrent", 4, 1, 64));
  const std::string one = BillionGrid("grid-1e9");
  Submitted s = Submit(farm, one);
  c.Note(absl::StrCat("a ", one.size(),
                      "-byte sweep of 10^9 runs: ", CodeName(s.status.error_code()), " in ", s.ms,
                      " ms: ", s.status.error_message()));
  c.Expect(s.status.error_code() == grpc::StatusCode::INVALID_ARGUMENT,
           "a 10^9-run grid: " + CodeName(s.status.error_code()) + ", want INVALID_ARGUMENT");
  std::vector<std::string> jsons;
  for (int i = 0; i < concurrent; ++i) jsons.push_back(BillionGrid(absl::StrCat("grid-1e9-", i)));
  const auto start = std::chrono::steady_clock::now();
  const std::vector<Submitted> all = SubmitAll(farm, jsons);
  int invalid = 0;
  for (const Submitted& r : all) {
    invalid += r.status.error_code() == grpc::StatusCode::INVALID_ARGUMENT ? 1 : 0;
  }
  c.Note(
      absl::StrCat(concurrent, " concurrent 10^9-run grids answered in ", MsSince(start), " ms"));
  c.Expect(invalid == concurrent,
           absl::StrCat(invalid, "/", concurrent, " concurrent 10^9-run grids: INVALID_ARGUMENT"));
  const std::set<std::string> names = SweepNames(farm);
  c.Expect(std::none_of(names.begin(), names.end(),
                        [](const std::string& n) { return absl::StartsWith(n, "grid-1e9"); }),
           "no refused grid left a sweep behind");
  return c.ExitCode();
}

int Million(const Farm& farm, const ParsedArgs& args) {
  Checker c("million");
  const int runs = static_cast<int>(IntFlag(args, "runs", 1000000, 1, 1000000));
  // Issue 10: an accepted 660-byte sweep of 10^6 runs peaked at 3.5 GB. One
  // grid axis of 1000 values x 1000 seeds, a few kB.
  const int values = 1000;
  std::vector<std::string> gammas;
  for (int i = 0; i < values; ++i) gammas.push_back(absl::StrCat(0.5 + 0.0004 * i));
  const std::string json = absl::StrCat(
      "{\"name\": \"million\", \"studies\": [{\"experiment\": \"hunting\", \"agents\": "
      "[{\"agent\": \"flat-q\"}], \"grid\": [{\"key\": \"gamma\", \"values\": [",
      absl::StrJoin(gammas, ", "), "]}], \"seeds\": ", (runs + values - 1) / values,
      ", \"trials\": 1}]}");
  const Submitted s = Submit(farm, json);
  c.Note(absl::StrCat("a ", json.size(), "-byte sweep of ", runs,
                      " runs: ", CodeName(s.status.error_code()), " in ", s.ms,
                      " ms: ", s.status.error_message().substr(0, 200)));
  if (s.status.ok()) {  // cancelled, so that no worker runs it
    v1::CancelSweepRequest req;
    req.set_name("million");
    v1::CancelSweepResponse resp;
    grpc::ClientContext ctx;
    Prepare(farm, &ctx);
    (void)farm.client->CancelSweep(&ctx, req, &resp);
  }
  // Counted from the axes before anything is built: over --max-runs-per-sweep.
  c.Expect(s.status.error_code() == grpc::StatusCode::INVALID_ARGUMENT,
           absl::StrCat("a sweep of ", runs, " runs: ", CodeName(s.status.error_code()),
                        ", want INVALID_ARGUMENT (--max-runs-per-sweep)"));
  return c.ExitCode();
}

int Nested(const Farm& farm, const ParsedArgs& args) {
  Checker c("nested");
  const int depth = static_cast<int>(IntFlag(args, "depth", 20000, 1, 1 << 20));
  // A valid sweep but for one override: arrays nested `depth` deep, 2 bytes a level.
  const std::string json = absl::StrCat(
      "{\"name\": \"nested\", \"studies\": [{\"experiment\": \"hunting\", "
      "\"agents\": [{\"agent\": \"flat-q\"}], \"seeds\": 1, \"trials\": 5, "
      "\"set\": {\"gamma\": ",
      std::string(static_cast<size_t>(depth), '['), "0.5",
      std::string(static_cast<size_t>(depth), ']'), "}}]}");
  const Submitted s = Submit(farm, json);
  c.Note(absl::StrCat("arrays nested ", depth, " deep (", json.size(),
                      " bytes): ", CodeName(s.status.error_code()), " in ", s.ms,
                      " ms: ", s.status.error_message().substr(0, 200)));
  // Refused by a depth check before protobuf parses: the message says so.
  const std::string message = s.status.error_message();
  c.Expect(s.status.error_code() == grpc::StatusCode::INVALID_ARGUMENT &&
               (ContainsNoCase(message, "depth") || ContainsNoCase(message, "nest")),
           "nested JSON: " + CodeName(s.status.error_code()) +
               ", want INVALID_ARGUMENT naming the nesting depth");
  c.Expect(SweepNames(farm).count("nested") == 0, "the refused sweep left nothing behind");
  return c.ExitCode();
}

int ConcurrentSubmits(const Farm& farm, const ParsedArgs& args) {
  Checker c("concurrent-submits");
  const int count = static_cast<int>(IntFlag(args, "count", 6, 2, 64));
  const int runs = static_cast<int>(IntFlag(args, "runs", 5000, 1, 1000000));
  std::vector<std::string> jsons;
  for (int i = 0; i < count; ++i) {
    // Distinct sweeps of `runs` one-trial runs each: legal, and costly to plan.
    jsons.push_back(absl::StrCat("{\"name\": \"flood-", i,
                                 "\", \"studies\": [{\"experiment\": \"hunting\", \"agents\": "
                                 "[{\"agent\": \"flat-q\"}], \"seeds\": ",
                                 runs, ", \"first_seed\": ", 1000000 * (i + 1),
                                 ", \"trials\": 1}]}"));
  }
  const auto start = std::chrono::steady_clock::now();
  const std::vector<Submitted> all = SubmitAll(farm, jsons);
  int ok = 0, exhausted = 0, other = 0;
  std::string codes;
  for (size_t i = 0; i < all.size(); ++i) {
    const grpc::StatusCode k = all[i].status.error_code();
    ok += k == grpc::StatusCode::OK ? 1 : 0;
    exhausted += k == grpc::StatusCode::RESOURCE_EXHAUSTED ? 1 : 0;
    other += k != grpc::StatusCode::OK && k != grpc::StatusCode::RESOURCE_EXHAUSTED ? 1 : 0;
    absl::StrAppend(&codes, i == 0 ? "" : ", ", CodeName(k), " ", all[i].ms, " ms");
  }
  c.Note(absl::StrCat(count, " concurrent sweeps of ", runs, " runs in ", MsSince(start),
                      " ms: ", codes));
  c.Expect(exhausted >= 1 && other == 0,
           absl::StrCat(ok, " accepted, ", exhausted, " RESOURCE_EXHAUSTED, ", other,
                        " other (want some RESOURCE_EXHAUSTED past the concurrency limit)"));
  // The refused ones left nothing; the accepted ones are cancelled so that no
  // worker runs them.
  const std::set<std::string> names = SweepNames(farm);
  for (size_t i = 0; i < all.size(); ++i) {
    const std::string name = absl::StrCat("flood-", i);
    if (all[i].status.ok()) {
      v1::CancelSweepRequest req;
      req.set_name(name);
      v1::CancelSweepResponse resp;
      grpc::ClientContext ctx;
      Prepare(farm, &ctx);
      (void)farm.client->CancelSweep(&ctx, req, &resp);
    } else {
      c.Expect(names.count(name) == 0, name + ", refused, left nothing behind");
    }
  }
  return c.ExitCode();
}

}  // namespace mmrl::abuse
