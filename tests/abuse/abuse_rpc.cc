#include "tests/abuse/abuse_rpc.h"

#include <fstream>
#include <iostream>
#include <sstream>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "server/farm/auth.h"
#include "server/farm/channel.h"
#include "server/farm/codec.h"

namespace mmrl::abuse {

absl::StatusOr<Farm> Connect(const std::string& target, const std::string& token_file) {
  Farm farm;
  if (!token_file.empty()) {
    absl::StatusOr<std::string> token = farm::ReadTokenFile(token_file, &std::cerr);
    if (!token.ok()) return token.status();
    farm.token = *token;
  }
  absl::StatusOr<std::shared_ptr<grpc::Channel>> channel = farm::MakeChannel(target, "");
  if (!channel.ok()) return channel.status();
  farm.channel = *channel;
  farm.worker = v1::FarmWorker::NewStub(farm.channel);
  farm.client = v1::FarmClient::NewStub(farm.channel);
  return farm;
}

void Prepare(const Farm& farm, grpc::ClientContext* ctx, int seconds) {
  farm::AttachToken(ctx, farm.token);
  ctx->set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(seconds));
}

std::string CodeName(grpc::StatusCode code) {
  switch (code) {
    case grpc::StatusCode::OK:
      return "OK";
    case grpc::StatusCode::CANCELLED:
      return "CANCELLED";
    case grpc::StatusCode::INVALID_ARGUMENT:
      return "INVALID_ARGUMENT";
    case grpc::StatusCode::DEADLINE_EXCEEDED:
      return "DEADLINE_EXCEEDED";
    case grpc::StatusCode::NOT_FOUND:
      return "NOT_FOUND";
    case grpc::StatusCode::ALREADY_EXISTS:
      return "ALREADY_EXISTS";
    case grpc::StatusCode::PERMISSION_DENIED:
      return "PERMISSION_DENIED";
    case grpc::StatusCode::RESOURCE_EXHAUSTED:
      return "RESOURCE_EXHAUSTED";
    case grpc::StatusCode::FAILED_PRECONDITION:
      return "FAILED_PRECONDITION";
    case grpc::StatusCode::ABORTED:
      return "ABORTED";
    case grpc::StatusCode::OUT_OF_RANGE:
      return "OUT_OF_RANGE";
    case grpc::StatusCode::UNIMPLEMENTED:
      return "UNIMPLEMENTED";
    case grpc::StatusCode::INTERNAL:
      return "INTERNAL";
    case grpc::StatusCode::UNAVAILABLE:
      return "UNAVAILABLE";
    case grpc::StatusCode::DATA_LOSS:
      return "DATA_LOSS";
    case grpc::StatusCode::UNAUTHENTICATED:
      return "UNAUTHENTICATED";
    default:
      return absl::StrCat("CODE_", static_cast<int>(code));
  }
}

grpc::Status Register(const Farm& farm, const std::string& name, int threads,
                      v1::RegisterResponse* out) {
  v1::RegisterRequest req;
  req.set_name(name);
  req.set_threads(threads);
  for (const std::string& f : farm::TrialScalarFields()) req.add_trial_scalar_fields(f);
  for (const std::string& f : farm::TrialModuleFields()) req.add_trial_module_fields(f);
  for (const std::string& f : farm::TrialEpochFields()) req.add_trial_epoch_fields(f);
  grpc::ClientContext ctx;
  Prepare(farm, &ctx);
  return farm.worker->Register(&ctx, req, out);
}

grpc::Status Lease(const Farm& farm, const std::string& worker_id, int max_runs,
                   v1::LeaseRunsResponse* out) {
  v1::LeaseRunsRequest req;
  req.set_worker_id(worker_id);
  req.set_max_runs(max_runs);
  grpc::ClientContext ctx;
  Prepare(farm, &ctx);
  return farm.worker->LeaseRuns(&ctx, req, out);
}

grpc::Status Stream(const Farm& farm, const std::vector<const v1::MetricsBatch*>& batches,
                    v1::StreamMetricsResponse* out, int* written) {
  grpc::ClientContext ctx;
  Prepare(farm, &ctx);
  std::unique_ptr<grpc::ClientWriter<v1::MetricsBatch>> writer =
      farm.worker->StreamMetrics(&ctx, out);
  int n = 0;
  for (const v1::MetricsBatch* b : batches) {
    if (!writer->Write(*b)) break;  // the server ended the call; Finish says why
    ++n;
  }
  writer->WritesDone();
  if (written != nullptr) *written = n;
  return writer->Finish();
}

absl::Status WriteLeases(const std::string& path, const std::vector<HeldLease>& leases) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp);
    for (const HeldLease& l : leases) {
      out << l.worker_id << ' ' << l.run_id << ' ' << l.epoch << ' ' << l.trials << ' ' << l.run_key
          << '\n';
    }
    if (!out) return absl::InternalError(absl::StrCat("cannot write ", tmp));
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {  // readers never see half a file
    return absl::InternalError(absl::StrCat("cannot rename ", tmp, " to ", path));
  }
  return absl::OkStatus();
}

absl::StatusOr<std::vector<HeldLease>> ReadLeases(const std::string& path) {
  std::ifstream in(path);
  if (!in) return absl::NotFoundError(absl::StrCat("cannot read the lease file ", path));
  std::vector<HeldLease> leases;
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream fields(line);
    HeldLease l;
    if (!(fields >> l.worker_id >> l.run_id >> l.epoch >> l.trials >> l.run_key)) {
      return absl::InvalidArgumentError(absl::StrCat(path, ": bad line '", line, "'"));
    }
    leases.push_back(std::move(l));
  }
  return leases;
}

absl::Status WriteSpec(const std::string& path, int64_t run_id, const v1::RunSpec& spec) {
  const std::string file = absl::StrCat(path, ".spec.", run_id);
  std::ofstream out(file, std::ios::binary);
  out << spec.SerializeAsString();
  if (!out) return absl::InternalError(absl::StrCat("cannot write ", file));
  return absl::OkStatus();
}

absl::StatusOr<v1::RunSpec> ReadSpec(const std::string& path, int64_t run_id) {
  const std::string file = absl::StrCat(path, ".spec.", run_id);
  std::ifstream in(file, std::ios::binary);
  std::stringstream bytes;
  bytes << in.rdbuf();
  v1::RunSpec spec;
  if (!in || !spec.ParseFromString(bytes.str())) {
    return absl::NotFoundError(absl::StrCat("cannot read the spec ", file));
  }
  return spec;
}

bool ContainsNoCase(std::string_view text, std::string_view part) {
  return absl::StrContains(absl::AsciiStrToLower(std::string(text)),
                           absl::AsciiStrToLower(std::string(part)));
}

int TrialsOf(const v1::Lease& lease) { return lease.spec().trials(); }

bool Checker::Expect(bool ok, const std::string& what) {
  std::cout << (ok ? "ok: " : "FAIL: ") << attack_ << ": " << what << std::endl;
  if (!ok) ++failures_;
  return ok;
}

void Checker::Note(const std::string& what) const {
  std::cout << "note: " << attack_ << ": " << what << std::endl;
}

}  // namespace mmrl::abuse
