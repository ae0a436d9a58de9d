#include "core/hunting/flat_q.h"

#include <algorithm>
#include <bit>
#include <cstdint>

#include "core/util/check.h"
#include "core/util/det_math.h"
#include "core/util/gibbs.h"

namespace mmrl::hunting {

std::string FlatQOptions::Validate() const {
  if (!(gamma >= 0 && gamma < 1)) return "gamma must be in [0, 1)";
  if (!(beta >= 0 && beta < 1e6)) return "beta must be in [0, 1e6)";
  if (!(eta > 0 && eta <= 1)) return "eta must be in (0, 1]";
  return "";
}

FlatQAgent::FlatQAgent(const FlatQOptions& options, int num_states, uint64_t seed)
    : options_(options),
      num_states_(num_states),
      rng_(seed),
      det_exp4_(BestMmrlKernels().det_exp4),
      q_(static_cast<size_t>(num_states) * kNumActions, 0.0),
      weights_(static_cast<size_t>(num_states)) {
  const std::string err = options_.Validate();
  MMRL_CHECK(err.empty(), err);
  for (int s = 0; s < num_states_; ++s) ComputeWeights(s);
}

void FlatQAgent::ComputeWeights(int state) {
  RowWeights& row = weights_[state];
  const double* q = &q_[state * kNumActions];
  // GibbsWeights, its four exps in one AVX register where the CPU has it (the
  // same bits: DetExpN's).
  row.sum = GibbsWeightsBy(q, kNumActions, options_.beta, row.w,
                           [this](const double* x, double* out, int count) {
                             if (count == 4) return det_exp4_(x, out);
                             DetExpN(x, out, count);
                           });
  row.qmax = MaxQ(state);
}

void FlatQAgent::UpdateWeights(int state, int action, double old_q) {
  RowWeights& row = weights_[state];
  const double* q = &q_[state * kNumActions];
  // An entry below the maximum that stays below it leaves the maximum (the
  // first entry holding the largest value, the same double) as it was;
  // otherwise it is looked up again.
  double qmax = row.qmax;
  if (!(old_q < qmax && q[action] < qmax)) {
    qmax = MaxQ(state);
    if (std::bit_cast<uint64_t>(qmax) != std::bit_cast<uint64_t>(row.qmax)) {
      ComputeWeights(state);
      return;
    }
  }
  // Same shift: w[u] = DetExp(beta (Q(s,u) - qmax)) is unchanged for every
  // u but `action` (the same arguments give the same bits); only its weight
  // and the sum (in GibbsWeights' order) are recomputed.
  row.w[action] = DetExp(options_.beta * (q[action] - qmax));
  double sum = 0;
  for (int u = 0; u < kNumActions; ++u) sum += row.w[u];
  row.sum = sum;
}

int FlatQAgent::Act(int state) {
  // SampleGibbs(Q row) from the row's weights, eq 33.
  const RowWeights& row = weights_[state];
  return SampleGibbsWeights(row.w, kNumActions, row.sum, rng_);
}

double FlatQAgent::MaxQ(int state) const {
  const double* row = &q_[state * kNumActions];
  return *std::max_element(row, row + kNumActions);
}

void FlatQAgent::Update(const Transition& t) {
  // weights_[s'].qmax is MaxQ(s'), kept in step with the row.
  const double bootstrap = t.terminated ? 0.0 : options_.gamma * weights_[t.next_state].qmax;
  double& q = q_[t.state * kNumActions + t.action];
  const double old_q = q;
  q += options_.eta * (t.reward + bootstrap - q);
  UpdateWeights(t.state, t.action, old_q);
}

double FlatQAgent::ModuleValue(int module, int state) const {
  MMRL_CHECK(module == 0 && state >= 0 && state < num_states_);
  return MaxQ(state);
}

}  // namespace mmrl::hunting
