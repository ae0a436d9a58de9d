// Conversion between the hunting configuration messages (proto/mmrl/v1/
// config.proto) and the core Options structs. FromProto takes a field's value
// where it is set and the core default where it is not; ToProto sets every
// field, so ToProto(FromProto(m)) is the resolved form of m.
#pragma once

#include "core/hunting/cql.h"
#include "core/hunting/flat_q.h"
#include "core/hunting/hunting_env.h"
#include "core/hunting/mmrl_discrete.h"
#include "mmrl/v1/config.pb.h"

namespace mmrl::runner {

hunting::HuntingOptions FromProto(const v1::HuntingConfig& m);
hunting::FlatQOptions FromProto(const v1::FlatQConfig& m);
hunting::CqlOptions FromProto(const v1::CqlConfig& m);
hunting::MmrlOptions FromProto(const v1::MmrlConfig& m);

void ToProto(const hunting::HuntingOptions& o, v1::HuntingConfig* m);
void ToProto(const hunting::FlatQOptions& o, v1::FlatQConfig* m);
void ToProto(const hunting::CqlOptions& o, v1::CqlConfig* m);
void ToProto(const hunting::MmrlOptions& o, v1::MmrlConfig* m);

}  // namespace mmrl::runner
